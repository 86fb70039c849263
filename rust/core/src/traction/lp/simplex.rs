//! The basis of [`LpSolver`] and its pivots: the start bases, the inverse and its updates, the
//! ratio tests, the primal and dual iterations and the optimality check (see [`super`]).

use super::{LpSolver, LpStatus, CRASH_INDEPENDENCE, PSEUDO, SINGULAR};

/// Longest zero-cost step that drives a pseudo-row out of an optimal basis, relative to
/// `1 + |x|_inf`.
const DRIVE_OUT_REACH: f64 = 1e6;

impl LpSolver {
    /// Entry `j` of basis member `k`'s row.
    pub(super) fn coef(&self, k: usize, j: usize) -> f64 {
        if k & PSEUDO != 0 {
            if k & !PSEUDO == j {
                1.0
            } else {
                0.0
            }
        } else {
            self.a[k * self.cols + j]
        }
    }

    /// Sets the basis to exactly `members` (pseudo-rows at `point`'s values).
    pub(super) fn set_basis(&mut self, members: &[usize], point: &[f64]) {
        self.basis.clear();
        self.basis.extend_from_slice(members);
        self.in_basis.iter_mut().for_each(|v| *v = false);
        for (k, &mk) in members.iter().enumerate() {
            if mk & PSEUDO != 0 {
                self.rhs[k] = point.get(mk & !PSEUDO).copied().unwrap_or(0.0);
            } else {
                self.rhs[k] = self.b[mk];
                self.in_basis[mk] = true;
            }
        }
    }

    /// A basis from the candidates (in order, each kept if independent of those before it),
    /// completed by pseudo-rows at `point` (or 0).
    pub(super) fn crash(&mut self, cand: &[usize], point: Option<&[f64]>) {
        let n = self.cols;
        // Orthonormal rows of the span so far, in `scratch` (modified Gram-Schmidt, twice).
        self.scratch.clear();
        let mut chosen: Vec<usize> = Vec::with_capacity(n);
        let mut v = vec![0.0; n];
        let try_add = |scratch: &mut Vec<f64>, v: &mut [f64]| -> bool {
            let norm0 = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if norm0 == 0.0 {
                return false;
            }
            for _ in 0..2 {
                for q in scratch.chunks(n) {
                    let p: f64 = q.iter().zip(v.iter()).map(|(a, b)| a * b).sum();
                    v.iter_mut().zip(q).for_each(|(x, q)| *x -= p * q);
                }
            }
            let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if norm <= CRASH_INDEPENDENCE * norm0 {
                return false;
            }
            scratch.extend(v.iter().map(|x| x / norm));
            true
        };
        for &k in cand {
            if chosen.len() == n {
                break;
            }
            if chosen.contains(&k) || (k & PSEUDO == 0 && k >= self.rows) {
                continue;
            }
            for (j, vj) in v.iter_mut().enumerate() {
                *vj = self.coef(k, j);
            }
            if try_add(&mut self.scratch, &mut v) {
                chosen.push(k);
            }
        }
        while chosen.len() < n {
            // The unit vector farthest from the span.
            let mut best = (0, -1.0);
            for j in (0..n).filter(|j| !chosen.contains(&(PSEUDO | j))) {
                let res = 1.0 - self.scratch.chunks(n).map(|q| q[j] * q[j]).sum::<f64>();
                if res > best.1 {
                    best = (j, res);
                }
            }
            v.iter_mut().for_each(|x| *x = 0.0);
            v[best.0] = 1.0;
            try_add(&mut self.scratch, &mut v);
            chosen.push(PSEUDO | best.0);
        }
        let zeros = vec![0.0; n];
        self.set_basis(&chosen, point.unwrap_or(&zeros));
    }

