//! The EIF on the rover's 30-state model (Sect. 5): one prediction over an IMU period, each update
//! (IMU gyros + accelerometers, inclinometer, odometry, VME, position fix), the cycle that
//! `benches/bench_fusion.py` times from Python (predict + IMU + odometry), and 1 s of a 200 Hz log
//! through the batch `fusion::filter::run`.
//!
//! Every timed step starts from a clone of one filter (the clone is not timed) that has run 2 s of
//! the synthetic readings of `benches/bench_fusion.py`, so the information matrix is a realistic
//! one. The VME and position measurements are the model's own prediction `h(x)`, so that the gates
//! accept them and the whole update is timed.

mod common;

use criterion::measurement::WallTime;
use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkGroup, Criterion};
use nalgebra::{DMatrix, DVector};
use solero_core::fusion::filter::{run, Event, RunOptions};
use solero_core::fusion::sensors;
use solero_core::fusion::state::idx;
use solero_core::fusion::{Gates, MeasurementModel, ModelParams, RoverFilter};
use std::hint::black_box;

const IMU_HZ: f64 = 200.0;

/// The synthetic IMU of `benches/bench_fusion.py` (`readings`): forward with pitching and a slow
/// turn.
fn imu(t: f64) -> ([f64; 3], [f64; 3]) {
    (
        [
            0.02 * (0.7 * t).sin(),
            0.05 * (1.3 * t).cos(),
            0.02 + 0.01 * (0.2 * t).sin(),
        ],
        [
            0.1 * (1.1 * t).sin(),
            0.02 * (0.9 * t).cos(),
            9.81 + 0.05 * (2.0 * t).sin(),
        ],
    )
}

/// The initial state of the tests: at rest, 0.1 m and 0.1 rad of uncertainty, small gyro biases.
fn start() -> RoverFilter {
    let mut p0 = DMatrix::identity(idx::N, idx::N) * 1e-2;
    for i in idx::BG..idx::BG + 3 {
        p0[(i, i)] = 1e-4;
    }
    RoverFilter::new(
        0.0,
        DVector::zeros(idx::N),
        &p0,
        ModelParams::default(),
        Gates::default(),
    )
    .expect("a valid initial state")
}

/// The events of `seconds` of a log: IMU at 200 Hz, inclinometer and odometry at 50 Hz.
fn events(seconds: f64) -> Vec<Event> {
    let n = (seconds * IMU_HZ) as usize;
    let mut out = Vec::with_capacity(n * 3 / 2);
    for k in 1..=n {
        let t = k as f64 / IMU_HZ;
        let (gyro, accel) = imu(t);
        out.push(Event::Imu { t, gyro, accel });
        if k % 4 == 0 {
            out.push(Event::Inclinometer {
                t,
                roll: 0.01 * t.sin(),
                pitch: 0.02 * t.cos(),
            });
            out.push(Event::Odometry {
                t,
                velocity: [0.1, 0.0, 0.0],
                yaw_rate: 0.02,
            });
        }
    }
    out
}

/// A filter after 2 s of the log, a camera image marked at 1.5 s (so a VME motion can follow).
fn warmed() -> RoverFilter {
    let mut f = start();
    for e in events(2.0) {
        let t = e.time();
        match e {
            Event::Imu { gyro, accel, .. } => {
                f.update_imu(t, gyro, accel).expect("update");
            }
            Event::Inclinometer { roll, pitch, .. } => {
                f.update_inclinometer(t, roll, pitch).expect("update");
            }
            Event::Odometry {
                velocity, yaw_rate, ..
            } => {
                f.update_odometry(t, velocity, yaw_rate).expect("update");
            }
            _ => unreachable!("the synthetic log has no other events"),
        }
        if (t - 1.5).abs() < 1e-9 {
            f.mark_image(t).expect("mark");
        }
    }
    f
}

/// Times `step` on a fresh clone of `base` (the clone, and dropping the result, are not timed).
fn timed(
    group: &mut BenchmarkGroup<'_, WallTime>,
    base: &RoverFilter,
    name: &str,
    step: impl Fn(&mut RoverFilter),
) {
    group.bench_function(name, |b| {
        b.iter_batched(
            || base.clone(),
            |mut f| {
                step(&mut f);
                f
            },
            BatchSize::SmallInput,
        )
    });
}

fn bench(c: &mut Criterion) {
    let base = warmed();
    let t = base.time();
    let dt = 1.0 / IMU_HZ;
    let (gyro, accel) = imu(t + dt);
    let lever_arm = base.params().lever_arm;
    let vme_cov = DMatrix::from_diagonal(&DVector::from_row_slice(&[
        1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6,
    ]));
    let vme_z = sensors::Vme {
        cov: vme_cov.clone(),
        lever_arm,
    }
    .h(base.x());
    let pos_cov = DMatrix::identity(3, 3) * 1e-4;
    let pos_z = sensors::Position {
        cov: pos_cov.clone(),
        lever_arm,
        antenna: nalgebra::Vector3::zeros(),
    }
    .h(base.x());
    let t0 = base.clone_time().expect("an image was marked");
    let log = events(1.0);

    let mut group = c.benchmark_group("fusion");
    timed(&mut group, &base, "predict_5ms", |f| {
        f.predict_to(black_box(t + dt)).expect("predict")
    });
    timed(&mut group, &base, "update/imu_gyro_accel", |f| {
        black_box(f.update_imu(t, gyro, accel).expect("update"));
    });
    timed(&mut group, &base, "update/inclinometer", |f| {
        black_box(f.update_inclinometer(t, 0.01, 0.02).expect("update"));
    });
    timed(&mut group, &base, "update/odometry", |f| {
        black_box(f.update_odometry(t, [0.1, 0.0, 0.0], 0.02).expect("update"));
    });
    timed(&mut group, &base, "update/vme", |f| {
        let tr = [vme_z[0], vme_z[1], vme_z[2]];
        let rot = [vme_z[3], vme_z[4], vme_z[5]];
        black_box(f.update_vme(t0, t, tr, rot, &vme_cov).expect("update"));
    });
    timed(&mut group, &base, "update/position", |f| {
        let p = [pos_z[0], pos_z[1], pos_z[2]];
        black_box(f.update_position(t, p, &pos_cov).expect("update"));
    });
    timed(&mut group, &base, "cycle/predict_imu_odometry", |f| {
        black_box(f.update_imu(t + dt, gyro, accel).expect("update"));
        black_box(
            f.update_odometry(t + dt, [0.1, 0.0, 0.0], 0.02)
                .expect("update"),
        );
    });
    // The same cycle on one filter run continuously, as a control loop runs it (the readings of
    // `imu`, the time advancing): its matrices stay in the cache. `cycle/predict_imu_odometry`
    // above starts every iteration from a fresh clone, whose memory criterion prepares in batches
    // ahead of the timing, so that each cycle meets it cold: it times the cycle plus the cache
    // misses of a filter that has just been copied.
    group.bench_function("cycle/steady", |b| {
        let mut f = base.clone();
        let mut t = f.time();
        b.iter(|| {
            t += dt;
            let (gyro, accel) = imu(t);
            black_box(f.update_imu(t, gyro, accel).expect("update"));
            black_box(f.update_odometry(t, [0.1, 0.0, 0.0], 0.02).expect("update"));
        })
    });
    group.bench_function("run_1s_200hz", |b| {
        b.iter_batched(
            || (start(), log.clone()),
            |(f, events)| run(f, events, &RunOptions::default()).expect("run"),
            BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = common::quick();
    targets = bench
}
criterion_main!(benches);
