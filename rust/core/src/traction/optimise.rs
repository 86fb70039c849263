//! The slip-minimising torques (paper Sect. 4, Eq. 2): among all `U` with `M U = R`, the one
//! minimising the largest traction-to-normal ratio over the wheels.
//!
//! ```text
//! minimise  rho  over U, rho
//! s.t.      M U = R
//!           |T_i| <= rho N_i,  |L_i| <= rho N_i     (every tangential component, lateral too)
//!           0 <= N_i <= N_cap,  |tau_i| <= tau_max
//! ```
//!
//! The product `rho N_i` makes the problem quasi-convex, not an LP. For a fixed `rho` it is one;
//! solero solves it by the Dinkelbach-type iteration for generalised fractional programs of
//! Crouzeix, Ferland & Schaible (1985): with `F(rho) = min_U max_k (|T_k| - rho N_k) / N_k^(j)`
//! (an LP in `U` and an epigraph variable `z`; `N^(j)` the previous iterate's normal forces),
//! `F` is decreasing and `F(rho*) = 0`; from any `rho_0`, `rho_{j+1} = max_k |T_k| / N_k` at the
//! LP's minimiser, and `rho_j` falls to `rho*` superlinearly (the scaling by `N^(j)` is what makes
//! it superlinear; without it the convergence is linear). The iteration stops when `|F(rho_j)|`
//! is below `tolerance`. Each LP is
//! solved with clarabel. The previous cycle's optimum is the next cycle's `rho_0` (warm start):
//! when the state changes little, two LPs suffice.
//!
//! Tangential components are all bounded by the same ratio: the quasi-static equations leave
//! internal forces free, and without the bound an optimiser would use opposing lateral forces as
//! a free squeeze (MODELLING.md). `N_cap` bounds the LP (a wheel carrying more than `N_cap` is not
//! a state of this rover).

use super::model::{quasi_static_model, PartMasses, QuasiStaticModel, TractionState, Variant};
use super::TractionError;
use crate::rover::{RoverGeometry, N_WHEELS, WHEEL_NAMES};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use std::time::Instant;

/// Settings of the optimiser. `tolerance` is on the scaled LP's optimum `z`, which has the
/// units of a ratio.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OptimiserSettings {
    /// The model's unknowns.
    pub variant: Variant,
    /// Largest number of LPs per solve.
    pub max_lp_solves: usize,
    /// Stop when the scaled `|F(rho)|` is below this (a ratio).
    pub tolerance: f64,
    /// Largest normal force on one wheel, as a multiple of the weight.
    pub normal_cap: f64,
    /// Use the last optimum as the next starting ratio.
    pub warm_start: bool,
}

impl Default for OptimiserSettings {
    fn default() -> Self {
        OptimiserSettings {
            variant: Variant::Paper,
            max_lp_solves: 30,
            tolerance: 1e-10,
            normal_cap: 5.0,
            warm_start: true,
        }
    }
}

impl OptimiserSettings {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), TractionError> {
        let bad = |name: &str, expected: &str| {
            Err(TractionError::Invalid {
                name: name.into(),
                expected: expected.into(),
            })
        };
        if self.max_lp_solves < 2 {
            return bad("max_lp_solves", "at least 2 LPs per solve");
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return bad("tolerance", "a finite tolerance > 0");
        }
        if !(self.normal_cap.is_finite() && self.normal_cap > 1.0) {
            return bad("normal_cap", "a finite multiple of the weight > 1");
        }
        Ok(())
    }
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// The optimum, every wheel in contact.
    Optimal,
    /// The optimum with the forces of the wheels not in contact held at zero (and their torques),
    /// and the equations of the joints that carry them dropped (the joint rests on a stop).
    LiftedWheel,
    /// No torques within the motors' limits keep the rover in equilibrium with `N_i >= 0`; the
    /// fallback (zero torques) is returned.
    Infeasible,
    /// The LP solver failed or the iteration did not converge; the fallback is returned.
    SolverFailed,
}

impl Status {
    /// `"optimal" | "lifted_wheel" | "infeasible" | "solver_failed"`.
    pub fn name(self) -> &'static str {
        match self {
            Status::Optimal => "optimal",
            Status::LiftedWheel => "lifted_wheel",
            Status::Infeasible => "infeasible",
            Status::SolverFailed => "solver_failed",
        }
    }
}

