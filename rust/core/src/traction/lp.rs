//! A dense LP solver for the optimiser's small problems:
//!
//! ```text
//! minimise  c . x   over x in R^n (free)
//! s.t.      A x <= b                      (m rows, dense)
//! ```
//!
//! The method is the simplex method on the inequality form (equivalently, the dual simplex on the
//! standard-form dual `max -b.l, A^T l = -c, l >= 0`): a *basis* is a set of `n` rows whose matrix
//! `B` is nonsingular; its point is `x = B^-1 b_B` and its multipliers `l = -B^-T c`. The explicit
//! inverse `B^-1` is kept and updated by one rank-one column operation per pivot (`O(n^2)`), and
//! recomputed by Gauss-Jordan elimination with partial pivoting every
//! [`LpSettings::refactor_every`] pivots. Free variables enter through *pseudo-rows* `e_j . x =
//! x_j`: a basis may hold them, they leave as soon as their multiplier is nonzero (in whichever
//! direction lowers the cost) and never come back, so no bounds on `x` are needed.
//!
//! - **Primal** (from a primal-feasible basis): the row with the most negative multiplier leaves
//!   (a pseudo-row with a nonzero one first); the blocking row enters, chosen by the two-pass ratio
//!   test of Harris (among the rows blocking within the tolerance, the largest `|a_i . d|`). When
//!   no multiplier is negative the basis is optimal; the pseudo-rows left are then driven out at
//!   zero cost where a row blocks within `1e6 (1 + |x|_inf)` (a longer step along a near-recession
//!   direction only loses the point's accuracy), so that the basis kept for the warm start is a
//!   vertex. The start: the kept basis as it is when it has `n` rows, else its independent rows
//!   completed by pseudo-rows (Gram-Schmidt).
//! - **Dual** (from a dual-feasible basis that is not primal feasible: the usual warm start when
//!   only `b` or `A` moved): the most violated row enters, the row leaving is the dual ratio test's
//!   (Harris again). No candidate is a Farkas certificate: infeasible.
//! - **Phase 1** (cold, or a warm basis neither primal nor dual feasible): the primal method on
//!   `min s s.t. A x - s <= b, s >= 0` from the start point (the previous solution, or 0) and the
//!   most violated row, stopped as soon as `s` reaches 0; its basis, less the row of `s`, starts
//!   the second phase. `s > 0` at the optimum: infeasible (clarabel has the last word in the
//!   optimiser).
//!
//! Anti-cycling: after [`LpSettings::bland_after`] consecutive degenerate pivots (a step of zero
//! length) the rest of the solve uses Bland's smallest-index rule for both choices; the iteration
//! limit is the last safeguard.
//!
//! Tolerances (rows are normalised to unit length internally, so that they are distances): a row
//! is satisfied when `a_i . x - b_i <= primal_tol (1 + |b_i|)`; a multiplier is negative when below
//! `-dual_tol max(1, |c|_inf)`; a pivot `|a_i . d|` counts when above `pivot_tol |d|_inf`. Every
//! answer marked optimal has passed a check of the optimality conditions with the final inverse
//! (rows within 10 primal tolerances, multipliers within 10 dual tolerances, the basis rows active);
//! failing it, the inverse is recomputed and the primal method resumed once, then
//! [`LpStatus::Numerical`].
//!
//! The buffers are kept between solves: a warm solve whose kept basis is primal or dual feasible
//! makes no allocation (the cold paths make a few small ones). The last optimal basis (its rows) is
//! the next solve's start when the size is the same.

/// A dense LP `min c.x s.t. A x <= b`, `x` free; `A` row-major.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DenseLp {
    m: usize,
    n: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
}

impl DenseLp {
    /// An all-zero LP with `m` rows and `n` variables.
    pub fn new(m: usize, n: usize) -> Self {
        let mut lp = DenseLp::default();
        lp.reset(m, n);
        lp
    }

    /// Zeroes the LP and gives it `m` rows and `n` variables (keeping the buffers).
    pub fn reset(&mut self, m: usize, n: usize) {
        self.m = m;
        self.n = n;
        self.a.clear();
        self.a.resize(m * n, 0.0);
        self.b.clear();
        self.b.resize(m, 0.0);
        self.c.clear();
        self.c.resize(n, 0.0);
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.m
    }

    /// Number of variables.
    pub fn cols(&self) -> usize {
        self.n
    }

    /// Row `i` of `A`.
    pub fn row(&self, i: usize) -> &[f64] {
        &self.a[i * self.n..(i + 1) * self.n]
    }

