//! The rover's filter: the EIF over the paper's state ([`super::state`]) with time, sensors and the
//! camera clone handled, online ([`RoverFilter`]); over a whole log in [`super::batch`] ([`run`]),
//! what it reports in [`super::report`] (both re-exported here).
//!
//! Time policy: every measurement carries its time; the filter predicts to it first. A time before
//! the filter's current time is an error ([`FusionError::OutOfOrder`]), never a silent reordering; a
//! time within [`SAME_INSTANT_S`] after the current one is the same instant and needs no prediction
//! (several sensors at one instant, whose clocks differ by rounding). The batch
//! [`run`] sorts its events by time (stable, in the order of [`EventKind`] at equal times).

pub use super::batch::{run, Event, EventKind, RunOptions, RunOutput};
pub use super::report::{Diagnostic, Gates, ImuReport, Sensor};

use super::eif30::Eif30;
use super::params::ModelParams;
use super::propagate::{self, ImuInput};
use super::sensors;
use super::state::idx;
use super::still::{Constraints, StillDetector};
use super::{FusionError, MeasurementModel, UpdateReport};
use nalgebra::{DMatrix, DVector, Vector3};

/// Times closer than this (s) are one instant.
pub const SAME_INSTANT_S: f64 = 1e-9;

/// The non-holonomic constraint stands in for odometry: it is applied only when no odometry
/// measurement came within this time (s), since odometry measures the body velocity it assumes
/// (an articulated chassis on hills moves its centre vertically in the body frame: the constraint
/// cost the simulated hills 98 mm at the goal against 21 mm without).
pub const ODOMETRY_COVERS_S: f64 = 1.0;

/// The longest prediction accepted (s, 11.6 days): beyond it the covariance of a 30-state
/// filter loses every digit (a timestamp in the wrong unit, nanoseconds read as seconds).
pub const MAX_PREDICTION_S: f64 = 1e6;

/// The online filter.
#[derive(Debug, Clone)]
pub struct RoverFilter {
    filter: Eif30,
    params: ModelParams,
    gates: Gates,
    constraints: Constraints,
    t: f64,
    clone_pending: bool,
    clone_time: Option<f64>,
    detector: StillDetector,
    last_zero_velocity: f64,
    last_nonholonomic: f64,
    /// The still detector's last decision (a stop is its change to still).
    was_still: bool,
    /// The accelerometers' recent NIS `(t, nis)` and the end of the current manoeuvre phase.
    accel_nis: std::collections::VecDeque<(f64, f64)>,
    manoeuvre_until: f64,
    /// The manoeuvre test's thresholds by degrees of freedom (computed when first needed), and
    /// for one sample.
    manoeuvre_threshold: Vec<f64>,
    manoeuvre_onset: f64,
    /// The time of the last odometry measurement (the non-holonomic constraint stands in for one).
    last_odometry: f64,
    /// The speed's wander learnt from the fixes (see [`Constraints::velocity_noise_adapt_s`]): the
    /// scale on `velocity_noise`, the last fix's time, and the parameters with the scale applied.
    velocity_scale: f64,
    last_fix: f64,
    scaled_params: ModelParams,
    /// The prediction's workspace, reused.
    step: Box<propagate::Step>,
}

fn check_finite(what: &str, v: &[f64]) -> Result<(), FusionError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(FusionError::NonFinite { what: what.into() })
    }
}

impl RoverFilter {
    /// A filter at time `t0` with mean `x0` (30) and covariance `p0` (30x30), the default motion
    /// constraints.
    pub fn new(
        t0: f64,
        x0: DVector<f64>,
        p0: &DMatrix<f64>,
        params: ModelParams,
        gates: Gates,
    ) -> Result<Self, FusionError> {
        Self::with_constraints(t0, x0, p0, params, gates, Constraints::default())
    }

