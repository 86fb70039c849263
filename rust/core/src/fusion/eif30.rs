//! The rover filter's Extended Information Filter at its fixed size (the 30 states of
//! [`super::state::idx`]), for speed: fixed-size storage, no allocation per prediction, the sparsity
//! of the transition and of every measurement Jacobian exploited, and the dense kernels written as
//! axpys over whole columns, which vectorise (with AVX2 and FMA where the CPU has them).
//!
//! The filter is the Extended Information Filter of [`super::InformationFilter`], with the same
//! estimates, information matrix `Y` and information vector `y = Y x` at every step (checked
//! against it in the tests, and against filterpy from Python). It carries the covariance
//! `P = Y^-1` as its working form, because the prediction needs it and the information form has
//! no cheaper exact prediction for a general `F`; `Y` is exact whenever it is read:
//!
//! ```text
//! predict:  P- = F P F^T + Q          (sparse F: the products cost n * nnz(F))
//!           Y- = (P-)^-1              (the one inverse, done when Y is next read)
//! update:   Y+ = Y- + H^T R^-1 H      (the information adds: at once where Y is held)
//!           P+ = P- - K S K^T, K = P- H^T S^-1, S = H P- H^T + R   (the same update by the
//!                                      matrix-inversion lemma: no inverse of Y+)
//!           x+ = x + K (z - h(x))     (= x + (Y+)^-1 H^T R^-1 nu)
//! ```
//!
//! Inverting `P-` at every prediction, to hold `Y` at all times, cost as much as the rest of a
//! cycle together; a run reads `Y` only where a user asks for it. `P` is symmetrised at every
//! prediction; a covariance that is no longer positive definite shows in the next update (its
//! innovation covariance or a variance) and is a numerical error.
//!
//! Here the filter's steps; the transition's sparse storage in `transition` ([`Transition`]), the
//! dense kernels over padded columns (Cholesky, inverse, sandwich, gain) in `kernels`.

// The filter indexes matrix entries by row and column as the algebra does.
#![allow(clippy::needless_range_loop)]

mod kernels;
mod transition;

pub use kernels::spd_inverse;
pub use transition::Transition;

use super::propagate::Step;
use super::{FusionError, MeasurementModel, UpdateReport};
use kernels::{
    cols_to_dmatrix, gain_update, project, sandwich, spd_inverse_cols, symmetrise, Cols, MAX_M, NP,
};
use nalgebra::{DMatrix, DVector, SMatrix};

/// The state dimension.
pub const N: usize = 30;
/// A 30x30 matrix (column-major, on the stack).
pub type Mat = SMatrix<f64, N, N>;

/// The rover's Extended Information Filter over 30 states.
#[derive(Debug, Clone)]
pub struct Eif30 {
    x: DVector<f64>,
    /// `Y`, where it is held (after the start, and the updates since, until the next prediction).
    y: Option<Box<Cols>>,
    p: Box<Cols>,
}

impl Eif30 {
    /// A filter with mean `x0` (30) and covariance `p0` (30x30, symmetric positive definite).
    pub fn new(x0: DVector<f64>, p0: &DMatrix<f64>) -> Result<Self, FusionError> {
        if x0.len() != N {
            return Err(FusionError::Dimension {
                what: "x0".into(),
                expected: N,
                got: x0.len(),
            });
        }
        if p0.nrows() != N || p0.ncols() != N {
            return Err(FusionError::Dimension {
                what: "p0".into(),
                expected: N,
                got: p0.nrows(),
            });
        }
        if x0.iter().any(|v| !v.is_finite()) {
            return Err(FusionError::NonFinite { what: "x0".into() });
        }
        if p0.iter().any(|v| !v.is_finite()) {
            return Err(FusionError::NonFinite { what: "p0".into() });
        }
        let mut p = Box::new([[0.0; NP]; N]);
        for j in 0..N {
            for i in 0..N {
                p[j][i] = p0[(i, j)];
            }
        }
        symmetrise(&mut p);
        let mut y = Box::new([[0.0; NP]; N]);
        if !spd_inverse_cols(&p, &mut y) {
            return Err(FusionError::NotPositiveDefinite { what: "p0".into() });
        }
        Ok(Eif30 {
            x: x0,
            y: Some(y),
            p,
        })
    }

