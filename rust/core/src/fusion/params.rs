//! The filter's process model and sensor noise (Sect. 5), every number configurable.
//!
//! # How the IMU enters (`gyro_input`, `accel_input`)
//!
//! The paper models the angular rates and the accelerations as first-order Gauss-Markov states that
//! the gyros and accelerometers *measure*. On real rovers the rate half of that model does not hold:
//! a rate that reverts to zero within `rate.tau_s` cannot follow a sustained turn, so part of every
//! turn is taken for gyro bias, and the attitude, integrated from the rate state, lags the gyros
//! (a perfect IMU turning at 0.1 rad/s for 10 s: yaw 0.9955 instead of 1.0 rad, z-gyro bias
//! 4.4e-4 rad/s; on the Katwijk rover the z bias ran to -0.03 rad/s and the heading 116° away from
//! the integrated gyros in 70 s). With `gyro_input` (the default) the gyros drive the attitude as a
//! strapdown navigator's do: `w = (gyro - bg)` (z divided by `1 + sgz`) replaces the rate state at
//! every sample and carries the gyro noise; the biases then change only through what the other
//! sensors and the zero-rate updates say. `gyro_input = false` is the paper's model, kept for
//! comparison.
//!
//! The acceleration half is kept by default (`accel_input = false`), with a ground rover's values:
//! on a slow rover the accelerometers' low frequencies are its tilt and bias errors and its
//! drive's vibration, not its accelerations (Katwijk: a 1.5 mm/s² error in the along-track
//! acceleration, 0.01 deg of tilt, is 0.7 m after 30 s without fixes). So the acceleration is a
//! small, fast Gauss-Markov process (sigma 0.005 m/s², tau 0.3 s), the speed wanders as a random
//! walk (`velocity_noise` 1.5e-3 m²/s³), the accelerometers mostly measure the tilt, and the
//! acceleration opens to `manoeuvre_acceleration_sigma` where they stand out of their noise: a
//! start, a stop, a wheel hitting an edge (see [`super::still::Constraints`]). Measured on Katwijk
//! with fixes withheld, every 10 s and 30 s window at 5 s steps: 0.31 and 1.56 m at the outages'
//! ends against 0.48 and 2.25 m for extrapolating the last two fixes. Where position fixes come in,
//! the speed's wander is learnt from them ([`super::still::Constraints::velocity_noise_adapt_s`]). With `accel_input = true` the
//! accelerometers drive the velocity instead (`a = R (accel - ba) - g e_z`), as for a vehicle whose
//! accelerations are large against its sensor errors.

use nalgebra::{Matrix3, Vector3};

/// A first-order Gauss-Markov process: time constant `tau_s` (s) and stationary standard deviation
/// `sigma` (in the state's unit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussMarkov {
    pub tau_s: f64,
    pub sigma: f64,
}

impl GaussMarkov {
    /// Transition factor and discrete noise variance over `dt`.
    pub fn discrete(&self, dt: f64) -> (f64, f64) {
        let phi = (-dt / self.tau_s).exp();
        (phi, self.sigma * self.sigma * (1.0 - phi * phi))
    }
}