    /// A filter with its motion constraints given.
    pub fn with_constraints(
        t0: f64,
        x0: DVector<f64>,
        p0: &DMatrix<f64>,
        params: ModelParams,
        gates: Gates,
        constraints: Constraints,
    ) -> Result<Self, FusionError> {
        params
            .validate()
            .map_err(|what| FusionError::Parameter { what })?;
        constraints
            .validate()
            .map_err(|what| FusionError::Parameter { what })?;
        let constraints_probability = constraints.manoeuvre_probability;
        check_finite("t0", &[t0])?;
        // the velocity turns with the heading where the rover is a ground vehicle, as the
        // non-holonomic constraint says (a MAV's velocity does not follow its heading)
        let mut params = params;
        params.velocity_turns_with_heading &= constraints.nonholonomic;
        if x0.len() != idx::N {
            return Err(FusionError::Dimension {
                what: "x0".into(),
                expected: idx::N,
                got: x0.len(),
            });
        }
        Ok(RoverFilter {
            filter: Eif30::new(x0, p0)?,
            gates,
            constraints,
            t: t0,
            clone_pending: false,
            clone_time: None,
            detector: StillDetector::default(),
            last_zero_velocity: f64::NEG_INFINITY,
            last_nonholonomic: f64::NEG_INFINITY,
            was_still: false,
            accel_nis: std::collections::VecDeque::new(),
            manoeuvre_until: f64::NEG_INFINITY,
            manoeuvre_threshold: Vec::new(),
            manoeuvre_onset: super::monitor::chi2_quantile(constraints_probability, 3),
            last_odometry: f64::NEG_INFINITY,
            velocity_scale: 1.0,
            last_fix: f64::NEG_INFINITY,
            scaled_params: params.clone(),
            params,
            step: Box::default(),
        })
    }

    pub fn time(&self) -> f64 {
        self.t
    }
    pub fn x(&self) -> &DVector<f64> {
        self.filter.x()
    }
    pub fn filter(&self) -> &Eif30 {
        &self.filter
    }
    pub fn params(&self) -> &ModelParams {
        &self.params
    }
    pub fn constraints(&self) -> &Constraints {
        &self.constraints
    }
    /// The still intervals `(start, end)` the detector has found so far.
    pub fn still_intervals(&self) -> Vec<(f64, f64)> {
        self.detector.intervals(self.t)
    }
    /// The time of the pose held in the clone, once a camera image has been marked.
    pub fn clone_time(&self) -> Option<f64> {
        if self.clone_pending {
            Some(self.t)
        } else {
            self.clone_time
        }
    }

    /// Predicts to time `t` (no-op at the current time); input-driven states are held.
    pub fn predict_to(&mut self, t: f64) -> Result<(), FusionError> {
        self.step(t, None)
    }

    /// One prediction to `t`, driven by `input` where the parameters make the IMU an input (with
    /// an input, also at the current time: the sample then only refreshes the input-driven states).
    fn step(&mut self, t: f64, input: Option<&ImuInput>) -> Result<(), FusionError> {
        check_finite("t", &[t])?;
        if t < self.t - SAME_INSTANT_S {
            return Err(FusionError::OutOfOrder { t, current: self.t });
        }
        let driven = input.filter(|_| self.params.gyro_input || self.params.accel_input);
        let same = t - self.t <= SAME_INSTANT_S;
        if same && driven.is_none() {
            return Ok(());
        }
        let dt = if same { 0.0 } else { t - self.t };
        if dt > MAX_PREDICTION_S {
            return Err(FusionError::Gap {
                t,
                current: self.t,
                max: MAX_PREDICTION_S,
            });
        }
        let clone = self.clone_pending && !same;
        let base = if self.velocity_scale < 1.0 {
            &self.scaled_params
        } else {
            &self.params
        };
        if self.manoeuvring(t) {
            let mut p = base.clone();
            p.accel.sigma = p
                .accel
                .sigma
                .max(self.constraints.manoeuvre_acceleration_sigma);
            p.velocity_noise = p
                .velocity_noise
                .max(self.constraints.manoeuvre_velocity_noise);
            propagate::predict_into(&p, self.filter.x(), dt, clone, driven, &mut self.step);
        } else {
            propagate::predict_into(base, self.filter.x(), dt, clone, driven, &mut self.step);
        }
        self.filter.predict(&self.step)?;
        if clone {
            self.clone_time = Some(self.t);
            self.clone_pending = false;
        }
        if !same {
            self.t = t;
        }
        Ok(())
    }

    /// Whether the rover manoeuvres at `t`: starting from rest, or after the accelerometers'
    /// innovations said so (see [`Constraints::manoeuvre_s`]).
    pub fn manoeuvring(&self, t: f64) -> bool {
        t < self.manoeuvre_until || self.detector.starting(&self.constraints, t)
    }

