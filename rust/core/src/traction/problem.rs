//! The optimiser's LPs built from the quasi-static model: the equilibrium `M U = R` eliminated on
//! its null space (`U = U_p + Z y`), and the inequality rows of the Dinkelbach LP and of the refine
//! LP in the coordinates `y` (plus their epigraph variables), written into a [`DenseLp`]:
//!
//! ```text
//! Dinkelbach at rho, scale s:  min z     over (y, z)
//!     per wheel in contact, per tangential component c:  +-c(U) - rho N_i(U) - s_i z <= 0
//!     per wheel in contact:  -N_i(U) <= 0,  N_i(U) <= N_cap
//!     per wheel:             |tau_i(U)| <= tau_max
//! refine at rho:  min sum_j t_j   over (y, t)
//!     per tangential component j of a wheel in contact:  +-c_j(U) - rho N_i(U) <= 0,
//!                                                        +-c_j(U) - t_j <= 0
//!     the same bounds on N and tau
//! ```
//!
//! with `a(U) = a.U_p + (a Z) y` for each row `a` over `U` (`project`): `x` is free, every row an
//! inequality; `lift` maps the solution back to `U`.

use super::lp::DenseLp;
use super::model::QuasiStaticModel;
use crate::rover::N_WHEELS;
use nalgebra::{DMatrix, DVector};

/// The LPs of the iteration, in the null space of the equilibrium: `U = U_p + Z y`, so that each LP
/// has only `dim(null M) + 1` variables (6 for the paper's model) and inequality rows.
pub(super) struct Lp<'a> {
    pub(super) model: &'a QuasiStaticModel,
    pub(super) in_contact: [bool; N_WHEELS],
    tau_max: f64,
    n_cap: f64,
    /// A particular solution of the equalities.
    up: DVector<f64>,
    /// A basis of their null space (n x k).
    basis: DMatrix<f64>,
}

/// What one LP gave.
pub(super) enum LpOutcome {
    Solved { u: Vec<f64>, z: f64 },
    Infeasible,
    Failed(String),
}

impl<'a> Lp<'a> {
    /// The equalities `M U = R` (without the rows of joints whose wheel is lifted) and `T = N = L = 0`
    /// for the lifted wheels, reduced to their null space. `Err(true)`: they have no solution.
    pub(super) fn new(
        model: &'a QuasiStaticModel,
        in_contact: [bool; N_WHEELS],
        tau_max: f64,
        n_cap: f64,
    ) -> Result<Self, bool> {
        let v = model.variant;
        let n = v.n_unknowns();
        let lifted = |i: usize| !in_contact[i];
        let mut rows: Vec<(DVector<f64>, f64)> = Vec::new();
        for row in 0..model.m.nrows() {
            // A joint whose wheel is off the ground rests on a stop or moves: its equation of
            // virtual work does not hold (rows 12, 13: bogies; 14: fork).
            let dropped = match row {
                12 => lifted(1) || lifted(3),
                13 => lifted(2) || lifted(4),
                14 => lifted(0),
                _ => false,
            };
            if !dropped {
                rows.push((model.m.row(row).transpose(), model.r[row]));
            }
        }
        for i in (0..N_WHEELS).filter(|i| lifted(*i)) {
            let mut cols = vec![v.traction_col(i), v.normal_col(i)];
            cols.extend(v.lateral_col(i));
            for c in cols {
                let mut e = DVector::zeros(n);
                e[c] = 1.0;
                rows.push((e, 0.0));
            }
        }
        let mut e = DMatrix::zeros(rows.len(), n);
        let mut b = DVector::zeros(rows.len());
        for (k, (row, rhs)) in rows.iter().enumerate() {
            e.row_mut(k).copy_from(&row.transpose());
            b[k] = *rhs;
        }
        let (up, basis) = null_space(&e, &b);
        if up.iter().chain(basis.iter()).any(|v| !v.is_finite()) {
            return Err(false);
        }
        if (&e * &up - &b).amax() > 1e-8 * model.weight_n.max(1.0) {
            return Err(true);
        }
        Ok(Lp {
            model,
            in_contact,
            tau_max,
            n_cap,
            up,
            basis,
        })
    }

    /// The tangential columns of wheel i.
    pub(super) fn tangential(&self, i: usize) -> impl Iterator<Item = usize> {
        let v = self.model.variant;
        std::iter::once(v.traction_col(i)).chain(v.lateral_col(i))
    }