/// The process model and the sensors' noise.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelParams {
    /// Gyros drive the attitude (strapdown) instead of measuring a Gauss-Markov rate state.
    pub gyro_input: bool,
    /// Accelerometers drive the velocity instead of measuring a Gauss-Markov acceleration state.
    pub accel_input: bool,
    /// The velocity turns with the heading: `v' = a + (Oz e_z) x v`, `Oz = (R w)_z` the body's
    /// rotation about the vertical. A ground vehicle's velocity turns with it, so a turn at
    /// constant speed is not an acceleration the model's Gauss-Markov `a` (small and fast for a
    /// rover) must supply. Off (the paper's random-walk velocity), a long turn without fixes was
    /// turned by the non-holonomic updates alone, which drew the speed down: Katwijk's 30 s
    /// outages ended 1.56 m off, mostly short, against 1.02 m with it on. Only the vertical part:
    /// the body's pitching and rolling over bumps and edges do not carry the velocity as a turn
    /// does (the whole rotation made the simulator's sharp-edge runs worse, 22.8 -> 29.3 mm mean at
    /// the goal). The accelerometers' model stays `R^T (a + g e_z) + b_a`: the turn's centripetal
    /// part (0.01 m/s² at Katwijk's 0.18 m/s and 0.05 rad/s) stays in their noise; modelled with
    /// its derivatives it made the speed observable through the turn rate, which a driving rover's
    /// gyros carry with their vibration (the outages then ended 9 m off). No effect with
    /// `accel_input`, whose accelerometers drive the velocity, centripetal part included, and
    /// none in a [`super::RoverFilter`] whose constraints turn the non-holonomic constraint off
    /// (both say the vehicle is a wheeled one: a MAV's velocity does not follow its heading).
    pub velocity_turns_with_heading: bool,
    /// Angular rates (rad/s; used when `gyro_input` is off).
    pub rate: GaussMarkov,
    /// Accelerations of the IMU, world frame (m/s²; used when `accel_input` is off).
    pub accel: GaussMarkov,
    /// Gyro biases (rad/s).
    pub gyro_bias: GaussMarkov,
    /// Accelerometer biases (m/s²).
    pub accel_bias: GaussMarkov,
    /// z-gyro scale error (dimensionless).
    pub gyro_scale: GaussMarkov,
    /// Odometry scale errors on x and z (dimensionless).
    pub odometry_scale: GaussMarkov,
    /// White noise densities on position (m²/s), velocity (m²/s³) and attitude (rad²/s).
    pub position_noise: f64,
    pub velocity_noise: f64,
    pub attitude_noise: f64,
    /// Gravity, m/s².
    pub gravity: f64,
    /// Gyro white noise, rad/s (standard deviation per sample).
    pub gyro_sigma: f64,
    /// Accelerometer white noise, m/s² (per sample).
    pub accel_sigma: f64,
    /// Accelerometer noise from the still detector's window: the variance of the last
    /// `still_window_s` of readings per axis where it exceeds `accel_sigma²`. A rover's drive
    /// shakes its IMU harder than at rest, where `accel_sigma` is measured (Katwijk: 0.19 m/s² at
    /// rest, 0.3-0.5 m/s² driving).
    pub accel_noise_from_window: bool,
    /// Inclinometer noise, rad.
    pub inclinometer_sigma: f64,
    /// Odometry velocity noise floor, m/s.
    pub odometry_sigma: f64,
    /// Odometry velocity variance per unit acceleration, (m/s)² per m/s².
    pub odometry_accel_gain: f64,
    /// Odometry velocity variance per unit angular rate, (m/s)² per rad/s: 3D-Odometry's errors
    /// concentrate where the chassis turns and articulates (an extension of the paper's model).
    pub odometry_rate_gain: f64,
    /// Odometry yaw-rate noise floor, rad/s.
    pub odometry_yaw_sigma: f64,
    /// Odometry yaw-rate variance per unit angular rate, (rad/s)² per rad/s.
    pub odometry_yaw_gain: f64,
    /// Position of the IMU relative to O in the body frame, m (the lever arm).
    pub lever_arm: Vector3<f64>,
    /// `body_from_imu`: the IMU's mounting rotation; readings are rotated into the body frame.
    pub imu_rotation: Matrix3<f64>,
    /// The point that position fixes measure (a GNSS antenna), relative to O in the body frame, m.
    pub antenna: Vector3<f64>,
    /// The values the gyro and accelerometer biases revert to, rad/s and m/s² (the turn-on biases,
    /// for example from a static initialisation): a Gauss-Markov bias is `mean + b` with `b`
    /// zero-mean. Zero by default; a large real bias with a zero mean would be pulled towards zero
    /// at `|b| / tau` (EuRoC's ADIS16448: 0.077 rad/s on one axis, 8e-5 rad/s per second at 1000 s).
    pub gyro_bias_mean: Vector3<f64>,
    pub accel_bias_mean: Vector3<f64>,
}

impl Default for ModelParams {
    fn default() -> Self {
        ModelParams {
            gyro_input: true,
            accel_input: false,
            velocity_turns_with_heading: true,
            rate: GaussMarkov {
                tau_s: 0.5,
                sigma: 0.5,
            },
            // a ground rover's speed changes little (see the module doc); manoeuvres open it
            accel: GaussMarkov {
                tau_s: 0.3,
                sigma: 0.005,
            },
            // the drift after the turn-on bias (measured at rest or learnt from the start's spread)
            gyro_bias: GaussMarkov {
                tau_s: 1000.0,
                sigma: 5e-4,
            },
            // the accelerometers' offset includes the IMU's tilt against the chassis under load and
            // the drive's vibration rectification (Katwijk: 0.2 m/s² between rest and driving)
            accel_bias: GaussMarkov {
                tau_s: 1000.0,
                sigma: 0.1,
            },
            gyro_scale: GaussMarkov {
                tau_s: 1000.0,
                sigma: 0.02,
            },
            odometry_scale: GaussMarkov {
                tau_s: 5.0,
                sigma: 0.05,
            },
            position_noise: 1e-6,
            // the speed's slow wander (0.067 m/s in 3 s), which the accelerometers cannot follow
            velocity_noise: 1.5e-3,
            attitude_noise: 1e-6,
            gravity: 9.81,
            gyro_sigma: 5e-3,
            accel_sigma: 2e-2,
            accel_noise_from_window: true,
            inclinometer_sigma: 2e-3,
            odometry_sigma: 5e-2,
            odometry_accel_gain: 0.1,
            odometry_rate_gain: 0.0,
            odometry_yaw_sigma: 1.5e-2,
            odometry_yaw_gain: 5e-2,
            lever_arm: Vector3::zeros(),
            imu_rotation: Matrix3::identity(),
            antenna: Vector3::zeros(),
            gyro_bias_mean: Vector3::zeros(),
            accel_bias_mean: Vector3::zeros(),
        }
    }
}