    /// Records an accelerometer update and opens a manoeuvre phase when the window's NIS fails its
    /// chi-square test.
    fn accel_innovation(&mut self, t: f64, nis: f64) {
        let c = &self.constraints;
        self.accel_nis.push_back((t, nis));
        while self
            .accel_nis
            .front()
            .is_some_and(|(t0, _)| *t0 <= t - c.manoeuvre_window_s)
        {
            self.accel_nis.pop_front();
        }
        let window = c.manoeuvre_s;
        let dof = 3 * self.accel_nis.len();
        let sum: f64 = self.accel_nis.iter().map(|s| s.1).sum();
        if sum > self.manoeuvre_threshold_for(dof) {
            self.manoeuvre_until = t + window;
        }
    }

    /// The manoeuvre test's chi-square point for `dof` degrees of freedom (cached for the last).
    fn manoeuvre_threshold_for(&mut self, dof: usize) -> f64 {
        // the window's sample count varies by one or two around its mean: the points are computed
        // once each (a chi-square quantile costs a bisection)
        if dof >= self.manoeuvre_threshold.len() {
            self.manoeuvre_threshold.resize(dof + 1, f64::NAN);
        }
        if self.manoeuvre_threshold[dof].is_nan() {
            self.manoeuvre_threshold[dof] =
                super::monitor::chi2_quantile(self.constraints.manoeuvre_probability, dof);
        }
        self.manoeuvre_threshold[dof]
    }

    /// Adds `manoeuvre_acceleration_sigma²` to the acceleration's variance (a prediction of zero
    /// length with that process noise): the state's mean is unchanged.
    fn inflate_acceleration(&mut self) -> Result<(), FusionError> {
        let s2 = self.constraints.manoeuvre_acceleration_sigma.powi(2);
        self.filter.inflate(&[idx::A, idx::A + 1, idx::A + 2], s2)
    }

    fn apply(
        &mut self,
        t: f64,
        m: &dyn MeasurementModel,
        z: &[f64],
        gate: Option<f64>,
    ) -> Result<UpdateReport, FusionError> {
        check_finite("measurement", z)?;
        self.predict_to(t)?;
        self.filter.update(m, &DVector::from_row_slice(z), gate)
    }

