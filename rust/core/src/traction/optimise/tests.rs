//! The optimiser's tests: the optimum's properties, the warm start, the fallbacks, and the simplex
//! against clarabel.

use super::*;
use crate::rover::tests::shrimp;

fn masses() -> PartMasses {
    PartMasses {
        carrier_kg: 0.45,
        fork_kg: 0.5,
        ..PartMasses::from_geometry(&shrimp())
    }
}

fn slope_state(pitch: f64) -> TractionState {
    TractionState {
        pitch,
        fork_spring_torque_nm: 0.6,
        ..Default::default()
    }
}

fn optimiser() -> TorqueOptimiser {
    TorqueOptimiser::new(shrimp(), masses(), OptimiserSettings::default()).unwrap()
}

#[test]
fn the_optimum_satisfies_the_equilibrium_and_the_bounds() {
    let mut opt = optimiser();
    let s = slope_state(-0.25); // nose up: climbing
    let sol = opt.solve(&s).unwrap();
    assert_eq!(sol.status, Status::Optimal, "{}", sol.reason);
    let model = opt.model(&s).unwrap();
    let u = nalgebra::DVector::from_vec(sol.unknowns.clone());
    let res = &model.m * &u - &model.r;
    assert!(
        res.amax() < 1e-6 * model.weight_n,
        "residual {}",
        res.amax()
    );
    for i in 0..N_WHEELS {
        assert!(sol.normal[i] >= -1e-9);
        assert!(sol.traction[i].abs() <= sol.ratio * sol.normal[i] + 1e-7);
        assert!(sol.torques[i].abs() <= 0.754 + 1e-9);
    }
    // Climbing needs traction: on a 0.25 rad slope the ratio is about tan(0.25).
    assert!(
        (sol.ratio - 0.25f64.tan()).abs() < 0.05,
        "ratio {}",
        sol.ratio
    );
}

#[test]
fn the_optimum_is_not_beaten_by_a_bisection() {
    // An independent check inside Rust: bisection on rho with LP feasibility.
    let mut opt = optimiser();
    let mut s = slope_state(-0.2);
    s.contact_angle = [0.3, 0.1, -0.05, 0.0, 0.2, -0.1];
    s.bogie = [0.1, -0.05];
    s.roll = 0.05;
    let sol = opt.solve(&s).unwrap();
    assert!(sol.ok(), "{}", sol.reason);
    let model = opt.model(&s).unwrap();
    let lp =
        Lp::new(&model, [true; 6], 0.754, 5.0 * model.weight_n).unwrap_or_else(|_| panic!("no LP"));
    let (mut lo, mut hi) = (0.0, 3.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        match lp.solve(mid, &[1.0; 6], &mut SolverCache::default()) {
            LpOutcome::Solved { z, .. } if z <= 1e-9 => hi = mid,
            _ => lo = mid,
        }
    }
    assert!((sol.ratio - hi).abs() < 1e-6, "{} vs {}", sol.ratio, hi);
}

#[test]
fn warm_start_needs_fewer_lps() {
    let mut opt = optimiser();
    let cold = opt.solve(&slope_state(-0.2)).unwrap();
    let warm = opt.solve(&slope_state(-0.201)).unwrap();
    assert!(cold.ok() && warm.ok());
    assert!(
        warm.lp_solves <= cold.lp_solves && warm.lp_solves <= 4,
        "warm {} cold {}",
        warm.lp_solves,
        cold.lp_solves
    );
}

#[test]
fn lifted_wheels_infeasible_states_and_no_contact_give_flagged_fallbacks() {
    let mut opt = optimiser();
    let mut s = slope_state(-0.1);
    s.in_contact[2] = false;
    let sol = opt.solve(&s).unwrap();
    assert_eq!(sol.status, Status::LiftedWheel);
    assert!(sol.reason.contains("front_right"));
    assert_eq!((sol.normal[2], sol.torques[2]), (0.0, 0.0));
    assert!(sol.torques.iter().all(|t| t.is_finite()));
    // A slope no torque limit can hold.
    let sol = opt.solve(&slope_state(-1.2)).unwrap();
    assert_eq!(sol.status, Status::Infeasible, "{:?}", sol);
    assert!(sol.torques.iter().all(|t| *t == 0.0) && sol.ratio.is_infinite());
    assert!(!sol.reason.is_empty());
    let mut s = slope_state(0.0);
    s.in_contact = [false; 6];
    let sol = opt.solve(&s).unwrap();
    assert_eq!(sol.status, Status::Infeasible);
}

