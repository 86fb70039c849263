//! The torque optimiser (Sect. 4): the quasi-static model `M`, `R` (Eq. 1) for the paper's variant
//! (15x20) and the full 3D one (15x24), and one solve, cold (after `reset`, no previous optimum) and
//! warm (the control loop: the previous cycle's optimum as the start).
//!
//! The states are those of `benches/bench_traction.py`: a rover driving over rolling ground at
//! 50 Hz (slowly changing pitch, roll, bogie, fork and contact angles).

mod common;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use solero_core::traction::{
    quasi_static_model, OptimiserSettings, PartMasses, TorqueOptimiser, TractionState, Variant,
};
use std::hint::black_box;

/// `solero.traction.fork_spring_torque(0.0)` of the MuJoCo model, N·m.
const FORK_SPRING_NM: f64 = 0.7391694469889105;

/// Control cycles in the warm-started sequence.
const CYCLES: usize = 500;

/// `solero.traction.part_masses()` of the MuJoCo model.
fn masses() -> PartMasses {
    PartMasses {
        total_kg: 7.3869,
        centre_of_mass: Vector3::new(
            -0.004833380714508116,
            0.0007229013523941045,
            -0.0832738889114514,
        ),
        carrier_kg: 0.45463,
        fork_kg: 0.5159,
    }
}

fn states(n: usize) -> Vec<TractionState> {
    (0..n)
        .map(|k| {
            let s = 0.1 * k as f64 * 0.02; // metres travelled at 0.1 m/s, 50 Hz
            TractionState {
                bogie: [0.15 * (3.0 * s).sin(), 0.15 * (3.0 * s + 1.0).sin()],
                fork: 0.1 * (2.0 * s).sin(),
                steering: [0.0; 2],
                roll: 0.08 * (1.3 * s).sin(),
                pitch: 0.2 * (1.7 * s).sin(),
                contact_angle: std::array::from_fn(|i| 0.2 * (2.5 * s + i as f64).sin()),
                in_contact: [true; 6],
                fork_spring_torque_nm: FORK_SPRING_NM * (1.0 + 0.2 * (2.0 * s).sin()),
            }
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let geometry = common::solero_geometry();
    let masses = masses();
    let seq = states(CYCLES);
    let mut group = c.benchmark_group("traction");
    for (name, variant) in [("paper", Variant::Paper), ("full3d", Variant::Full3d)] {
        group.bench_function(format!("model/{name}"), |b| {
            let mut k = 0;
            b.iter(|| {
                k = (k + 1) % CYCLES;
                quasi_static_model(&geometry, &masses, black_box(&seq[k]), variant)
                    .expect("valid state")
            })
        });
        let settings = OptimiserSettings {
            variant,
            ..Default::default()
        };
        let mut opt = TorqueOptimiser::new(geometry.clone(), masses, settings).expect("valid");
        group.bench_function(format!("solve_cold/{name}"), |b| {
            let mut k = 0;
            b.iter(|| {
                k = (k + 1) % CYCLES;
                opt.reset();
                opt.solve(black_box(&seq[k])).expect("valid state")
            })
        });
        // The sequence in order, as the control loop sees it (one jump back every CYCLES).
        group.bench_function(format!("solve_warm/{name}"), |b| {
            let mut k = 0;
            b.iter(|| {
                k = (k + 1) % CYCLES;
                opt.solve(black_box(&seq[k])).expect("valid state")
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