    /// Wheels in contact.
    fn contact(&self) -> impl Iterator<Item = usize> + '_ {
        (0..N_WHEELS).filter(|i| self.in_contact[*i])
    }

    /// The Dinkelbach LP at ratio `rho` with the epigraph variable scaled per wheel by `scale`
    /// (newtons: the previous iterate's normal forces, which makes the iteration superlinear):
    /// minimise z s.t. `|T_k| - rho N_k <= z scale_k`, bounds on `N` and `tau`, over `(y, z)`.
    pub(super) fn dinkelbach_lp(&self, rho: f64, scale: &[f64; N_WHEELS], lp: &mut DenseLp) {
        let v = self.model.variant;
        let k = self.basis.ncols();
        let n_tang: usize = self.contact().map(|i| self.tangential(i).count()).sum();
        let n_contact = self.contact().count();
        lp.reset(2 * n_tang + 2 * n_contact + 2 * N_WHEELS, k + 1);
        let mut r = 0;
        for i in self.contact() {
            let ncol = v.normal_col(i);
            for c in self.tangential(i) {
                for sgn in [1.0, -1.0] {
                    self.project(lp, r, &[(c, sgn), (ncol, -rho)], 0.0);
                    lp.row_mut(r)[k] = -scale[i];
                    r += 1;
                }
            }
            r = self.bounds_on_n(lp, r, ncol);
        }
        self.bounds_on_tau(lp, r);
        lp.c_mut()[k] = 1.0;
    }

    /// The second stage: among the torque sets whose largest ratio is at most `rho`, the one with
    /// the least total tangential force `sum_k |T_k|` (the LP's vertices otherwise put every wheel at
    /// the limit ratio, some braking against the others; that internal squeeze is what slips first).
    pub(super) fn refine_lp(&self, rho: f64, lp: &mut DenseLp) {
        let v = self.model.variant;
        let k = self.basis.ncols();
        let n_tang: usize = self.contact().map(|i| self.tangential(i).count()).sum();
        let n_contact = self.contact().count();
        lp.reset(4 * n_tang + 2 * n_contact + 2 * N_WHEELS, k + n_tang);
        let mut r = 0;
        let mut j = 0;
        for i in self.contact() {
            let ncol = v.normal_col(i);
            for c in self.tangential(i) {
                for sgn in [1.0, -1.0] {
                    self.project(lp, r, &[(c, sgn), (ncol, -rho)], 0.0);
                    self.project(lp, r + 1, &[(c, sgn)], 0.0);
                    lp.row_mut(r + 1)[k + j] = -1.0;
                    r += 2;
                }
                j += 1;
            }
        }
        for i in self.contact() {
            r = self.bounds_on_n(lp, r, v.normal_col(i));
        }
        self.bounds_on_tau(lp, r);
        for q in lp.c_mut().iter_mut().skip(k) {
            *q = 1.0;
        }
    }

    /// `0 <= N <= N_cap` from row `r`; the next row.
    fn bounds_on_n(&self, lp: &mut DenseLp, r: usize, ncol: usize) -> usize {
        self.project(lp, r, &[(ncol, -1.0)], 0.0);
        self.project(lp, r + 1, &[(ncol, 1.0)], self.n_cap);
        r + 2
    }

    /// `|tau_i| <= tau_max` for every wheel from row `r`.
    fn bounds_on_tau(&self, lp: &mut DenseLp, mut r: usize) {
        let v = self.model.variant;
        for i in 0..N_WHEELS {
            let t = v.torque_col(i);
            self.project(lp, r, &[(t, 1.0)], self.tau_max);
            self.project(lp, r + 1, &[(t, -1.0)], self.tau_max);
            r += 2;
        }
    }

    /// Row `r` of `lp` from a row `a` over `U` with bound `rhs`: `(a Z) y <= rhs - a U_p` (the
    /// first `k` columns; the others are left as they are).
    fn project(&self, lp: &mut DenseLp, r: usize, a: &[(usize, f64)], rhs: f64) {
        let k = self.basis.ncols();
        let mut off = 0.0;
        let row = lp.row_mut(r);
        for &(col, coef) in a {
            off += coef * self.up[col];
            for (j, x) in row.iter_mut().take(k).enumerate() {
                *x += coef * self.basis[(col, j)];
            }
        }
        lp.b_mut()[r] = rhs - off;
    }

    /// `U = U_p + Z y` (the first `k` entries of `x`).
    pub(super) fn lift(&self, x: &[f64]) -> Vec<f64> {
        let k = self.basis.ncols();
        let u = &self.up + &self.basis * DVector::from_column_slice(&x[..k]);
        u.iter().copied().collect()
    }

    /// `max_k |T_k| / N_k` over the wheels in contact (0 for a wheel with no load and no traction).
    pub(super) fn ratio(&self, u: &[f64]) -> f64 {
        let v = self.model.variant;
        let scale = 1e-12 * self.model.weight_n;
        let mut worst: f64 = 0.0;
        for i in self.contact() {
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

/// `E x = b`: the least-norm solution (if there is one; the caller checks the residual) and an
/// orthonormal basis of the null space of `E`, from the Householder QR of `E^T` with column
/// pivoting, `E^T P = Q R`. The rank is the number of pivots above `1e-10 max(|E|_col, 1)` (the
/// threshold the SVD had).
fn null_space(e: &DMatrix<f64>, b: &DVector<f64>) -> (DVector<f64>, DMatrix<f64>) {
    let (p, n) = e.shape();
    let mut w = e.transpose(); // n x p: the equations are its columns
    let mut rhs = b.clone();
    let largest = (0..p).map(|j| w.column(j).norm()).fold(0.0, f64::max);
    let eps = 1e-10 * largest.max(1.0);
    // The reflectors I - beta v v^T, v over rows k..n.
    let mut reflectors: Vec<(Vec<f64>, f64)> = Vec::with_capacity(n);
    for k in 0..p.min(n) {
        let (j, norm) = (k..p)
            .map(|j| (j, w.view((k, j), (n - k, 1)).norm()))
            .fold((k, -1.0), |a, c| if c.1 > a.1 { c } else { a });
        if norm <= eps {
            break;
        }
        w.swap_columns(k, j);
        rhs.swap_rows(k, j);
        let x0 = w[(k, k)];
        let alpha = if x0 > 0.0 { -norm } else { norm };
        let mut v: Vec<f64> = (k..n).map(|i| w[(i, k)]).collect();
        v[0] -= alpha;
        let vv: f64 = v.iter().map(|x| x * x).sum();
        let beta = if vv > 0.0 { 2.0 / vv } else { 0.0 };
        for c in k..p {
            let dot: f64 = v.iter().enumerate().map(|(i, vi)| vi * w[(k + i, c)]).sum();
            for (i, vi) in v.iter().enumerate() {
                w[(k + i, c)] -= beta * dot * vi;
            }
        }
        reflectors.push((v, beta));
    }
    let rank = reflectors.len();
    // Q applied to a vector: H_0 (H_1 (... H_{r-1} y)).
    let apply_q = |y: &mut DVector<f64>| {
        for (k, (v, beta)) in reflectors.iter().enumerate().rev() {
            let dot: f64 = v.iter().enumerate().map(|(i, vi)| vi * y[k + i]).sum();
            for (i, vi) in v.iter().enumerate() {
                y[k + i] -= beta * dot * vi;
            }
        }
    };
    // R11^T y1 = (P^T b)[..r], y2 = 0, x = Q y.
    let mut y = DVector::zeros(n);
    for i in 0..rank {
        let s: f64 = (0..i).map(|l| w[(l, i)] * y[l]).sum();
        y[i] = (rhs[i] - s) / w[(i, i)];
    }
    apply_q(&mut y);
    let mut basis = DMatrix::zeros(n, n - rank);
    for (c, j) in (rank..n).enumerate() {
        let mut q = DVector::zeros(n);
        q[j] = 1.0;
        apply_q(&mut q);
        basis.set_column(c, &q);
    }
    (y, basis)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_null_space_is_orthonormal_and_the_solution_least_norm() {
        // 5 equations in 8 unknowns of rank 4 (the last row a combination of two others), and a
        // consistent right-hand side.
        let e = DMatrix::from_fn(5, 8, |i, j| {
            let f = |i: usize| ((i * 7 + j * 3) % 11) as f64 - 5.0 + 0.1 * (i * j) as f64;
            if i == 4 {
                2.0 * f(0) - f(2)
            } else {
                f(i)
            }
        });
        let x_true = DVector::from_fn(8, |j, _| (j as f64 * 0.7).sin());
        let b = &e * &x_true;
        let (x, z) = null_space(&e, &b);
        assert_eq!(z.ncols(), 4);
        assert!((&e * &x - &b).amax() < 1e-12);
        assert!((&e * &z).amax() < 1e-12);
        assert!((z.transpose() * &z - DMatrix::identity(4, 4)).amax() < 1e-12);
        assert!(
            (z.transpose() * &x).amax() < 1e-12,
            "not the least-norm solution"
        );
        // No equations: the whole space.
        let (x, z) = null_space(&DMatrix::zeros(0, 3), &DVector::zeros(0));
        assert_eq!((x.amax(), z.ncols()), (0.0, 3));
    }
}