    /// IMU sample: gyro (rad/s) and accelerometer (m/s²) in the IMU's frame (rotated into the body
    /// by `imu_rotation`). Where a half of the IMU is the prediction's input it drives the step to
    /// `t`; where it is a measurement it is an update (each with its gate). Then the still
    /// detector decides, and the motion constraints follow: zero rate (every sample) and zero
    /// velocity (once per `constraint_period_s`) while still, the non-holonomic constraint (once per
    /// period) while driving.
    pub fn update_imu(
        &mut self,
        t: f64,
        gyro: [f64; 3],
        accel: [f64; 3],
    ) -> Result<ImuReport, FusionError> {
        check_finite("gyro", &gyro)?;
        check_finite("accel", &accel)?;
        let rot = self.params.imu_rotation;
        let u = ImuInput {
            gyro: rot * Vector3::from(gyro),
            accel: rot * Vector3::from(accel),
        };
        self.step(t, Some(&u))?;
        let params = self.params.clone();
        let x = self.filter.x();
        let bias = Vector3::new(x[idx::BG], x[idx::BG + 1], x[idx::BG + 2]);
        let c = self.constraints.clone();
        let still = self.detector.imu(
            &c,
            (params.gyro_sigma, params.accel_sigma),
            t,
            u.gyro,
            u.accel,
            bias,
        );
        let g = if params.gyro_input {
            None
        } else {
            Some(self.apply(
                t,
                &sensors::Gyro(&params),
                u.gyro.as_slice(),
                self.gates.gyro,
            )?)
        };
        let a = if params.accel_input {
            None
        } else {
            let mut m = sensors::Accel::new(&params);
            if params.accel_noise_from_window {
                m.variance = m.variance.sup(&self.detector.accel_variance());
            }
            let z = DVector::from_row_slice(u.accel.as_slice());
            let onset = self.manoeuvre_onset;
            let gate = self.gates.accel.map_or(onset, |g| g.min(onset));
            let mut r = self.filter.update(&m, &z, Some(gate))?;
            if !r.accepted && r.nis > onset {
                // a manoeuvre starts at this very sample: open the acceleration's uncertainty
                // first, so that the jolt goes into the acceleration, not into the biases
                self.inflate_acceleration()?;
                self.manoeuvre_until = t + self.constraints.manoeuvre_s;
                r = self.filter.update(&m, &z, self.gates.accel)?;
            }
            self.accel_innovation(t, r.nis);
            Some(r)
        };
        let mut applied = Vec::new();
        let due = |last: f64| t - last >= c.constraint_period_s - SAME_INSTANT_S;
        let stopping = still && !self.was_still;
        self.was_still = still;
        // built only where used: its vectors would cost two allocations every sample
        let zero_velocity = || sensors::BodyVelocity {
            axes: vec![0, 1, 2],
            sigmas: vec![c.zero_velocity_sigma; 3],
            lever_arm: params.lever_arm,
        };
        if stopping && c.zero_velocity && c.stop_opens_velocity && due(self.last_zero_velocity) {
            // A stop: the speed lost is the stop's, not an error grown since the last fix. Only
            // where the zero-velocity update passes its gate without the opening (a trial on a
            // copy): opened first, it would pass any gate, and a smooth drive the IMU takes for
            // rest would be stopped.
            let passes = match self.gates.zero_velocity {
                None => true,
                Some(g) => {
                    let mut trial = self.filter.clone();
                    let z = DVector::from_row_slice(&[0.0; 3]);
                    trial.update(&zero_velocity(), &z, Some(g))?.accepted
                }
            };
            if passes {
                let x = self.filter.x();
                let speed2 = (0..3).map(|i| x[idx::V + i].powi(2)).sum::<f64>();
                self.filter
                    .inflate(&[idx::V, idx::V + 1, idx::V + 2], speed2)?;
            }
        }
        if still && c.zero_velocity {
            let m = sensors::ZeroRate {
                sigma: c.zero_rate_sigma,
            };
            applied.push((Sensor::ZeroRate, self.apply(t, &m, &[0.0; 3], None)?));
            if due(self.last_zero_velocity) {
                let m = zero_velocity();
                let gate = self.gates.zero_velocity;
                applied.push((Sensor::ZeroVelocity, self.apply(t, &m, &[0.0; 3], gate)?));
                self.last_zero_velocity = t;
            }
        } else if !still
            && c.nonholonomic
            && (c.nonholonomic_with_odometry || t - self.last_odometry > ODOMETRY_COVERS_S)
            && due(self.last_nonholonomic)
        {
            let m = sensors::BodyVelocity {
                axes: vec![1, 2],
                sigmas: vec![c.nonholonomic_sigma_y, c.nonholonomic_sigma_z],
                lever_arm: params.lever_arm,
            };
            let gate = self.gates.nonholonomic;
            applied.push((Sensor::Nonholonomic, self.apply(t, &m, &[0.0; 2], gate)?));
            self.last_nonholonomic = t;
        }
        Ok(ImuReport {
            gyro: g,
            accel: a,
            still,
            constraints: applied,
        })
    }

    /// Inclinometer: roll and pitch, rad.
    pub fn update_inclinometer(
        &mut self,
        t: f64,
        roll: f64,
        pitch: f64,
    ) -> Result<UpdateReport, FusionError> {
        let params = self.params.clone();
        self.apply(
            t,
            &sensors::Inclinometer(&params),
            &[roll, pitch],
            self.gates.inclinometer,
        )
    }

    /// 3D-Odometry over one cycle: body-frame velocity of O (m/s) and yaw rate (rad/s).
    pub fn update_odometry(
        &mut self,
        t: f64,
        velocity: [f64; 3],
        yaw_rate: f64,
    ) -> Result<UpdateReport, FusionError> {
        let params = self.params.clone();
        let z = [velocity[0], velocity[1], velocity[2], yaw_rate];
        check_finite("measurement", &z)?;
        self.last_odometry = t;
        let speed = Vector3::from(velocity).norm();
        self.detector
            .odometry(&self.constraints, t, speed, yaw_rate);
        self.apply(t, &sensors::Odometry(&params), &z, self.gates.odometry)
    }

    /// A motion command at `t` (speed m/s, turn rate rad/s): a rover told to move faster than the
    /// still detector's odometry thresholds is not still, whatever its IMU says (a simulated rover
    /// drives without vibration). No prediction, no update.
    pub fn command(&mut self, t: f64, speed: f64, yaw_rate: f64) -> Result<(), FusionError> {
        check_finite("command", &[t, speed, yaw_rate])?;
        self.detector
            .odometry(&self.constraints, t, speed.abs(), yaw_rate);
        Ok(())
    }