    /// `B^-1` by Gauss-Jordan elimination with partial pivoting; false if `B` is singular.
    pub(super) fn factor(&mut self) -> bool {
        let n = self.cols;
        let w = 2 * n;
        self.scratch.clear();
        self.scratch.resize(n * w, 0.0);
        for k in 0..n {
            let mk = self.basis[k];
            for j in 0..n {
                self.scratch[k * w + j] = self.coef(mk, j);
            }
            self.scratch[k * w + n + k] = 1.0;
        }
        let s = &mut self.scratch;
        for col in 0..n {
            let mut p = col;
            for r in col + 1..n {
                if s[r * w + col].abs() > s[p * w + col].abs() {
                    p = r;
                }
            }
            let piv = s[p * w + col];
            if piv.abs() < SINGULAR {
                return false;
            }
            if p != col {
                for j in 0..w {
                    s.swap(p * w + j, col * w + j);
                }
            }
            let inv = 1.0 / piv;
            for j in 0..w {
                s[col * w + j] *= inv;
            }
            for r in (0..n).filter(|r| *r != col) {
                let f = s[r * w + col];
                if f != 0.0 {
                    for j in col..w {
                        s[r * w + j] -= f * s[col * w + j];
                    }
                }
            }
        }
        self.binv.clear();
        for i in 0..n {
            self.binv
                .extend_from_slice(&self.scratch[i * w + n..i * w + w]);
        }
        self.updates = 0;
        true
    }

    /// `x = B^-1 rhs`.
    pub(super) fn compute_x(&mut self) {
        let n = self.cols;
        for i in 0..n {
            let row = &self.binv[i * n..(i + 1) * n];
            self.x[i] = row.iter().zip(&self.rhs).map(|(a, r)| a * r).sum();
        }
    }

    /// `l = -B^-T c`.
    pub(super) fn compute_lam(&mut self) {
        let n = self.cols;
        self.lam.iter_mut().for_each(|l| *l = 0.0);
        for i in 0..n {
            let ci = self.c[i];
            if ci != 0.0 {
                let row = &self.binv[i * n..(i + 1) * n];
                self.lam.iter_mut().zip(row).for_each(|(l, b)| *l -= ci * b);
            }
        }
    }

    /// `slack_i = b_i - a_i . x` for every row.
    pub(super) fn compute_slack(&mut self) {
        let n = self.cols;
        for i in 0..self.rows {
            let ax: f64 = self.a[i * n..(i + 1) * n]
                .iter()
                .zip(&self.x)
                .map(|(a, x)| a * x)
                .sum();
            self.slack[i] = self.b[i] - ax;
        }
    }

    pub(super) fn primal_feasible_slack(&self) -> bool {
        (0..self.rows).all(|i| self.in_basis[i] || self.slack[i] >= -self.ftol[i])
    }

    pub(super) fn primal_feasible(&mut self) -> bool {
        self.compute_slack();
        self.primal_feasible_slack()
    }

    pub(super) fn dual_feasible(&self) -> bool {
        self.basis.iter().zip(&self.lam).all(|(k, l)| {
            if k & PSEUDO != 0 {
                l.abs() <= self.dtol
            } else {
                *l >= -self.dtol
            }
        })
    }

    /// Replaces basis member `k` by row `r`; `self.g` must hold `a_r^T B^-1`.
    pub(super) fn pivot(&mut self, k: usize, r: usize) {
        let n = self.cols;
        let gk = self.g[k];
        for i in 0..n {
            let bik = self.binv[i * n + k] / gk;
            self.binv[i * n + k] = bik;
            if bik != 0.0 {
                for j in (0..n).filter(|j| *j != k) {
                    self.binv[i * n + j] -= bik * self.g[j];
                }
            }
        }
        let old = self.basis[k];
        if old & PSEUDO == 0 {
            self.in_basis[old] = false;
        }
        self.basis[k] = r;
        self.rhs[k] = self.b[r];
        self.in_basis[r] = true;
        self.updates += 1;
        self.iterations += 1;
    }

    /// `g = a_r^T B^-1`.
    pub(super) fn compute_g(&mut self, r: usize) {
        let n = self.cols;
        self.g.iter_mut().for_each(|g| *g = 0.0);
        for i in 0..n {
            let ai = self.a[r * n + i];
            if ai != 0.0 {
                let row = &self.binv[i * n..(i + 1) * n];
                self.g.iter_mut().zip(row).for_each(|(g, b)| *g += ai * b);
            }
        }
    }

    /// After a pivot: the new point, periodic recomputation of the inverse, degeneracy count.
    pub(super) fn after_pivot(&mut self, step: f64) -> bool {
        if self.updates >= self.settings.refactor_every && !self.factor() {
            return false;
        }
        self.compute_x();
        if step <= 1e-12 {
            self.degenerate += 1;
            if self.degenerate >= self.settings.bland_after {
                self.bland = true;
            }
        } else {
            self.degenerate = 0;
        }
        true
    }