/// States of a rover driving over rolling ground at 50 Hz (as in the benchmark), with a wheel
/// lifted now and then.
fn driving(n: usize) -> Vec<TractionState> {
    (0..n)
        .map(|k| {
            let s = 0.1 * k as f64 * 0.02;
            let mut in_contact = [true; 6];
            if k % 37 > 30 {
                in_contact[k % 6] = false;
            }
            TractionState {
                bogie: [0.15 * (3.0 * s).sin(), 0.15 * (3.0 * s + 1.0).sin()],
                fork: 0.1 * (2.0 * s).sin(),
                steering: [0.0; 2],
                roll: 0.08 * (1.3 * s).sin(),
                pitch: 0.2 * (1.7 * s).sin() - 0.1,
                contact_angle: std::array::from_fn(|i| 0.2 * (2.5 * s + i as f64).sin()),
                in_contact,
                fork_spring_torque_nm: 0.6 * (1.0 + 0.2 * (2.0 * s).sin()),
            }
        })
        .collect()
}

#[test]
fn the_simplex_agrees_with_clarabel_and_needs_no_fallback_while_driving() {
    for variant in [Variant::Paper, Variant::Full3d] {
        let settings = OptimiserSettings {
            variant,
            ..Default::default()
        };
        let mut opt = TorqueOptimiser::new(shrimp(), masses(), settings).unwrap();
        let mut reference = TorqueOptimiser::new(shrimp(), masses(), settings).unwrap();
        reference.cache.clarabel_only = true;
        reference.refine_cache.clarabel_only = true;
        for (k, s) in driving(300).iter().enumerate() {
            let (a, b) = (opt.solve(s).unwrap(), reference.solve(s).unwrap());
            assert_eq!(a.status, b.status, "{variant:?} state {k}: {}", a.reason);
            assert!(
                a.ratio == b.ratio || (a.ratio - b.ratio).abs() <= 1e-7,
                "{variant:?} state {k}: {} vs {}",
                a.ratio,
                b.ratio
            );
        }
        // clarabel only confirms the infeasible LPs (the states no torques can hold).
        assert_eq!(
            (
                opt.cache.fallbacks - opt.cache.infeasible,
                opt.refine_cache.fallbacks
            ),
            (0, 0),
            "{variant:?}: {:?} {:?}",
            opt.cache,
            opt.refine_cache
        );
        assert!(opt.cache.simplex.stats.phase1 < 60, "{:?}", opt.cache);
    }
}