/// The largest standard deviation, density or gain accepted: beyond it a variance overflows in the
/// filter's products (`1e200` squared is infinite).
pub const MAX_NOISE: f64 = 1e6;

/// Checks `lo <= v <= hi` (finite); the message names the parameter and the range.
pub(crate) fn check_range(
    name: &str,
    v: f64,
    lo: f64,
    hi: f64,
    open_lo: bool,
) -> Result<(), String> {
    let ok = v.is_finite() && v <= hi && if open_lo { v > lo } else { v >= lo };
    if ok {
        Ok(())
    } else {
        let bracket = if open_lo { "(" } else { "[" };
        Err(format!(
            "{name}: expected a finite value in {bracket}{}, {}], got {}",
            crate::show_number(lo),
            crate::show_number(hi),
            crate::show_number(v)
        ))
    }
}

impl ModelParams {
    /// Checks that every number is finite and in its range; names the first that is not.
    pub fn validate(&self) -> Result<(), String> {
        let gm = [
            ("rate", self.rate),
            ("acceleration", self.accel),
            ("gyro_bias", self.gyro_bias),
            ("accel_bias", self.accel_bias),
            ("gyro_scale", self.gyro_scale),
            ("odometry_scale", self.odometry_scale),
        ];
        for (name, g) in gm {
            check_range(&format!("{name}_tau_s"), g.tau_s, 0.0, 1e12, true)?;
            check_range(&format!("{name}_sigma"), g.sigma, 0.0, MAX_NOISE, true)?;
        }
        for (name, v) in [
            ("position_noise", self.position_noise),
            ("velocity_noise", self.velocity_noise),
            ("attitude_noise", self.attitude_noise),
            ("gyro_sigma", self.gyro_sigma),
            ("accel_sigma", self.accel_sigma),
            ("inclinometer_sigma", self.inclinometer_sigma),
            ("odometry_sigma", self.odometry_sigma),
            ("odometry_yaw_sigma", self.odometry_yaw_sigma),
        ] {
            check_range(name, v, 0.0, MAX_NOISE, true)?;
        }
        for (name, v) in [
            ("odometry_accel_gain", self.odometry_accel_gain),
            ("odometry_rate_gain", self.odometry_rate_gain),
            ("odometry_yaw_gain", self.odometry_yaw_gain),
        ] {
            check_range(name, v, 0.0, MAX_NOISE, false)?;
        }
        check_range("gravity", self.gravity, 0.0, 100.0, false)?;
        for (name, v) in [("lever_arm", &self.lever_arm), ("antenna", &self.antenna)] {
            for (c, x) in ["x", "y", "z"].iter().zip(v.iter()) {
                check_range(&format!("{name}_{c}"), *x, -1e3, 1e3, false)?;
            }
        }
        for (name, v) in [
            ("gyro_bias_mean", &self.gyro_bias_mean),
            ("accel_bias_mean", &self.accel_bias_mean),
        ] {
            for (c, x) in ["x", "y", "z"].iter().zip(v.iter()) {
                check_range(&format!("{name}_{c}"), *x, -MAX_NOISE, MAX_NOISE, false)?;
            }
        }
        let r = &self.imu_rotation;
        let orth = (r.transpose() * r - Matrix3::identity()).abs().max();
        if !(r.iter().all(|v| v.is_finite()) && orth < 1e-6 && (r.determinant() - 1.0).abs() < 1e-6)
        {
            return Err(format!(
                "imu_rotation: expected a rotation matrix (body_from_imu), got |R^T R - I| = {orth:e}, det = {}",
                r.determinant()
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_markov_keeps_its_stationary_variance() {
        let g = GaussMarkov {
            tau_s: 2.0,
            sigma: 0.3,
        };
        let (phi, q) = g.discrete(0.01);
        let mut var = 0.09;
        for _ in 0..1000 {
            var = phi * phi * var + q;
        }
        assert!((var - 0.09).abs() < 1e-12);
    }

    #[test]
    fn out_of_range_parameters_are_named() {
        assert!(ModelParams::default().validate().is_ok());
        let huge = ModelParams {
            accel: GaussMarkov {
                tau_s: 1.0,
                sigma: 1e200,
            },
            ..ModelParams::default()
        };
        assert!(huge
            .validate()
            .unwrap_err()
            .starts_with("acceleration_sigma"));
        let g = ModelParams {
            gravity: 1e300,
            ..ModelParams::default()
        };
        assert!(g.validate().unwrap_err().starts_with("gravity"));
        let r = ModelParams {
            imu_rotation: Matrix3::identity() * 2.0,
            ..ModelParams::default()
        };
        assert!(r.validate().unwrap_err().starts_with("imu_rotation"));
    }
}