    /// The ratio test along `d` from `x`: the entering row and the step, or None (no row blocks).
    pub(super) fn ratio_test(&mut self) -> Option<(usize, f64)> {
        let n = self.cols;
        let dmax = self.d.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let ptol = self.settings.pivot_tol * dmax.max(1e-300);
        let mut tmax = f64::INFINITY;
        for i in 0..self.rows {
            self.alpha[i] = 0.0;
            if self.in_basis[i] {
                continue;
            }
            let row = &self.a[i * n..(i + 1) * n];
            let al: f64 = row.iter().zip(&self.d).map(|(a, d)| a * d).sum();
            if al > ptol {
                self.alpha[i] = al;
                let ax: f64 = row.iter().zip(&self.x).map(|(a, x)| a * x).sum();
                self.slack[i] = self.b[i] - ax;
                tmax = tmax.min((self.slack[i].max(0.0) + self.ftol[i]) / al);
            }
        }
        if !tmax.is_finite() {
            return None;
        }
        let mut best: Option<(usize, f64)> = None;
        for i in (0..self.rows).filter(|i| self.alpha[*i] > 0.0) {
            let ratio = self.slack[i].max(0.0) / self.alpha[i];
            if ratio <= tmax {
                let better = match best {
                    None => true,
                    Some((b, _)) => !self.bland && self.alpha[i] > self.alpha[b],
                };
                if better {
                    best = Some((i, ratio));
                }
            }
        }
        best
    }

    /// The primal simplex from a primal-feasible basis.
    pub(super) fn primal(&mut self) -> LpStatus {
        let n = self.cols;
        loop {
            if self.iterations >= self.max_iter {
                return LpStatus::IterationLimit;
            }
            self.compute_lam();
            // Pricing: a pseudo-row with a nonzero multiplier, else the most negative multiplier.
            let mut leave: Option<(usize, f64, f64)> = None; // (member, sign, score)
            for k in 0..n {
                let (mk, l) = (self.basis[k], self.lam[k]);
                let (score, sign) = if mk & PSEUDO != 0 {
                    if l.abs() <= self.dtol {
                        continue;
                    }
                    (f64::INFINITY, l.signum())
                } else {
                    if l >= -self.dtol {
                        continue;
                    }
                    (-l, -1.0)
                };
                let better = match leave {
                    None => true,
                    Some((b, _, s)) => {
                        if self.bland {
                            let key = |m: usize| (m & PSEUDO == 0, m & !PSEUDO);
                            key(mk) < key(self.basis[b])
                        } else {
                            score > s
                        }
                    }
                };
                if better {
                    leave = Some((k, sign, score));
                }
            }
            let zero_cost = leave.is_none();
            if zero_cost {
                // Optimal (phase 1: done, its pseudo-rows are the second phase's business).
                // Drive out a pseudo-row left, at zero cost, where a row blocks near enough.
                let free = (0..n).find(|k| self.basis[*k] & PSEUDO != 0 && !self.stuck[*k]);
                let Some(k) = free.filter(|_| !self.phase1) else {
                    return LpStatus::Optimal;
                };
                leave = Some((k, 1.0, 0.0));
            }
            let (k, sign, _) = leave.unwrap_or((0, 1.0, 0.0));
            let blocked = if zero_cost {
                // Both directions; the shorter step, unless it goes far beyond the point's scale
                // (a step along a near-recession direction only loses accuracy).
                let mut best: Option<(usize, f64)> = None;
                for s in [1.0, -1.0] {
                    for i in 0..n {
                        self.d[i] = s * self.binv[i * n + k];
                    }
                    if let Some((r, t)) = self.ratio_test() {
                        if best.is_none_or(|(_, b)| t < b) {
                            best = Some((r, t));
                        }
                    }
                }
                let dmax = self.d.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                let xmax = self.x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                best.filter(|(_, t)| t * dmax <= DRIVE_OUT_REACH * (1.0 + xmax))
            } else {
                for i in 0..n {
                    self.d[i] = sign * self.binv[i * n + k];
                }
                self.ratio_test()
            };
            let Some((r, t)) = blocked else {
                if zero_cost {
                    self.stuck[k] = true;
                    continue;
                }
                return LpStatus::Unbounded;
            };
            self.compute_g(r);
            self.pivot(k, r);
            if !self.after_pivot(t) {
                return LpStatus::Numerical;
            }
            if self.phase1 && self.x[n - 1] <= self.ftol[self.rows - 1] {
                return LpStatus::Optimal;
            }
        }
    }

