//! 3D-Odometry (Sect. 3): one cycle of `Odometry::update` with each method, and a batch of 10^4
//! cycles through `odometry::run`.
//!
//! The readings are those of `benches/bench_odometry.py`: a 50 Hz drive at 0.1 m/s with rolling
//! bogie and fork articulation and a pitching, rolling body.

mod common;

use criterion::{criterion_group, criterion_main, Criterion};
use solero_core::odometry::{self, Method, Odometry, OdometrySettings, Reading};
use solero_core::Pose;
use std::hint::black_box;
use std::time::{Duration, Instant};

/// Cycles of a batch.
const BATCH: usize = 10_000;

fn readings(n: usize) -> Vec<Reading> {
    (0..n)
        .map(|k| {
            let t = k as f64 * 0.02;
            let s = 0.1 * t; // metres travelled
            Reading {
                t,
                wheel_angle: [s / 0.058; 6],
                bogie: [0.2 * (3.0 * s).sin(), 0.2 * (3.0 * s + 1.0).sin()],
                fork: 0.1 * (2.0 * s).sin(),
                steering: [0.0; 2],
                roll: 0.05 * s.sin(),
                pitch: 0.1 * (1.5 * s).sin(),
            }
        })
        .collect()
}

fn settings(method: Method) -> OdometrySettings {
    OdometrySettings {
        method,
        ..Default::default()
    }
}

fn bench(c: &mut Criterion) {
    let geometry = common::solero_geometry();
    let log = readings(BATCH + 1);
    let mut group = c.benchmark_group("odometry");
    for (name, method) in [("3d", Method::ThreeD), ("standard", Method::Standard)] {
        // One cycle in steady state: a fresh odometry every BATCH cycles (its first reading, which
        // only initialises it, is not timed), the readings in time order.
        group.bench_function(format!("cycle/{name}"), |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                let mut left = iters as usize;
                while left > 0 {
                    let n = left.min(BATCH);
                    let mut odo =
                        Odometry::new(geometry.clone(), settings(method), Pose::identity())
                            .expect("valid settings");
                    odo.update(&log[0]).expect("finite reading");
                    let start = Instant::now();
                    for r in &log[1..=n] {
                        black_box(odo.update(black_box(r)).expect("finite reading"));
                    }
                    total += start.elapsed();
                    left -= n;
                }
                total
            })
        });
        group.bench_function(format!("run_10k/{name}"), |b| {
            b.iter(|| {
                odometry::integrate::run(
                    &geometry,
                    settings(method),
                    Pose::identity(),
                    &log[..BATCH],
                )
                .expect("finite readings")
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = common::quick();
    targets = bench
}
criterion_main!(benches);