    /// Marks a camera image at time `t`: the pose at `t` becomes the clone the next VME motion
    /// refers to (after all updates at `t`).
    pub fn mark_image(&mut self, t: f64) -> Result<(), FusionError> {
        self.predict_to(t)?;
        self.clone_pending = true;
        Ok(())
    }

    /// VME's motion `body_prev_from_body_curr` from image time `t0` to `t1` (translation, rotation
    /// vector) with its 6x6 covariance. `t0` must be the time of the marked clone; the image at `t1`
    /// is marked for the next motion whether or not the gate accepts this one.
    pub fn update_vme(
        &mut self,
        t0: f64,
        t1: f64,
        translation: [f64; 3],
        rotation: [f64; 3],
        cov: &DMatrix<f64>,
    ) -> Result<UpdateReport, FusionError> {
        match self.clone_time() {
            Some(tc) if (tc - t0).abs() <= 1e-9 * tc.abs().max(1.0) => {}
            other => {
                return Err(FusionError::NoClone {
                    t0,
                    clone: other.unwrap_or(f64::NAN),
                })
            }
        }
        if cov.nrows() != 6 || cov.ncols() != 6 {
            return Err(FusionError::Dimension {
                what: "VME covariance".into(),
                expected: 6,
                got: cov.nrows(),
            });
        }
        let z = [
            translation[0],
            translation[1],
            translation[2],
            rotation[0],
            rotation[1],
            rotation[2],
        ];
        let m = sensors::Vme {
            cov: cov.clone(),
            lever_arm: self.params.lever_arm,
        };
        let report = self.apply(t1, &m, &z, self.gates.vme)?;
        self.clone_pending = true;
        Ok(report)
    }

    /// A position fix (world frame, m) with its 3x3 covariance.
    pub fn update_position(
        &mut self,
        t: f64,
        position: [f64; 3],
        cov: &DMatrix<f64>,
    ) -> Result<UpdateReport, FusionError> {
        if cov.nrows() != 3 || cov.ncols() != 3 {
            return Err(FusionError::Dimension {
                what: "position covariance".into(),
                expected: 3,
                got: cov.nrows(),
            });
        }
        let m = sensors::Position {
            cov: cov.clone(),
            lever_arm: self.params.lever_arm,
            antenna: self.params.antenna,
        };
        let r = self.apply(t, &m, &position, self.gates.position)?;
        if r.accepted {
            self.learn_velocity_noise(t, r.nis / 3.0);
        }
        Ok(r)
    }

    /// The scale on the velocity's noise, learnt from the fixes (1: the parameter as given).
    pub fn velocity_scale(&self) -> f64 {
        self.velocity_scale
    }

    /// Moves the velocity noise's scale towards a fix's NIS per degree of freedom, by the weight
    /// of the time since the last fix in an exponential mean over `velocity_noise_adapt_s`.
    fn learn_velocity_noise(&mut self, t: f64, nis_per_dof: f64) {
        let c = &self.constraints;
        let since = t - self.last_fix;
        self.last_fix = t;
        if c.velocity_noise_adapt_s <= 0.0 || !since.is_finite() || !nis_per_dof.is_finite() {
            return;
        }
        let w = 1.0 - (-since / c.velocity_noise_adapt_s).exp();
        let s = self.velocity_scale + w * (nis_per_dof - self.velocity_scale);
        self.velocity_scale = s.clamp(c.velocity_noise_min_scale, 1.0);
        self.scaled_params.velocity_noise = self.params.velocity_noise * self.velocity_scale;
    }

    /// Any other sensor: `z`, `h(x)` evaluated at the current mean (after predicting to `t`; call
    /// [`RoverFilter::predict_to`] first to evaluate it there), its Jacobian and noise.
    pub fn update_generic(
        &mut self,
        t: f64,
        m: &dyn MeasurementModel,
        z: &DVector<f64>,
        gate: Option<f64>,
    ) -> Result<UpdateReport, FusionError> {
        self.predict_to(t)?;
        self.filter.update(m, z, gate)
    }
}

#[cfg(test)]
mod tests;
