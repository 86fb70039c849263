//! The Extended Information Filter.
//!
//! The state is carried as its information matrix `Y = P^-1` and information vector `y = Y x`
//! (Thrun, Burgard and Fox, *Probabilistic Robotics*, Table 3.6), with the mean `x` kept for
//! linearisation. A measurement adds its information:
//!
//! ```text
//! Y+ = Y + H^T R^-1 H
//! y+ = y + H^T R^-1 (z - h(x) + H x)
//! ```
//!
//! so that independent sensors' contributions sum. The prediction goes through the covariance,
//! `P+ = F P F^T + Q`, inverted by Cholesky factorisation (the information form has no cheaper
//! exact prediction for a general `F`). Every result is symmetrised, and a factorisation that fails
//! is an error, never a silent indefinite matrix.

use super::{FusionError, MeasurementModel};
use nalgebra::{Cholesky, DMatrix, DVector, Dyn};

/// What one update did.
#[derive(Debug, Clone, PartialEq)]
pub struct UpdateReport {
    /// The innovation `z - h(x)` (before the update).
    pub innovation: DVector<f64>,
    /// Normalised innovation squared `nu^T S^-1 nu`, `S = H P H^T + R`.
    pub nis: f64,
    /// Whether the measurement was used (false: rejected by the gate).
    pub accepted: bool,
}

/// An Extended Information Filter over an `n`-dimensional state.
#[derive(Debug, Clone)]
pub struct InformationFilter {
    x: DVector<f64>,
    info: DMatrix<f64>,
    /// The Cholesky factor of `info`, kept between calls (every operation needs it).
    factor: Cholesky<f64, Dyn>,
    /// The covariance, computed at most once per state (an output and the next prediction share it).
    cov: std::sync::OnceLock<DMatrix<f64>>,
}

/// `F P F^T` for a sparse `F` (the prediction Jacobians are the identity plus a few couplings):
/// the nonzeros of each row of `F` are gathered once, and each product costs `nnz * n`.
fn sandwich(f: &DMatrix<f64>, p: &DMatrix<f64>) -> DMatrix<f64> {
    let n = f.nrows();
    let rows: Vec<Vec<(usize, f64)>> = (0..n)
        .map(|i| {
            (0..f.ncols())
                .filter_map(|j| {
                    let v = f[(i, j)];
                    (v != 0.0).then_some((j, v))
                })
                .collect()
        })
        .collect();
    // A = F P  (n x n), then F A^T = F P^T F^T = F P F^T (P symmetric)
    let mut a = DMatrix::<f64>::zeros(n, p.ncols());
    for (i, row) in rows.iter().enumerate() {
        for &(j, v) in row {
            for c in 0..p.ncols() {
                a[(i, c)] += v * p[(j, c)];
            }
        }
    }
    let mut out = DMatrix::<f64>::zeros(n, n);
    for c in 0..n {
        for (i, row) in rows.iter().enumerate() {
            let mut acc = 0.0;
            for &(j, v) in row {
                acc += v * a[(c, j)];
            }
            out[(c, i)] = acc;
        }
    }
    out
}

fn symmetrise(m: &DMatrix<f64>) -> DMatrix<f64> {
    (m + m.transpose()) * 0.5
}

/// A Cholesky factor of the symmetrised `m`: a non-finite or indefinite matrix is an input error.
fn chol(m: &DMatrix<f64>, what: &str) -> Result<Cholesky<f64, Dyn>, FusionError> {
    if m.iter().any(|v| !v.is_finite()) {
        return Err(FusionError::NonFinite { what: what.into() });
    }
    Cholesky::new(symmetrise(m))
        .ok_or_else(|| FusionError::NotPositiveDefinite { what: what.into() })
}

/// As [`chol`] for a matrix the filter computed itself: a failure there is the filter's own
/// numerical breakdown ([`FusionError::Numerical`]), not the caller's input.
fn chol_internal(m: &DMatrix<f64>, what: &str) -> Result<Cholesky<f64, Dyn>, FusionError> {
    chol(m, what).map_err(|_| FusionError::Numerical { what: what.into() })
}