    pub fn x(&self) -> &DVector<f64> {
        &self.x
    }

    /// The covariance `P = Y^-1`.
    pub fn covariance(&self) -> DMatrix<f64> {
        cols_to_dmatrix(&self.p)
    }

    /// `P[i, j]` without a copy.
    pub fn covariance_at(&self, i: usize, j: usize) -> f64 {
        self.p[j][i]
    }

    /// `Y`: held, or the inverse of `P`.
    fn y_cols(&self) -> Result<Cols, FusionError> {
        if let Some(y) = &self.y {
            return Ok(**y);
        }
        let mut y = [[0.0; NP]; N];
        if !spd_inverse_cols(&self.p, &mut y) {
            return Err(FusionError::Numerical {
                what: "covariance".into(),
            });
        }
        Ok(y)
    }

    /// The information matrix `Y` (an error if the covariance is no longer positive definite).
    pub fn information(&self) -> Result<DMatrix<f64>, FusionError> {
        Ok(cols_to_dmatrix(&self.y_cols()?))
    }

    /// The information vector `y = Y x`.
    pub fn information_vector(&self) -> Result<DVector<f64>, FusionError> {
        let y = self.y_cols()?;
        let mut out = DVector::zeros(N);
        for j in 0..N {
            let xj = self.x[j];
            for i in 0..N {
                out[i] += y[j][i] * xj;
            }
        }
        Ok(out)
    }

    /// Prediction by `step`: `x+ = step.x`, `P- = F P F^T + Q` (and `Y- = (P-)^-1` when next read).
    pub fn predict(&mut self, step: &Step) -> Result<(), FusionError> {
        if step.x.len() != N || step.x.iter().any(|v| !v.is_finite()) {
            return Err(FusionError::Numerical {
                what: "predicted state".into(),
            });
        }
        let mut pn = [[0.0; NP]; N];
        sandwich(&step.f, &self.p, &step.q_diag, &mut pn);
        for (var, col) in &step.q_terms {
            for (i, a) in col.entries() {
                for (j, b) in col.entries() {
                    pn[j][i] += var * a * b;
                }
            }
        }
        symmetrise(&mut pn);
        if !(0..N).all(|i| pn[i][i] > 0.0 && pn[i][i].is_finite()) {
            return Err(FusionError::Numerical {
                what: "predicted covariance".into(),
            });
        }
        *self.p = pn;
        self.y = None;
        self.x.copy_from(&step.x);
        Ok(())
    }

    /// Adds `var` to the variance of states `states` (a prediction of zero length with that process
    /// noise and `F = I`).
    pub fn inflate(&mut self, states: &[usize], var: f64) -> Result<(), FusionError> {
        if !(var.is_finite() && var >= 0.0) {
            return Err(FusionError::Numerical {
                what: "predicted covariance".into(),
            });
        }
        for &i in states {
            self.p[i][i] += var;
        }
        self.y = None;
        Ok(())
    }