#[test]
fn the_simplex_agrees_with_clarabel_on_random_states_cold_and_warm() {
    // Random poses, steep slopes (some beyond the motors) and lifted wheels, each solved once
    // warm (after the previous random state) and once cold.
    let mut seed = 7u64;
    let mut uniform = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for variant in [Variant::Paper, Variant::Full3d] {
        let settings = OptimiserSettings {
            variant,
            ..Default::default()
        };
        let mut opt = TorqueOptimiser::new(shrimp(), masses(), settings).unwrap();
        let mut reference = TorqueOptimiser::new(shrimp(), masses(), settings).unwrap();
        reference.cache.clarabel_only = true;
        reference.refine_cache.clarabel_only = true;
        let mut reference_failed = 0;
        for k in 0..120 {
            let mut in_contact = [true; 6];
            if k % 3 == 0 {
                in_contact[(k / 3) % 6] = false;
            }
            let s = TractionState {
                bogie: [0.3 * uniform(), 0.3 * uniform()],
                fork: 0.2 * uniform(),
                steering: [0.1 * uniform(), 0.1 * uniform()],
                roll: 0.3 * uniform(),
                pitch: 0.7 * uniform(),
                contact_angle: std::array::from_fn(|_| 0.5 * uniform()),
                in_contact,
                fork_spring_torque_nm: 0.6 * (1.0 + 0.3 * uniform()),
            };
            let b = reference.solve(&s).unwrap();
            if b.status == Status::SolverFailed {
                // clarabel itself stops short now and then on these LPs (insufficient
                // progress): nothing to compare with.
                reference_failed += 1;
                continue;
            }
            for cold in [false, true] {
                if cold {
                    opt.reset();
                    opt.cache.simplex.forget();
                    opt.refine_cache.simplex.forget();
                }
                let a = opt.solve(&s).unwrap();
                assert_eq!(
                    a.status, b.status,
                    "{variant:?} {k} cold {cold}: {} / {} ({} LPs)",
                    a.reason, b.reason, b.lp_solves
                );
                assert!(
                    a.ratio == b.ratio || (a.ratio - b.ratio).abs() <= 1e-7,
                    "{variant:?} {k} cold {cold}: {} vs {}",
                    a.ratio,
                    b.ratio
                );
            }
        }
        assert_eq!(
            opt.cache.fallbacks - opt.cache.infeasible,
            0,
            "{variant:?}: {:?}",
            opt.cache
        );
        assert!(reference_failed < 12, "{variant:?}: {reference_failed}");
    }
}

#[test]
fn settings_are_validated() {
    let s = OptimiserSettings {
        tolerance: -1.0,
        ..Default::default()
    };
    assert!(TorqueOptimiser::new(shrimp(), masses(), s).is_err());
}

/// On these states the simplex's vertex and clarabel's interior point give the same torques, not
/// only the same ratio (the refine stage's optimum is unique there; on a climbing run 77 of 1301
/// solves differed by 1e-5 to 1.4e-3 N·m, see docs/notes/NOTES-lp.md).
#[test]
fn the_torques_match_clarabel_not_only_the_ratio() {
    let mut seed = 7u64;
    let mut uniform = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let settings = OptimiserSettings::default();
    let mut opt = TorqueOptimiser::new(shrimp(), masses(), settings).unwrap();
    let mut reference = TorqueOptimiser::new(shrimp(), masses(), settings).unwrap();
    reference.cache.clarabel_only = true;
    reference.refine_cache.clarabel_only = true;
    let mut diffs = vec![];
    for k in 0..100 {
        let mut in_contact = [true; 6];
        if k % 3 == 0 {
            in_contact[(k / 3) % 6] = false;
        }
        let s = TractionState {
            bogie: [0.3 * uniform(), 0.3 * uniform()],
            fork: 0.2 * uniform(),
            steering: [0.0; 2],
            roll: 0.1 * uniform(),
            pitch: 0.3 * uniform(),
            contact_angle: std::array::from_fn(|_| 0.5 * uniform()),
            in_contact,
            fork_spring_torque_nm: 0.6,
        };
        let (a, b) = (opt.solve(&s).unwrap(), reference.solve(&s).unwrap());
        if a.ok() && b.ok() || a.status == Status::LiftedWheel && b.status == a.status {
            let d = (0..6)
                .map(|i| (a.torques[i] - b.torques[i]).abs())
                .fold(0.0, f64::max);
            let sa: f64 = a.traction.iter().map(|t| t.abs()).sum();
            let sb: f64 = b.traction.iter().map(|t| t.abs()).sum();
            diffs.push((d, sa - sb, a.ratio - b.ratio));
        }
    }
    assert!(diffs.len() > 90, "{} comparable states", diffs.len());
    for (k, (dtau, dsum, dratio)) in diffs.iter().enumerate() {
        assert!(
            *dtau < 1e-5 && dsum.abs() < 1e-4 && dratio.abs() < 1e-8,
            "state {k}: torques {dtau:e} N·m, total traction {dsum:e} N, ratio {dratio:e}"
        );
    }
}