impl InformationFilter {
    /// A filter with mean `x0` and covariance `p0` (symmetric positive definite).
    pub fn new(x0: DVector<f64>, p0: &DMatrix<f64>) -> Result<Self, FusionError> {
        if p0.nrows() != x0.len() || p0.ncols() != x0.len() {
            return Err(FusionError::Dimension {
                what: "p0".into(),
                expected: x0.len(),
                got: p0.nrows(),
            });
        }
        if x0.iter().any(|v| !v.is_finite()) {
            return Err(FusionError::NonFinite { what: "x0".into() });
        }
        let info = symmetrise(&chol(p0, "p0")?.inverse());
        let factor = chol(&info, "information matrix")?;
        Ok(InformationFilter {
            x: x0,
            info,
            factor,
            cov: std::sync::OnceLock::new(),
        })
    }

    /// The mean.
    pub fn x(&self) -> &DVector<f64> {
        &self.x
    }

    /// The information matrix `Y`.
    pub fn information(&self) -> &DMatrix<f64> {
        &self.info
    }

    /// The information vector `y = Y x`.
    pub fn information_vector(&self) -> DVector<f64> {
        &self.info * &self.x
    }

    /// The covariance `P = Y^-1`.
    pub fn covariance(&self) -> Result<DMatrix<f64>, FusionError> {
        Ok(self.cached_covariance().clone())
    }

    /// The covariance, computed from the factor once per information matrix.
    fn cached_covariance(&self) -> &DMatrix<f64> {
        self.cov.get_or_init(|| symmetrise(&self.factor.inverse()))
    }

    /// Prediction: `x+ = f(x)` (given as `x_pred`) with Jacobian `F` and process noise `Q`.
    pub fn predict(
        &mut self,
        x_pred: DVector<f64>,
        f: &DMatrix<f64>,
        q: &DMatrix<f64>,
    ) -> Result<(), FusionError> {
        let n = self.x.len();
        for (what, m) in [("F", f), ("Q", q)] {
            if m.nrows() != n || m.ncols() != n {
                return Err(FusionError::Dimension {
                    what: what.into(),
                    expected: n,
                    got: m.nrows(),
                });
            }
        }
        if x_pred.len() != n || x_pred.iter().any(|v| !v.is_finite()) {
            return Err(FusionError::Numerical {
                what: "predicted state".into(),
            });
        }
        let p_pred = symmetrise(&(sandwich(f, self.cached_covariance()) + q));
        let info = symmetrise(&chol_internal(&p_pred, "predicted covariance")?.inverse());
        self.factor = chol_internal(&info, "predicted information matrix")?;
        self.info = info;
        self.x = x_pred;
        // the predicted covariance is known: keep it (symmetrised, as the inverse would be)
        self.cov = std::sync::OnceLock::from(p_pred);
        Ok(())
    }