    /// Update with measurement `z` of `model` (see the module doc); with `gate = Some(g)` a
    /// measurement whose NIS exceeds `g` is rejected (and reported, the state unchanged).
    pub fn update<M: MeasurementModel + ?Sized>(
        &mut self,
        model: &M,
        z: &DVector<f64>,
        gate: Option<f64>,
    ) -> Result<UpdateReport, FusionError> {
        let m = model.dim();
        if z.len() != m {
            return Err(FusionError::Dimension {
                what: "z".into(),
                expected: m,
                got: z.len(),
            });
        }
        if z.iter().any(|v| !v.is_finite()) {
            return Err(FusionError::NonFinite { what: "z".into() });
        }
        if m > MAX_M {
            return Err(FusionError::Dimension {
                what: "z (the rover filter's measurements have at most 8 components)".into(),
                expected: MAX_M,
                got: m,
            });
        }
        let h = model.jacobian(&self.x);
        let r = model.noise(&self.x);
        if h.nrows() != m || h.ncols() != N || r.nrows() != m || r.ncols() != m {
            return Err(FusionError::Dimension {
                what: "jacobian or noise".into(),
                expected: m,
                got: h.nrows(),
            });
        }
        if r.iter().any(|v| !v.is_finite()) {
            return Err(FusionError::NonFinite {
                what: "measurement noise".into(),
            });
        }
        let r_chol = nalgebra::Cholesky::new(0.5 * (&r + r.transpose())).ok_or_else(|| {
            FusionError::NotPositiveDefinite {
                what: "measurement noise".into(),
            }
        })?;
        let nu = model.residual(z, &model.h(&self.x));
        if nu.iter().any(|v| !v.is_finite()) {
            return Err(FusionError::Numerical {
                what: "innovation".into(),
            });
        }
        // the columns H touches
        let mut cols = [0usize; N];
        let mut nc = 0;
        for c in 0..N {
            if (0..m).any(|i| h[(i, c)] != 0.0) {
                cols[nc] = c;
                nc += 1;
            }
        }
        let cols = &cols[..nc];
        // P H^T: column k = sum over H's columns c of H[k, c] P[:, c]
        let p = &*self.p;
        let mut hc = [[0.0; MAX_M]; N]; // H's touched columns, (column index in `cols`, row)
        for (ci, &c) in cols.iter().enumerate() {
            for k in 0..m {
                hc[ci][k] = h[(k, c)];
            }
        }
        let mut pht = [[0.0; NP]; MAX_M];
        project(p, cols, &hc, m, &mut pht);
        // S = H P H^T + R
        let mut s = r.clone();
        for a in 0..m {
            for b in 0..m {
                let mut acc = 0.0;
                for (ci, &c) in cols.iter().enumerate() {
                    acc += hc[ci][a] * pht[b][c];
                }
                s[(a, b)] += acc;
            }
        }
        let s = 0.5 * (&s + s.transpose());
        if s.iter().any(|v| !v.is_finite()) {
            return Err(FusionError::Numerical {
                what: "innovation covariance".into(),
            });
        }
        let s_chol = nalgebra::Cholesky::new(s).ok_or_else(|| FusionError::Numerical {
            what: "innovation covariance".into(),
        })?;
        let s_inv = s_chol.inverse();
        let s_inv = 0.5 * (&s_inv + s_inv.transpose());
        let nis = (nu.transpose() * &s_inv * &nu)[(0, 0)];
        if let Some(g) = gate {
            if nis > g {
                return Ok(UpdateReport {
                    innovation: nu,
                    nis,
                    accepted: false,
                });
            }
        }
        // Y+ = Y + H^T R^-1 H on the touched columns (pairs, mirrored: symmetric by construction),
        // where Y is held
        let r_inv = r_chol.inverse();
        let mut y_held = self.y.take();
        if let Some(y) = y_held.as_deref_mut() {
            for (ai, &a) in cols.iter().enumerate() {
                let mut rh = [0.0; MAX_M]; // R^-1 H[:, a]
                for (k, v) in rh.iter_mut().enumerate().take(m) {
                    for l in 0..m {
                        *v += r_inv[(k, l)] * hc[ai][l];
                    }
                }
                for (bi, &b) in cols.iter().enumerate().take(ai + 1) {
                    let mut acc = 0.0;
                    for k in 0..m {
                        acc += hc[bi][k] * rh[k];
                    }
                    y[a][b] += acc;
                    if a != b {
                        y[b][a] += acc;
                    }
                }
            }
        }
        // K = P H^T S^-1, x+ = x + K nu, P+ = P - K (P H^T)^T
        let mut sinv = [[0.0; MAX_M]; MAX_M];
        for a in 0..m {
            for b in 0..m {
                sinv[a][b] = s_inv[(a, b)];
            }
        }
        let mut pn = *p;
        let mut dx = [0.0; NP];
        gain_update(&pht, &sinv, m, nu.as_slice(), &mut pn, &mut dx);
        if !(0..N).all(|i| pn[i][i] > 0.0 && pn[i][i].is_finite()) {
            self.y = y_held;
            return Err(FusionError::Numerical {
                what: "updated information matrix".into(),
            });
        }
        for i in 0..N {
            self.x[i] += dx[i];
        }
        self.y = y_held;
        *self.p = pn;
        Ok(UpdateReport {
            innovation: nu,
            nis,
            accepted: true,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::InformationFilter;
    use super::*;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    /// A linear measurement of some components of the state.
    struct Linear {
        h: DMatrix<f64>,
        r: DMatrix<f64>,
    }

    impl MeasurementModel for Linear {
        fn dim(&self) -> usize {
            self.h.nrows()
        }
        fn h(&self, x: &DVector<f64>) -> DVector<f64> {
            &self.h * x
        }
        fn jacobian(&self, _: &DVector<f64>) -> DMatrix<f64> {
            self.h.clone()
        }
        fn noise(&self, _: &DVector<f64>) -> DMatrix<f64> {
            self.r.clone()
        }
    }

    #[test]
    fn the_spd_inverse_inverts() {
        let mut seed = 1;
        let a = DMatrix::from_fn(N, N, |_, _| lcg(&mut seed));
        let s = &a * a.transpose() + DMatrix::identity(N, N) * 0.5;
        let inv = spd_inverse(&Mat::from_fn(|i, j| s[(i, j)])).unwrap();
        let err = (DMatrix::from_column_slice(N, N, inv.as_slice()) * &s - DMatrix::identity(N, N))
            .abs()
            .max();
        assert!(err < 1e-10, "{err}");
        let mut bad = Mat::from_fn(|i, j| s[(i, j)]);
        bad[(3, 3)] = -1.0;
        assert!(spd_inverse(&bad).is_none());
    }

    #[test]
    fn the_fixed_size_filter_equals_the_dynamic_one() {
        let mut seed = 7;
        let x0 = DVector::from_fn(N, |_, _| lcg(&mut seed));
        let a = DMatrix::from_fn(N, N, |_, _| lcg(&mut seed) * 0.3);
        let p0 = &a * a.transpose() + DMatrix::identity(N, N) * 0.1;
        let mut fast = Eif30::new(x0.clone(), &p0).unwrap();
        let mut slow = InformationFilter::new(x0, &p0).unwrap();
        // a sparse transition (identity plus couplings) and a diagonal noise
        let mut f = DMatrix::identity(N, N);
        for k in 0..40 {
            let i = (k * 7) % N;
            let j = (k * 11 + 3) % N;
            f[(i, j)] += 0.05 * lcg(&mut seed);
        }
        let q = DMatrix::from_diagonal(&DVector::from_fn(N, |i, _| 1e-3 * (1.0 + i as f64)));
        let mut step = Step::default();
        step.f = Transition::from_dense(&f);
        for i in 0..N {
            step.q_diag[i] = q[(i, i)];
        }
        let mut steps = 0;
        for it in 0..100 {
            step.x = &f * fast.x();
            fast.predict(&step).unwrap();
            slow.predict(&f * slow.x(), &f, &q).unwrap();
            let rows = 1 + it % 4;
            let mut h = DMatrix::zeros(rows, N);
            for r in 0..rows {
                for c in [(it * 3 + r) % N, (it * 5 + 2 * r + 1) % N] {
                    h[(r, c)] = lcg(&mut seed);
                }
            }
            let lin = Linear {
                h,
                r: DMatrix::identity(rows, rows) * 0.2,
            };
            let z = DVector::from_fn(rows, |_, _| lcg(&mut seed));
            let a = fast.update(&lin, &z, None).unwrap();
            let b = slow.update(&lin, &z, None).unwrap();
            assert!((a.nis - b.nis).abs() < 1e-9 * b.nis.max(1.0));
            let ex = (fast.x() - slow.x()).abs().max();
            let ep = (fast.covariance() - slow.covariance().unwrap()).abs().max();
            let ey = (fast.information().unwrap() - slow.information())
                .abs()
                .max()
                / slow.information().abs().max();
            assert!(ex < 1e-9 && ep < 1e-9 && ey < 1e-9, "{ex} {ep} {ey}");
            steps += 1;
        }
        assert_eq!(steps, 100);
    }
}