    /// The dual simplex from a dual-feasible basis.
    pub(super) fn dual(&mut self) -> LpStatus {
        let n = self.cols;
        loop {
            if self.iterations >= self.max_iter {
                return LpStatus::IterationLimit;
            }
            self.compute_slack();
            let mut enter: Option<(usize, f64)> = None;
            for i in (0..self.rows).filter(|i| !self.in_basis[*i]) {
                let v = -self.slack[i];
                if v > self.ftol[i] && enter.is_none_or(|(_, b)| !self.bland && v > b) {
                    enter = Some((i, v));
                }
            }
            let Some((r, _)) = enter else {
                return LpStatus::Optimal;
            };
            self.compute_g(r);
            self.compute_lam();
            let gmax = self.g.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let ptol = self.settings.pivot_tol * gmax.max(1e-300);
            // A pseudo-row with g_k != 0 leaves at once (its multiplier is 0).
            let mut leave: Option<usize> = None;
            for k in (0..n).filter(|k| self.basis[*k] & PSEUDO != 0) {
                if self.g[k].abs() > ptol && leave.is_none_or(|b| self.g[k].abs() > self.g[b].abs())
                {
                    leave = Some(k);
                }
            }
            let mut step = 0.0;
            if leave.is_none() {
                let mut tmax = f64::INFINITY;
                for k in (0..n).filter(|k| self.basis[*k] & PSEUDO == 0) {
                    if self.g[k] > ptol {
                        tmax = tmax.min((self.lam[k].max(0.0) + self.dtol) / self.g[k]);
                    }
                }
                if !tmax.is_finite() {
                    return LpStatus::Infeasible;
                }
                for k in (0..n).filter(|k| self.basis[*k] & PSEUDO == 0 && self.g[*k] > ptol) {
                    let ratio = self.lam[k].max(0.0) / self.g[k];
                    if ratio <= tmax {
                        let better = match leave {
                            None => true,
                            Some(b) if self.bland => self.basis[k] < self.basis[b],
                            Some(b) => self.g[k] > self.g[b],
                        };
                        if better {
                            leave = Some(k);
                            step = ratio;
                        }
                    }
                }
            }
            let Some(k) = leave else {
                return LpStatus::Infeasible;
            };
            self.pivot(k, r);
            if !self.after_pivot(step) {
                return LpStatus::Numerical;
            }
        }
    }

    /// The optimality conditions at the current basis; once more from a fresh inverse if they fail.
    pub(super) fn verify(&mut self) -> LpStatus {
        for attempt in 0..2 {
            if attempt == 1 {
                if !self.factor() {
                    return LpStatus::Numerical;
                }
                self.compute_x();
                match self.primal() {
                    LpStatus::Optimal => {}
                    other => return other,
                }
            }
            if self.kkt_holds() {
                return LpStatus::Optimal;
            }
        }
        LpStatus::Numerical
    }

    pub(super) fn kkt_holds(&mut self) -> bool {
        let n = self.cols;
        self.compute_x();
        self.compute_lam();
        self.compute_slack();
        let primal = (0..self.rows).all(|i| {
            let s = self.slack[i];
            s >= -10.0 * self.ftol[i] && (!self.in_basis[i] || s <= 10.0 * self.ftol[i])
        });
        let dual = self.basis.iter().zip(&self.lam).all(|(k, l)| {
            if k & PSEUDO != 0 {
                l.abs() <= 10.0 * self.dtol
            } else {
                *l >= -10.0 * self.dtol
            }
        });
        // Stationarity: c + sum_k l_k B_k = 0.
        let mut worst = 0.0f64;
        for j in 0..n {
            let r = self.c[j]
                + (0..n)
                    .map(|k| self.lam[k] * self.coef(self.basis[k], j))
                    .sum::<f64>();
            worst = worst.max(r.abs());
        }
        primal && dual && worst <= 10.0 * self.dtol && self.x.iter().all(|v| v.is_finite())
    }
}