/// The optimiser's answer for one state.
#[derive(Debug, Clone, PartialEq)]
pub struct TorqueSolution {
    /// Wheel torques, N·m ([`WHEEL_NAMES`] order). Zero in the fallback, never NaN.
    pub torques: [f64; N_WHEELS],
    /// Traction forces, N.
    pub traction: [f64; N_WHEELS],
    /// Normal forces, N (the fallback: the weight shared equally among the wheels in contact).
    pub normal: [f64; N_WHEELS],
    /// Lateral forces, N (zero where the variant has none).
    pub lateral: [f64; N_WHEELS],
    /// The optimum `max_i |T_i| / N_i` (infinite in the fallback).
    pub ratio: f64,
    /// How the solve ended.
    pub status: Status,
    /// Why, in words (empty when optimal).
    pub reason: String,
    /// LPs solved.
    pub lp_solves: usize,
    /// Wall time of the solve (model and LPs), s.
    pub solve_time_s: f64,
    /// The full unknown vector `U` (zeros in the fallback).
    pub unknowns: Vec<f64>,
}

impl TorqueSolution {
    /// Whether the torques are the optimum for all six wheels.
    pub fn ok(&self) -> bool {
        self.status == Status::Optimal
    }
}

/// The optimiser: geometry, masses and settings, and the last optimum for the warm start.
#[derive(Debug, Clone)]
pub struct TorqueOptimiser {
    geometry: RoverGeometry,
    masses: PartMasses,
    settings: OptimiserSettings,
    last_ratio: Option<f64>,
    last_normal: Option<[f64; N_WHEELS]>,
}

/// One LP of the iteration: minimise z over (U, z).
struct Lp<'a> {
    model: &'a QuasiStaticModel,
    in_contact: [bool; N_WHEELS],
    tau_max: f64,
    n_cap: f64,
}

enum LpOutcome {
    Solved { u: Vec<f64>, z: f64 },
    Infeasible,
    Failed(String),
}

impl Lp<'_> {
    /// The tangential columns of wheel i.
    fn tangential(&self, i: usize) -> Vec<usize> {
        let v = self.model.variant;
        let mut c = vec![v.traction_col(i)];
        if let Some(l) = v.lateral_col(i) {
            c.push(l);
        }
        c
    }

    /// The LP at ratio `rho` with the epigraph variable scaled per wheel by `scale` (newtons: the
    /// previous iterate's normal forces, which makes the iteration superlinear).
    fn solve(&self, rho: f64, scale: &[f64; N_WHEELS]) -> LpOutcome {
        let v = self.model.variant;
        let n = v.n_unknowns();
        let nz = n; // index of z
        let nvar = n + 1;
        // Rows as (coefficients, b): equalities first (zero cone), then inequalities a x <= b.
        let mut eq: Vec<(Vec<(usize, f64)>, f64)> = Vec::new();
        let lifted = |i: usize| !self.in_contact[i];
        for row in 0..self.model.m.nrows() {
            // A joint whose wheel is off the ground rests on a stop or moves: its equation of
            // virtual work does not hold (rows 12, 13: bogies; 14: fork).
            let dropped = match row {
                12 => lifted(1) || lifted(3),
                13 => lifted(2) || lifted(4),
                14 => lifted(0),
                _ => false,
            };
            if dropped {
                continue;
            }
            let coeffs: Vec<(usize, f64)> = (0..n)
                .filter_map(|c| {
                    let a = self.model.m[(row, c)];
                    (a != 0.0).then_some((c, a))
                })
                .collect();
            eq.push((coeffs, self.model.r[row]));
        }
        let mut ineq: Vec<(Vec<(usize, f64)>, f64)> = Vec::new();
        for i in 0..N_WHEELS {
            let ncol = v.normal_col(i);
            if !self.in_contact[i] {
                for c in self.tangential(i).into_iter().chain([ncol]) {
                    eq.push((vec![(c, 1.0)], 0.0));
                }
                continue;
            }
            for c in self.tangential(i) {
                for s in [1.0, -1.0] {
                    ineq.push((vec![(c, s), (ncol, -rho), (nz, -scale[i])], 0.0));
                }
            }
            ineq.push((vec![(ncol, -1.0)], 0.0));
            ineq.push((vec![(ncol, 1.0)], self.n_cap));
        }
        for i in 0..N_WHEELS {
            let t = v.torque_col(i);
            ineq.push((vec![(t, 1.0)], self.tau_max));
            ineq.push((vec![(t, -1.0)], self.tau_max));
        }
        let (n_eq, n_ineq) = (eq.len(), ineq.len());
        let rows: Vec<_> = eq.into_iter().chain(ineq).collect();
        // Column-compressed A.
        let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); nvar];
        for (r, (coeffs, _)) in rows.iter().enumerate() {
            for &(c, a) in coeffs {
                cols[c].push((r, a));
            }
        }
        let mut colptr = Vec::with_capacity(nvar + 1);
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        colptr.push(0);
        for col in &cols {
            for &(r, a) in col {
                rowval.push(r);
                nzval.push(a);
            }
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(rows.len(), nvar, colptr, rowval, nzval);
        let b: Vec<f64> = rows.iter().map(|(_, b)| *b).collect();
        let p = CscMatrix::<f64>::zeros((nvar, nvar));
        let mut q = vec![0.0; nvar];
        q[nz] = 1.0;
        let cones = [
            SupportedConeT::ZeroConeT(n_eq),
            SupportedConeT::NonnegativeConeT(n_ineq),
        ];
        let settings = match DefaultSettingsBuilder::default()
            .verbose(false)
            .tol_gap_abs(1e-11)
            .tol_gap_rel(1e-11)
            .tol_feas(1e-11)
            .max_iter(100)
            .build()
        {
            Ok(s) => s,
            Err(e) => return LpOutcome::Failed(format!("solver settings: {e:?}")),
        };
        let mut solver = match DefaultSolver::new(&p, &q, &a, &b, &cones, settings) {
            Ok(s) => s,
            Err(e) => return LpOutcome::Failed(format!("solver set-up: {e:?}")),
        };
        solver.solve();
        let sol = &solver.solution;
        match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                if sol.x.iter().any(|x| !x.is_finite()) {
                    return LpOutcome::Failed("the LP solver returned non-finite values".into());
                }
                LpOutcome::Solved {
                    u: sol.x[..n].to_vec(),
                    z: sol.x[nz],
                }
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                LpOutcome::Infeasible
            }
            other => LpOutcome::Failed(format!("the LP solver stopped with status {other:?}")),
        }
    }

    /// `max_k |T_k| / N_k` over the wheels in contact (0 for a wheel with no load and no traction).
    fn ratio(&self, u: &[f64]) -> f64 {
        let v = self.model.variant;
        let scale = 1e-12 * self.model.weight_n;
        let mut worst: f64 = 0.0;
        for i in (0..N_WHEELS).filter(|i| self.in_contact[*i]) {
            let nf = u[v.normal_col(i)].max(0.0);
            for c in self.tangential(i) {
                let t = u[c].abs();
                if t <= scale {
                    continue;
                }
                worst = worst.max(if nf <= scale { f64::INFINITY } else { t / nf });
            }
        }
        worst
    }
}