    /// Row `i` of `A`, to fill.
    pub fn row_mut(&mut self, i: usize) -> &mut [f64] {
        &mut self.a[i * self.n..(i + 1) * self.n]
    }

    /// `b`.
    pub fn b(&self) -> &[f64] {
        &self.b
    }

    /// `b`, to fill.
    pub fn b_mut(&mut self) -> &mut [f64] {
        &mut self.b
    }

    /// `c`.
    pub fn c(&self) -> &[f64] {
        &self.c
    }

    /// `c`, to fill.
    pub fn c_mut(&mut self) -> &mut [f64] {
        &mut self.c
    }

    /// `A` column-major (as clarabel stores a dense matrix).
    pub fn column_major(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.m * self.n);
        for j in 0..self.n {
            out.extend((0..self.m).map(|i| self.a[i * self.n + j]));
        }
        out
    }

    /// The largest violation `max_i (a_i . x - b_i) / (1 + |b_i|)` (0 if none) over rows of unit
    /// length (each row divided by its norm).
    pub fn violation(&self, x: &[f64]) -> f64 {
        (0..self.m)
            .map(|i| {
                let row = self.row(i);
                let norm = row.iter().map(|v| v * v).sum::<f64>().sqrt();
                let ax: f64 = row.iter().zip(x).map(|(a, x)| a * x).sum();
                let s = if norm > 0.0 { 1.0 / norm } else { 1.0 };
                ((ax - self.b[i]) * s / (1.0 + (self.b[i] * s).abs())).max(0.0)
            })
            .fold(0.0, f64::max)
    }
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LpStatus {
    /// The optimum (checked).
    Optimal,
    /// No `x` satisfies `A x <= b`.
    Infeasible,
    /// The cost has no lower bound on the feasible set.
    Unbounded,
    /// [`LpSettings::max_iter`] pivots were not enough.
    IterationLimit,
    /// A singular basis or a failed optimality check.
    Numerical,
}

/// Tolerances and limits (see the module's documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LpSettings {
    /// Largest violation of a unit row, relative to `1 + |b_i|`.
    pub primal_tol: f64,
    /// Most negative multiplier, relative to `max(1, |c|_inf)`.
    pub dual_tol: f64,
    /// Smallest pivot, relative to the largest entry of the direction.
    pub pivot_tol: f64,
    /// Largest number of pivots per solve (0: `20 (m + n) + 50`).
    pub max_iter: usize,
    /// Pivots between two recomputations of the inverse.
    pub refactor_every: usize,
    /// Consecutive degenerate pivots after which Bland's rule is used.
    pub bland_after: usize,
}

impl Default for LpSettings {
    fn default() -> Self {
        LpSettings {
            primal_tol: 1e-9,
            dual_tol: 1e-9,
            pivot_tol: 1e-9,
            max_iter: 0,
            refactor_every: 32,
            bland_after: 12,
        }
    }
}

/// Counters over the solver's life (for benchmarks and tests).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LpStats {
    /// Solves.
    pub solves: usize,
    /// Solves started from the kept basis that was primal feasible.
    pub warm_primal: usize,
    /// Solves started from the kept basis that was dual feasible.
    pub warm_dual: usize,
    /// Solves that needed phase 1.
    pub phase1: usize,
    /// Pivots.
    pub pivots: usize,
}

/// Pseudo-row `j` (the free variable `x_j` held at its value) is the basis member `PSEUDO | j`.
const PSEUDO: usize = 1 << 40;
/// Smallest residual (sine of the angle to the span of the rows already chosen) for a row to join
/// a basis built from a list of candidates.
const CRASH_INDEPENDENCE: f64 = 1e-5;
/// Smallest pivot of the Gauss-Jordan elimination (the rows have unit length).
const SINGULAR: f64 = 1e-11;

/// The solver and its buffers; keeps the last optimal basis for the next solve of the same size.
#[derive(Debug, Clone, Default)]
pub struct LpSolver {
    /// Tolerances and limits.
    pub settings: LpSettings,
    /// Counters.
    pub stats: LpStats,
    // The working problem (row-normalised; with the column of s and its row in phase 1).
    rows: usize,
    cols: usize,
    phase1: bool,
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    ftol: Vec<f64>,
    dtol: f64,
    // The basis: members, their right-hand sides, B^-1 (row-major), which rows are in it.
    basis: Vec<usize>,
    rhs: Vec<f64>,
    binv: Vec<f64>,
    in_basis: Vec<bool>,
    stuck: Vec<bool>,
    // Work vectors.
    x: Vec<f64>,
    lam: Vec<f64>,
    d: Vec<f64>,
    g: Vec<f64>,
    alpha: Vec<f64>,
    slack: Vec<f64>,
    scratch: Vec<f64>,
    cand: Vec<usize>,
    updates: usize,
    iterations: usize,
    max_iter: usize,
    degenerate: usize,
    bland: bool,
    // The answer and the warm start.
    solution: Vec<f64>,
    objective: f64,
    warm: Vec<usize>,
    warm_size: (usize, usize),
}