    /// Update with measurement `z` of `model`; with `gate = Some(g)` a measurement whose NIS exceeds
    /// `g` is rejected (and reported, the state unchanged).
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
        let h = model.jacobian(&self.x);
        let r = model.noise(&self.x);
        if h.nrows() != m || h.ncols() != self.x.len() || r.nrows() != m || r.ncols() != m {
            return Err(FusionError::Dimension {
                what: "jacobian or noise".into(),
                expected: m,
                got: h.nrows(),
            });
        }
        // the caller's noise first: an indefinite R is bad input, not a diverged filter
        let r_chol = chol(&r, "measurement noise")?;
        let nu = model.residual(z, &model.h(&self.x));
        if nu.iter().any(|v| !v.is_finite()) {
            return Err(FusionError::Numerical {
                what: "innovation".into(),
            });
        }
        // H P H^T with P = Y^-1 through the kept factor (no inverse)
        let ph = self.factor.solve(&h.transpose());
        let s = symmetrise(&(&h * ph + &r));
        let s_chol = chol_internal(&s, "innovation covariance")?;
        let nis = (nu.transpose() * s_chol.solve(&nu))[(0, 0)];
        if let Some(g) = gate {
            if nis > g {
                return Ok(UpdateReport {
                    innovation: nu,
                    nis,
                    accepted: false,
                });
            }
        }
        let r_inv = r_chol.inverse();
        let ht_rinv = h.transpose() * &r_inv;
        // Y+ = Y + H^T R^-1 H ;  x+ = x + (Y+)^-1 H^T R^-1 nu
        let info = symmetrise(&(&self.info + &ht_rinv * &h));
        let factor = chol_internal(&info, "updated information matrix")?;
        let dx = factor.solve(&(&ht_rinv * &nu));
        self.info = info;
        self.factor = factor;
        self.cov = std::sync::OnceLock::new();
        self.x += dx;
        Ok(UpdateReport {
            innovation: nu,
            nis,
            accepted: true,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

    /// Range and bearing to the origin from a planar position (x, y): a nonlinear model with an angle.
    struct RangeBearing;

    impl MeasurementModel for RangeBearing {
        fn dim(&self) -> usize {
            2
        }
        fn h(&self, x: &DVector<f64>) -> DVector<f64> {
            DVector::from_vec(vec![x[0].hypot(x[1]), x[1].atan2(x[0])])
        }
        fn jacobian(&self, x: &DVector<f64>) -> DMatrix<f64> {
            let r2 = x[0] * x[0] + x[1] * x[1];
            let r = r2.sqrt();
            let mut j = DMatrix::zeros(2, x.len());
            j[(0, 0)] = x[0] / r;
            j[(0, 1)] = x[1] / r;
            j[(1, 0)] = -x[1] / r2;
            j[(1, 1)] = x[0] / r2;
            j
        }
        fn noise(&self, _: &DVector<f64>) -> DMatrix<f64> {
            DMatrix::from_diagonal(&DVector::from_vec(vec![0.01, 0.001]))
        }
        fn residual(&self, z: &DVector<f64>, hx: &DVector<f64>) -> DVector<f64> {
            let mut d = z - hx;
            d[1] = crate::geometry::wrap_angle(d[1]);
            d
        }
    }

    /// The covariance-form EKF (Joseph update), the reference the EIF must reproduce.
    fn ekf_update(
        x: &DVector<f64>,
        p: &DMatrix<f64>,
        model: &dyn MeasurementModel,
        z: &DVector<f64>,
    ) -> (DVector<f64>, DMatrix<f64>) {
        let h = model.jacobian(x);
        let r = model.noise(x);
        let s = &h * p * h.transpose() + &r;
        let k = p * h.transpose() * s.try_inverse().unwrap();
        let nu = model.residual(z, &model.h(x));
        let i_kh = DMatrix::identity(x.len(), x.len()) - &k * &h;
        (
            x + &k * nu,
            &i_kh * p * i_kh.transpose() + &k * r * k.transpose(),
        )
    }

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    #[test]
    fn the_information_filter_equals_the_covariance_filter() {
        let mut seed = 7;
        let n = 6;
        let x0 = DVector::from_fn(n, |_, _| lcg(&mut seed));
        let a = DMatrix::from_fn(n, n, |_, _| lcg(&mut seed));
        let p0 = &a * a.transpose() + DMatrix::identity(n, n) * 0.1;
        let mut eif = InformationFilter::new(x0.clone(), &p0).unwrap();
        let (mut x, mut p) = (x0, p0);
        let f = DMatrix::identity(n, n) + DMatrix::from_fn(n, n, |_, _| 0.05 * lcg(&mut seed));
        let q = DMatrix::identity(n, n) * 0.01;
        let lin = Linear {
            h: DMatrix::from_fn(3, n, |_, _| lcg(&mut seed)),
            r: DMatrix::identity(3, 3) * 0.2,
        };
        let mut steps = 0;
        for _ in 0..200 {
            let xp = &f * &x;
            eif.predict(&f * eif.x(), &f, &q).unwrap();
            p = &f * p * f.transpose() + &q;
            x = xp;
            let z = DVector::from_fn(3, |_, _| lcg(&mut seed));
            eif.update(&lin, &z, None).unwrap();
            let (x2, p2) = ekf_update(&x, &p, &lin, &z);
            x = x2;
            p = p2;
            let pe = eif.covariance().unwrap();
            assert!((eif.x() - &x).norm() / x.norm().max(1.0) < 1e-10, "state");
            assert!((&pe - &p).norm() / p.norm() < 1e-10, "covariance");
            steps += 1;
        }
        assert_eq!(steps, 200);
    }

    #[test]
    fn nonlinear_update_and_angle_wrapping_match_the_ekf() {
        let x0 = DVector::from_vec(vec![-2.0, 0.01]);
        let p0 = DMatrix::identity(2, 2) * 0.5;
        let mut eif = InformationFilter::new(x0.clone(), &p0).unwrap();
        // A bearing just across the -pi/pi cut: the residual must wrap, not jump by 2 pi.
        let z = DVector::from_vec(vec![2.1, -std::f64::consts::PI + 0.02]);
        let rep = eif.update(&RangeBearing, &z, None).unwrap();
        assert!(
            rep.innovation[1].abs() < 0.1,
            "wrapped innovation {}",
            rep.innovation[1]
        );
        let (x, p) = ekf_update(&x0, &p0, &RangeBearing, &z);
        assert!((eif.x() - x).norm() < 1e-12);
        assert!((eif.covariance().unwrap() - p).norm() < 1e-12);
    }

    #[test]
    fn the_gate_rejects_inconsistent_measurements() {
        let mut eif = InformationFilter::new(DVector::zeros(2), &DMatrix::identity(2, 2)).unwrap();
        let lin = Linear {
            h: DMatrix::identity(2, 2),
            r: DMatrix::identity(2, 2) * 0.01,
        };
        let far = DVector::from_vec(vec![30.0, 0.0]);
        let rep = eif.update(&lin, &far, Some(13.8)).unwrap(); // chi-square 2 dof, 99.9 %
        assert!(!rep.accepted && rep.nis > 13.8);
        assert_eq!(eif.x(), &DVector::zeros(2));
        let near = DVector::from_vec(vec![0.5, -0.5]);
        assert!(eif.update(&lin, &near, Some(13.8)).unwrap().accepted);
    }

    #[test]
    fn long_runs_stay_symmetric_positive_definite() {
        let n = 4;
        let mut eif = InformationFilter::new(DVector::zeros(n), &DMatrix::identity(n, n)).unwrap();
        let lin = Linear {
            h: DMatrix::from_row_slice(1, n, &[1.0, 0.0, 0.0, 0.0]),
            r: DMatrix::identity(1, 1) * 1e-4,
        };
        let f = DMatrix::identity(n, n);
        let q = DMatrix::from_diagonal(&DVector::from_vec(vec![1e-6, 1e-3, 1e-3, 1e-9]));
        let mut seed = 3;
        for _ in 0..20_000 {
            let xp = eif.x().clone();
            eif.predict(xp, &f, &q).unwrap();
            eif.update(&lin, &DVector::from_element(1, lcg(&mut seed)), None)
                .unwrap();
        }
        let y = eif.information();
        assert!((y - y.transpose()).norm() == 0.0);
        assert!(Cholesky::new(y.clone()).is_some());
        assert!(eif.x().iter().all(|v| v.is_finite()));
    }

    #[test]
    fn bad_inputs_are_refused() {
        assert!(matches!(
            InformationFilter::new(
                DVector::zeros(2),
                &DMatrix::from_diagonal(&DVector::from_vec(vec![1.0, -1.0]))
            ),
            Err(FusionError::NotPositiveDefinite { .. })
        ));
        assert!(InformationFilter::new(DVector::zeros(3), &DMatrix::identity(2, 2)).is_err());
        let mut eif = InformationFilter::new(DVector::zeros(2), &DMatrix::identity(2, 2)).unwrap();
        let lin = Linear {
            h: DMatrix::identity(2, 2),
            r: DMatrix::identity(2, 2),
        };
        assert!(eif
            .update(&lin, &DVector::from_vec(vec![f64::NAN, 0.0]), None)
            .is_err());
        assert!(eif.update(&lin, &DVector::zeros(3), None).is_err());
        assert!(eif
            .predict(
                DVector::zeros(2),
                &DMatrix::identity(3, 3),
                &DMatrix::identity(2, 2)
            )
            .is_err());
    }
}
