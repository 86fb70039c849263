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
//! is below `tolerance`. Each LP
//! (built in [`super::problem`]) is solved by the dense simplex of [`super::lp`], warm-started
//! from the previous LP's optimal basis, with clarabel as the fallback when the simplex reports
//! anything but an optimum or its point fails a residual check. The previous cycle's optimum is the next cycle's `rho_0` (warm start):
//! when the state changes little, two LPs suffice.
//!
//! The optimum is degenerate: only the worst wheel is pinned at `rho*`, and the LP's vertex
//! solutions put every wheel at that ratio, some braking against the others. A second LP
//! (`refine`) picks, among the torque sets with ratio `rho*`, the one with the least total
//! tangential force, so that the wheels do not fight (the squeeze slips first in practice).
//!
//! Tangential components are all bounded by the same ratio: the quasi-static equations leave
//! internal forces free, and without the bound an optimiser would use opposing lateral forces as
//! a free squeeze (MODELLING.md). `N_cap` bounds the LP (a wheel carrying more than `N_cap` is not
//! a state of this rover).

use super::lp::{DenseLp, LpSolver, LpStatus};
use super::model::{model_for_valid_rover, PartMasses, QuasiStaticModel, TractionState, Variant};
use super::problem::{Lp, LpOutcome};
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
    /// Use the last optimum as the next starting ratio, and the LPs' last optimal bases as their
    /// starting bases; off, every solve starts afresh and depends on its state alone.
    pub warm_start: bool,
    /// Second stage: among the optimal torque sets, the one with the least total traction.
    pub refine: bool,
}

impl Default for OptimiserSettings {
    fn default() -> Self {
        OptimiserSettings {
            variant: Variant::Paper,
            max_lp_solves: 30,
            tolerance: 1e-8,
            normal_cap: 5.0,
            warm_start: true,
            refine: true,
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
    cache: SolverCache,
    refine_cache: SolverCache,
}

/// clarabel kept between LPs of the same size: only `A` and `b` change, so the set-up
/// (allocation, symbolic factorisation) is paid once.
#[derive(Default)]
pub(super) struct ClarabelCache {
    solver: Option<(usize, usize, DefaultSolver<f64>)>,
}

/// One kind of LP's solvers: the dense simplex ([`LpSolver`], warm-started from its last optimal
/// basis) and clarabel, the fallback when the simplex reports anything but an optimum or its
/// point fails the residual check.
#[derive(Default)]
pub(super) struct SolverCache {
    lp: DenseLp,
    simplex: LpSolver,
    clarabel: ClarabelCache,
    /// LPs handed to clarabel.
    fallbacks: usize,
    /// Of those, LPs the simplex found infeasible (clarabel has the last word).
    infeasible: usize,
    /// Solve with clarabel only (the reference in tests).
    clarabel_only: bool,
}

impl Clone for SolverCache {
    fn clone(&self) -> Self {
        SolverCache::default()
    }
}

impl std::fmt::Debug for SolverCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "SolverCache({:?}, {} fallbacks, {} on infeasible LPs)",
            self.simplex.stats, self.fallbacks, self.infeasible
        )
    }
}

/// Largest row violation (unit rows, relative to `1 + |b_i|`) of a simplex optimum accepted
/// without clarabel.
const RESIDUAL_CHECK: f64 = 2e-8;

impl SolverCache {
    /// Solves `self.lp`: the simplex, else clarabel.
    fn run(&mut self) -> Result<Vec<f64>, LpOutcome> {
        if !self.clarabel_only {
            let status = self.simplex.solve(&self.lp);
            if status == LpStatus::Optimal
                && self.lp.violation(self.simplex.solution()) <= RESIDUAL_CHECK
            {
                return Ok(self.simplex.solution().to_vec());
            }
            self.infeasible += usize::from(status == LpStatus::Infeasible);
        }
        self.fallbacks += 1;
        clarabel_lp(&self.lp, &mut self.clarabel)
    }
}

impl Lp<'_> {
    /// The Dinkelbach LP at `rho`, `scale` ([`Lp::dinkelbach_lp`]) solved.
    fn solve(&self, rho: f64, scale: &[f64; N_WHEELS], cache: &mut SolverCache) -> LpOutcome {
        self.dinkelbach_lp(rho, scale, &mut cache.lp);
        let k = cache.lp.cols() - 1;
        match cache.run() {
            Ok(x) => LpOutcome::Solved {
                u: self.lift(&x),
                z: x[k],
            },
            Err(e) => e,
        }
    }

    /// The refine LP at `rho` ([`Lp::refine_lp`]) solved.
    fn refine(&self, rho: f64, cache: &mut SolverCache) -> LpOutcome {
        self.refine_lp(rho, &mut cache.lp);
        match cache.run() {
            Ok(x) => LpOutcome::Solved {
                u: self.lift(&x),
                z: 0.0,
            },
            Err(e) => e,
        }
    }
}