impl LpSolver {
    /// A solver with these settings.
    pub fn new(settings: LpSettings) -> Self {
        LpSolver {
            settings,
            ..Default::default()
        }
    }

    /// The last solve's point (valid when it returned [`LpStatus::Optimal`]).
    pub fn solution(&self) -> &[f64] {
        &self.solution
    }

    /// The last solve's cost `c . x`.
    pub fn objective(&self) -> f64 {
        self.objective
    }

    /// Pivots of the last solve.
    pub fn iterations(&self) -> usize {
        self.iterations
    }

    /// Forgets the kept basis (the next solve starts cold).
    pub fn forget(&mut self) {
        self.warm.clear();
        self.warm_size = (0, 0);
    }

    /// Solves `lp`, starting from the kept basis when it has the same size.
    pub fn solve(&mut self, lp: &DenseLp) -> LpStatus {
        let (m, n) = (lp.m, lp.n);
        self.stats.solves += 1;
        self.iterations = 0;
        self.degenerate = 0;
        self.bland = false;
        self.max_iter = match self.settings.max_iter {
            0 => 20 * (m + n) + 50,
            k => k,
        };
        self.solution.clear();
        self.solution.resize(n, 0.0);
        self.objective = f64::NAN;
        if lp.a.len() != m * n || lp.b.len() != m || lp.c.len() != n {
            return LpStatus::Numerical;
        }
        if lp
            .a
            .iter()
            .chain(&lp.b)
            .chain(&lp.c)
            .any(|v| !v.is_finite())
        {
            return LpStatus::Numerical;
        }
        // A zero row is either always satisfied or never.
        for i in 0..m {
            if lp.row(i).iter().all(|v| *v == 0.0) && lp.b[i] < -self.settings.primal_tol {
                return LpStatus::Infeasible;
            }
        }
        let mut status = None;
        let mut start: Option<Vec<f64>> = None;
        if self.warm_size == (m, n) && !self.warm.is_empty() {
            self.load(lp, false);
            let mut cand = std::mem::take(&mut self.cand);
            cand.clear();
            cand.extend_from_slice(&self.warm);
            // A full basis of rows is taken as it is; otherwise (or if it became singular) the
            // independent rows among it, completed by pseudo-rows.
            let full = cand.len() == n && {
                self.set_basis(&cand, &[]);
                self.factor()
            };
            if !full {
                self.crash(&cand, None);
            }
            self.cand = cand;
            if full || self.factor() {
                self.compute_x();
                if self.primal_feasible() {
                    self.stats.warm_primal += 1;
                    status = Some(self.primal());
                } else {
                    self.compute_lam();
                    if self.dual_feasible() {
                        self.stats.warm_dual += 1;
                        status = Some(match self.dual() {
                            LpStatus::Optimal => self.primal(),
                            other => other,
                        });
                    }
                }
                if !matches!(status, Some(LpStatus::Optimal | LpStatus::Infeasible)) {
                    status = None;
                    start = Some(self.x[..n].to_vec());
                }
            }
        }
        let status = match status {
            Some(s) => s,
            None => self.cold(lp, start.as_deref()),
        };
        let status = if status == LpStatus::Optimal {
            self.verify()
        } else {
            status
        };
        self.stats.pivots += self.iterations;
        if status == LpStatus::Optimal {
            self.solution.copy_from_slice(&self.x[..n]);
            self.objective = lp.c.iter().zip(&self.solution).map(|(c, x)| c * x).sum();
            self.warm.clear();
            let real = self.basis.iter().copied().filter(|k| *k < m);
            self.warm.extend(real);
            self.warm_size = (m, n);
        } else {
            self.forget();
        }
        status
    }