impl TorqueOptimiser {
    /// A new optimiser. The motors' limit is `geometry.max_wheel_torque_nm`.
    pub fn new(
        geometry: RoverGeometry,
        masses: PartMasses,
        settings: OptimiserSettings,
    ) -> Result<Self, TractionError> {
        geometry.validate()?;
        masses.validate()?;
        settings.validate()?;
        Ok(TorqueOptimiser {
            geometry,
            masses,
            settings,
            last_ratio: None,
            last_normal: None,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &OptimiserSettings {
        &self.settings
    }

    /// Forgets the warm start.
    pub fn reset(&mut self) {
        self.last_ratio = None;
        self.last_normal = None;
    }

    /// The model `M`, `R` for `state`.
    pub fn model(&self, state: &TractionState) -> Result<QuasiStaticModel, TractionError> {
        quasi_static_model(&self.geometry, &self.masses, state, self.settings.variant)
    }

    fn fallback(
        &self,
        state: &TractionState,
        status: Status,
        reason: String,
        lp_solves: usize,
        start: Instant,
    ) -> TorqueSolution {
        let k = state.in_contact.iter().filter(|c| **c).count().max(1) as f64;
        let share = self.masses.total_kg * super::model::GRAVITY / k;
        let mut normal = [0.0; N_WHEELS];
        for (i, n) in normal.iter_mut().enumerate() {
            if state.in_contact[i] {
                *n = share;
            }
        }
        TorqueSolution {
            torques: [0.0; N_WHEELS],
            traction: [0.0; N_WHEELS],
            normal,
            lateral: [0.0; N_WHEELS],
            ratio: f64::INFINITY,
            status,
            reason,
            lp_solves,
            solve_time_s: start.elapsed().as_secs_f64(),
            unknowns: vec![0.0; self.settings.variant.n_unknowns()],
        }
    }

    /// The slip-minimising torques for `state`. Errors only for bad input; every other failure is
    /// a [`TorqueSolution`] whose status says what happened.
    pub fn solve(&mut self, state: &TractionState) -> Result<TorqueSolution, TractionError> {
        let start = Instant::now();
        let model = self.model(state)?;
        let weight = model.weight_n;
        if !state.in_contact.iter().any(|c| *c) {
            return Ok(self.fallback(
                state,
                Status::Infeasible,
                "no wheel is in contact with the ground".into(),
                0,
                start,
            ));
        }
        let lp = Lp {
            model: &model,
            in_contact: state.in_contact,
            tau_max: self.geometry.max_wheel_torque_nm,
            n_cap: self.settings.normal_cap * weight,
        };
        let tol = self.settings.tolerance;
        let mut rho = match (self.settings.warm_start, self.last_ratio) {
            (true, Some(r)) if r.is_finite() => r,
            _ => 0.0,
        };
        let floor = 1e-3 * weight / N_WHEELS as f64;
        let mut scale = [weight / N_WHEELS as f64; N_WHEELS];
        if let (true, Some(n)) = (self.settings.warm_start, self.last_normal) {
            for (s, n) in scale.iter_mut().zip(n) {
                *s = n.max(floor);
            }
        }
        let mut best: Option<(Vec<f64>, f64)> = None;
        let mut solves = 0;
        let mut converged = false;
        while solves < self.settings.max_lp_solves {
            solves += 1;
            match lp.solve(rho, &scale) {
                LpOutcome::Solved { u, z } => {
                    let achieved = lp.ratio(&u);
                    for (i, s) in scale.iter_mut().enumerate() {
                        *s = u[model.variant.normal_col(i)].max(floor);
                    }
                    if best.as_ref().is_none_or(|(_, b)| achieved < *b) {
                        best = Some((u, achieved));
                    }
                    if z.abs() <= tol || (z < 0.0 && achieved >= rho - 1e-13) {
                        converged = true;
                        break;
                    }
                    if !achieved.is_finite() {
                        // A wheel carries traction without load at this rho: raise rho.
                        rho = if rho > 0.0 { 2.0 * rho } else { 1.0 };
                        continue;
                    }
                    rho = achieved;
                }
                LpOutcome::Infeasible => {
                    return Ok(self.fallback(
                        state,
                        Status::Infeasible,
                        "no torques within the motors' limits keep the rover in static equilibrium with every normal force >= 0".into(),
                        solves,
                        start,
                    ));
                }
                LpOutcome::Failed(why) => {
                    return Ok(self.fallback(state, Status::SolverFailed, why, solves, start));
                }
            }
        }
        let Some((u, ratio)) = best else {
            return Ok(self.fallback(
                state,
                Status::SolverFailed,
                "no LP was solved".into(),
                solves,
                start,
            ));
        };
        if !converged || !ratio.is_finite() {
            return Ok(self.fallback(
                state,
                Status::SolverFailed,
                format!("the ratio iteration did not converge in {solves} LPs"),
                solves,
                start,
            ));
        }
        self.last_ratio = Some(ratio);
        let v = model.variant;
        let mut u = u;
        for i in (0..N_WHEELS).filter(|i| !state.in_contact[*i]) {
            for c in lp.tangential(i).into_iter().chain([v.normal_col(i), v.torque_col(i)]) {
                u[c] = 0.0;
            }
        }
        let mut sol = TorqueSolution {
            torques: [0.0; N_WHEELS],
            traction: [0.0; N_WHEELS],
            normal: [0.0; N_WHEELS],
            lateral: [0.0; N_WHEELS],
            ratio,
            status: Status::Optimal,
            reason: String::new(),
            lp_solves: solves,
            solve_time_s: 0.0,
            unknowns: u.clone(),
        };
        for i in 0..N_WHEELS {
            sol.torques[i] = u[v.torque_col(i)];
            sol.traction[i] = u[v.traction_col(i)];
            sol.normal[i] = u[v.normal_col(i)];
            sol.lateral[i] = v.lateral_col(i).map_or(0.0, |c| u[c]);
        }
        self.last_normal = Some(sol.normal);
        let lifted: Vec<&str> = (0..N_WHEELS)
            .filter(|i| !state.in_contact[*i])
            .map(|i| WHEEL_NAMES[i])
            .collect();
        if !lifted.is_empty() {
            sol.status = Status::LiftedWheel;
            sol.reason = format!(
                "not in contact: {}; their forces and torques are held at zero, the others optimised",
                lifted.join(", ")
            );
        }
        sol.solve_time_s = start.elapsed().as_secs_f64();
        Ok(sol)
    }
}

#[cfg(test)]
mod tests {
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
        assert!(res.amax() < 1e-6 * model.weight_n, "residual {}", res.amax());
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
        let lp = Lp {
            model: &model,
            in_contact: [true; 6],
            tau_max: 0.754,
            n_cap: 5.0 * model.weight_n,
        };
        let (mut lo, mut hi) = (0.0, 3.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            match lp.solve(mid, &[1.0; 6]) {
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
            warm.lp_solves <= cold.lp_solves && warm.lp_solves <= 3,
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

    #[test]
    fn settings_are_validated() {
        let s = OptimiserSettings {
            tolerance: -1.0,
            ..Default::default()
        };
        assert!(TorqueOptimiser::new(shrimp(), masses(), s).is_err());
    }
}