/// Solves `min c.x` s.t. `A x <= b` with clarabel (A dense, every entry stored so that a cached
/// solver of the same size takes new values in place).
pub(super) fn clarabel_lp(lp: &DenseLp, cache: &mut ClarabelCache) -> Result<Vec<f64>, LpOutcome> {
    let (m, nvar) = (lp.rows(), lp.cols());
    let nzval: Vec<f64> = lp.column_major();
    let (b, q) = (lp.b(), lp.c());
    let reuse = matches!(&cache.solver, Some((mm, nn, _)) if *mm == m && *nn == nvar);
    if reuse {
        if let Some((_, _, solver)) = cache.solver.as_mut() {
            if solver.update_A(&nzval).is_err()
                || solver.update_b(&b.to_vec()).is_err()
                || solver.update_q(&q.to_vec()).is_err()
            {
                cache.solver = None;
            }
        }
    } else {
        cache.solver = None;
    }
    if cache.solver.is_none() {
        let colptr: Vec<usize> = (0..=nvar).map(|j| j * m).collect();
        let rowval: Vec<usize> = (0..nvar).flat_map(|_| 0..m).collect();
        let a = CscMatrix::new(m, nvar, colptr, rowval, nzval);
        let p = CscMatrix::<f64>::zeros((nvar, nvar));
        let cones = [SupportedConeT::NonnegativeConeT(m)];
        let settings = match DefaultSettingsBuilder::default()
            .verbose(false)
            .tol_gap_abs(1e-9)
            .tol_gap_rel(1e-9)
            .tol_feas(1e-9)
            .equilibrate_enable(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .max_iter(100)
            .build()
        {
            Ok(s) => s,
            Err(e) => return Err(LpOutcome::Failed(format!("solver settings: {e:?}"))),
        };
        match DefaultSolver::new(&p, q, &a, b, &cones, settings) {
            Ok(s) => cache.solver = Some((m, nvar, s)),
            Err(e) => return Err(LpOutcome::Failed(format!("solver set-up: {e:?}"))),
        }
    }
    let Some((_, _, solver)) = cache.solver.as_mut() else {
        return Err(LpOutcome::Failed("no solver".into()));
    };
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            if sol.x.iter().any(|x| !x.is_finite()) {
                return Err(LpOutcome::Failed(
                    "the LP solver returned non-finite values".into(),
                ));
            }
            Ok(sol.x.clone())
        }
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            Err(LpOutcome::Infeasible)
        }
        other => Err(LpOutcome::Failed(format!(
            "the LP solver stopped with status {other:?}"
        ))),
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
            cache: SolverCache::default(),
            refine_cache: SolverCache::default(),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &OptimiserSettings {
        &self.settings
    }

    /// Forgets the warm start (the last optimum and the LPs' kept bases).
    pub fn reset(&mut self) {
        self.last_ratio = None;
        self.last_normal = None;
        self.cache.simplex.forget();
        self.refine_cache.simplex.forget();
    }

    /// The model `M`, `R` for `state`.
    pub fn model(&self, state: &TractionState) -> Result<QuasiStaticModel, TractionError> {
        model_for_valid_rover(&self.geometry, &self.masses, state, self.settings.variant)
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
        if !self.settings.warm_start {
            // no history: the kept bases would change the optimum's last bits between calls
            self.cache.simplex.forget();
            self.refine_cache.simplex.forget();
        }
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
        let lp = match Lp::new(
            &model,
            state.in_contact,
            self.geometry.max_wheel_torque_nm,
            self.settings.normal_cap * weight,
        ) {
            Ok(lp) => lp,
            Err(no_solution) => {
                let (status, reason) = if no_solution {
                    (
                        Status::Infeasible,
                        "the equilibrium equations have no solution for the wheels in contact",
                    )
                } else {
                    (
                        Status::SolverFailed,
                        "the factorisation of the equilibrium equations failed",
                    )
                };
                return Ok(self.fallback(state, status, reason.into(), 0, start));
            }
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
            match lp.solve(rho, &scale, &mut self.cache) {
                LpOutcome::Solved { u, z } => {
                    let achieved = lp.ratio(&u);
                    // Upper bound: `achieved`. Lower bound: some wheel has |T*| - rho N* >= z s, so
                    // rho* >= rho + z max(s / N*). N* is unknown; near convergence the LP's normal
                    // forces N are within a few per cent of it: the factor is max(s / N) over the
                    // wheels in contact, at least 1.1 (s far from N, as after a jump of the state,
                    // must not stop the iteration early).
                    let factor = (0..N_WHEELS)
                        .filter(|i| state.in_contact[*i])
                        .map(|i| scale[i] / u[model.variant.normal_col(i)].max(floor))
                        .fold(1.1, f64::max);
                    let gap = achieved - (rho + factor * z.min(0.0));
                    for (i, s) in scale.iter_mut().enumerate() {
                        *s = u[model.variant.normal_col(i)].max(floor);
                    }
                    if best.as_ref().is_none_or(|(_, b)| achieved < *b) {
                        best = Some((u, achieved));
                    }
                    if z.abs() <= tol || (z < 0.0 && gap <= 10.0 * tol) {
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
        let mut ratio = ratio;
        if self.settings.refine {
            solves += 1;
            if let LpOutcome::Solved { u: refined, .. } =
                lp.refine(ratio * (1.0 + 1e-8) + 1e-10, &mut self.refine_cache)
            {
                let r = lp.ratio(&refined);
                if r.is_finite() && r <= ratio + 1e-7 {
                    u = refined;
                    ratio = ratio.max(r);
                }
            }
        }
        for i in (0..N_WHEELS).filter(|i| !state.in_contact[*i]) {
            for c in lp.tangential(i).chain([v.normal_col(i), v.torque_col(i)]) {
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
mod tests;