    /// From a start point (or 0): the second phase directly if it is feasible, else phase 1 first.
    fn cold(&mut self, lp: &DenseLp, start: Option<&[f64]>) -> LpStatus {
        let (m, n) = (lp.m, lp.n);
        self.load(lp, false);
        self.x.clear();
        match start {
            Some(p) => self.x.extend_from_slice(p),
            None => self.x.resize(n, 0.0),
        }
        self.compute_slack();
        if !self.primal_feasible_slack() {
            self.stats.phase1 += 1;
            match self.phase_one(lp) {
                LpStatus::Optimal => {}
                other => return other,
            }
            // The rows active at the feasible point (the phase-1 basis less the row of s) start
            // the second phase.
            let mut cand = std::mem::take(&mut self.cand);
            cand.clear();
            cand.extend(self.basis.iter().copied().filter(|k| {
                if k & PSEUDO != 0 {
                    (k & !PSEUDO) < n
                } else {
                    *k < m
                }
            }));
            let point = self.x[..n].to_vec();
            self.load(lp, false);
            self.crash(&cand, Some(&point));
            self.cand = cand;
        } else {
            let mut cand = std::mem::take(&mut self.cand);
            cand.clear();
            cand.extend((0..m).filter(|i| self.slack[*i] <= self.ftol[*i]));
            let point = self.x.clone();
            self.crash(&cand, Some(&point));
            self.cand = cand;
        }
        if !self.factor() {
            return LpStatus::Numerical;
        }
        self.compute_x();
        self.primal()
    }

    /// Phase 1 from `self.x` (infeasible): `min s` over `A x - s <= b, s >= 0`, stopped at `s = 0`.
    fn phase_one(&mut self, lp: &DenseLp) -> LpStatus {
        let (m, n) = (lp.m, lp.n);
        let x0: Vec<f64> = self.x[..n].to_vec();
        self.load(lp, true);
        let mut worst = (0, f64::NEG_INFINITY);
        for i in 0..m {
            let ax: f64 = self.a[i * (n + 1)..i * (n + 1) + n]
                .iter()
                .zip(&x0)
                .map(|(a, x)| a * x)
                .sum();
            if ax - self.b[i] > worst.1 {
                worst = (i, ax - self.b[i]);
            }
        }
        let mut cand = std::mem::take(&mut self.cand);
        cand.clear();
        cand.extend((0..n).map(|j| PSEUDO | j));
        cand.push(worst.0);
        let mut point = x0;
        point.push(worst.1);
        self.set_basis(&cand, &point);
        self.cand = cand;
        if !self.factor() {
            return LpStatus::Numerical;
        }
        self.compute_x();
        let status = self.primal();
        let s = self.x[n];
        match status {
            LpStatus::Optimal if s > self.ftol[m] => LpStatus::Infeasible,
            LpStatus::Optimal => LpStatus::Optimal,
            LpStatus::Unbounded => LpStatus::Numerical,
            other => other,
        }
    }

    /// Copies `lp` into the working problem, rows normalised (phase 1: with the column of `s`).
    fn load(&mut self, lp: &DenseLp, phase1: bool) {
        let (m, n) = (lp.m, lp.n);
        let (rows, cols) = if phase1 { (m + 1, n + 1) } else { (m, n) };
        self.rows = rows;
        self.cols = cols;
        self.phase1 = phase1;
        self.a.clear();
        self.a.resize(rows * cols, 0.0);
        self.b.clear();
        self.b.resize(rows, 0.0);
        self.ftol.clear();
        self.ftol.resize(rows, self.settings.primal_tol);
        self.c.clear();
        self.c.resize(cols, 0.0);
        for i in 0..m {
            let row = lp.row(i);
            let norm = row.iter().map(|v| v * v).sum::<f64>().sqrt();
            let s = if norm > 0.0 { 1.0 / norm } else { 1.0 };
            for (dst, v) in self.a[i * cols..i * cols + n].iter_mut().zip(row) {
                *dst = v * s;
            }
            if phase1 {
                self.a[i * cols + n] = -1.0;
            }
            self.b[i] = lp.b[i] * s;
            self.ftol[i] = self.settings.primal_tol * (1.0 + self.b[i].abs());
        }
        if phase1 {
            self.a[m * cols + n] = -1.0;
            self.c[n] = 1.0;
        } else {
            self.c.copy_from_slice(&lp.c);
        }
        let cmax = self.c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        self.dtol = self.settings.dual_tol * cmax.max(1.0);
        for v in [
            &mut self.x,
            &mut self.lam,
            &mut self.d,
            &mut self.g,
            &mut self.rhs,
        ] {
            v.resize(cols, 0.0);
        }
        self.alpha.resize(rows, 0.0);
        self.slack.resize(rows, 0.0);
        self.in_basis.clear();
        self.in_basis.resize(rows, false);
        self.stuck.clear();
        self.stuck.resize(cols, false);
    }
}

mod simplex;
#[cfg(test)]
mod tests;
