//! Still phases and the motion constraints of a ground rover: a detector of standing still, and
//! the settings of the zero-velocity, zero-rate and non-holonomic updates the filter applies.
//!
//! The detector is the moving-window test of pedestrian and rover inertial navigation (Skog et
//! al.'s SHOE, in two parts): over the last `window_s` of IMU samples,
//!
//! ```text
//! T_g = mean |gyro - bg|² / (3 gyro_sigma²)        (the rates left after the bias estimate)
//! T_a = mean |accel - mean(accel)|² / (3 accel_sigma²)   (vibration and motion)
//! ```
//!
//! both near 1 at rest (their expectation when the IMU noise is what `gyro_sigma` and
//! `accel_sigma` say), and the rover is still while `T_g < still_gyro_ratio` and
//! `T_a < still_accel_ratio`. A still phase also ends when the window's mean specific force leaves
//! the phase's own mean, `|mean - mean_phase|² / (3 accel_sigma² (1/n + 1/N)) >= still_shift_ratio`:
//! a rover starting to drive accelerates before its vibration shows (Katwijk: 0.7 s earlier, in
//! which a zero-velocity update would have held it at rest through 0.08 m/s). An odometry measurement faster than `still_odometry_speed` (m/s) or
//! `still_odometry_rate` (rad/s) vetoes it for one window: a simulated rover drives without
//! vibration, and on flat ground its IMU alone cannot tell driving straight from standing still.

use std::collections::VecDeque;

use super::params::check_range;
use nalgebra::Vector3;

/// What the filter does about a ground rover's motion (every field documented with its unit).
#[derive(Debug, Clone, PartialEq)]
pub struct Constraints {
    /// Zero-velocity and zero-rate updates while the detector says still.
    pub zero_velocity: bool,
    /// Where the detector's decision turns to still (a stop; with `zero_velocity` only), the
    /// velocity's variance is opened by the speed squared before the first zero-velocity update: a
    /// rover stops within a second, so the speed it loses is news of the stop, not of a speed
    /// error that grew since the last fix. Without it, after a long outage the update took the
    /// speed to zero through the position-velocity correlation and moved the position back along
    /// the track by about the speed times half the outage (Katwijk, a stop 28 s into a 30 s
    /// outage: 2.9 m). Only where that update passes its gate unopened (tried on a copy): opened,
    /// it passes any gate, and a smooth drive that the IMU alone takes for rest would be stopped
    /// where the fixes know the speed.
    pub stop_opens_velocity: bool,
    /// Non-holonomic constraint while driving: O does not move sideways or vertically in the body
    /// frame; applied only where no odometry measures the body velocity (none in the last second).
    pub nonholonomic: bool,
    /// Apply the non-holonomic constraint beside odometry too.
    pub nonholonomic_with_odometry: bool,
    /// Zero-velocity update's standard deviation, m/s (the IMU point's vibration at rest).
    pub zero_velocity_sigma: f64,
    /// Zero-rate update's standard deviation, rad/s (beyond the gyro noise, per IMU sample).
    pub zero_rate_sigma: f64,
    /// Non-holonomic constraint's standard deviations, m/s, sideways (y) and vertical (z): the
    /// sideslip of skid steering and the pitching over rough ground.
    pub nonholonomic_sigma_y: f64,
    pub nonholonomic_sigma_z: f64,
    /// Period of the zero-velocity and non-holonomic updates, s: their errors are correlated over
    /// this time, so they are applied at most once per period (the zero-rate update, whose error is
    /// the gyro's white noise, at every sample).
    pub constraint_period_s: f64,
    /// The detector's window, s.
    pub still_window_s: f64,
    /// Thresholds of the detector's two statistics (dimensionless, 1 at rest).
    pub still_gyro_ratio: f64,
    pub still_accel_ratio: f64,
    /// Threshold of the mean-shift statistic that ends a still phase (dimensionless, 1 at rest;
    /// 5.4 is chi-square's 99.9 % point with 3 degrees of freedom, over 3).
    pub still_shift_ratio: f64,
    /// Odometry faster than these says the rover moves (m/s, rad/s).
    pub still_odometry_speed: f64,
    pub still_odometry_rate: f64,
    /// Manoeuvres: for `manoeuvre_s` after a still phase ends, or after the accelerometers'
    /// summed NIS over the last `manoeuvre_window_s` passes its chi-square `manoeuvre_probability`
    /// point, the acceleration process's sigma is raised to `manoeuvre_acceleration_sigma` (m/s²).
    /// A slow rover's Gauss-Markov acceleration is a prior that its speed changes little (what lets
    /// the IMU hold the speed through a fix outage); a start, a stop or a wheel hitting an edge
    /// breaks it for a moment, and the filter must follow (Katwijk: 5 m behind after 30 s without
    /// fixes when a start was held near zero; the simulator's rover starts at 1.3 m/s²).
    pub manoeuvre_s: f64,
    pub manoeuvre_acceleration_sigma: f64,
    /// And the velocity's white noise density is raised to this (m²/s³) in a manoeuvre.
    pub manoeuvre_velocity_noise: f64,
    pub manoeuvre_window_s: f64,
    pub manoeuvre_probability: f64,
    /// The speed's wander learnt from the position fixes: the velocity's white noise density is
    /// `velocity_noise` times a scale in `[velocity_noise_min_scale, 1]` that follows the fixes'
    /// NIS per degree of freedom (an exponential mean over `velocity_noise_adapt_s`, s; 0 turns it
    /// off). `velocity_noise` is what a rover's speed may wander; on a steady stretch the fixes
    /// show it wanders less, and a filter kept at the bound is pessimistic there (Katwijk,
    /// 157-174 s: the fixes' NIS 5-10x below its expectation). The scale never rises above 1, so a
    /// fix jump is not absorbed into the process noise: the monitor still sees it. 10 s: on
    /// Katwijk 5-12 s leave no flagged stretch over 10 s, 15 s one of 17 s (once the velocity
    /// turned with the heading and the fixes' innovations shrank).
    pub velocity_noise_adapt_s: f64,
    pub velocity_noise_min_scale: f64,
}

impl Default for Constraints {
    fn default() -> Self {
        Constraints {
            zero_velocity: true,
            stop_opens_velocity: true,
            nonholonomic: true,
            nonholonomic_with_odometry: false,
            zero_velocity_sigma: 0.01,
            zero_rate_sigma: 1e-4,
            nonholonomic_sigma_y: 0.02,
            // an IMU pitched against the chassis (Katwijk: 2.4 deg at rest) sees the chassis' own
            // velocity with a vertical part (7 mm/s at 0.17 m/s): 0.03 m/s covers it and keeps the
            // vertical consistent (Katwijk: the fixes' z innovations 0.57 of their sigma at
            // 0.1 m/s, 1.08 at 0.03; the 30 s outages unchanged, 1.46 -> 1.49 m)
            nonholonomic_sigma_z: 0.03,
            constraint_period_s: 0.1,
            still_window_s: 0.3,
            still_gyro_ratio: 2.0,
            still_accel_ratio: 2.0,
            still_shift_ratio: 5.4,
            still_odometry_speed: 0.01,
            still_odometry_rate: 0.01,
            manoeuvre_s: 2.0,
            manoeuvre_acceleration_sigma: 1.0,
            manoeuvre_velocity_noise: 0.0,
            manoeuvre_window_s: 0.1,
            manoeuvre_probability: 0.999,
            velocity_noise_adapt_s: 10.0,
            velocity_noise_min_scale: 0.1,
        }
    }
}

impl Constraints {
    /// Checks every number's range; names the first out of it.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("zero_velocity_sigma", self.zero_velocity_sigma),
            ("zero_rate_sigma", self.zero_rate_sigma),
            ("nonholonomic_sigma_y", self.nonholonomic_sigma_y),
            ("nonholonomic_sigma_z", self.nonholonomic_sigma_z),
            ("constraint_period_s", self.constraint_period_s),
            ("still_window_s", self.still_window_s),
            ("still_gyro_ratio", self.still_gyro_ratio),
            ("still_accel_ratio", self.still_accel_ratio),
            ("still_shift_ratio", self.still_shift_ratio),
            ("still_odometry_speed", self.still_odometry_speed),
            ("still_odometry_rate", self.still_odometry_rate),
            (
                "manoeuvre_acceleration_sigma",
                self.manoeuvre_acceleration_sigma,
            ),
            ("manoeuvre_window_s", self.manoeuvre_window_s),
        ] {
            check_range(name, v, 0.0, 1e6, true)?;
        }
        check_range("manoeuvre_s", self.manoeuvre_s, 0.0, 1e6, false)?;
        check_range(
            "velocity_noise_adapt_s",
            self.velocity_noise_adapt_s,
            0.0,
            1e6,
            false,
        )?;
        check_range(
            "velocity_noise_min_scale",
            self.velocity_noise_min_scale,
            0.0,
            1.0,
            true,
        )?;
        check_range(
            "manoeuvre_velocity_noise",
            self.manoeuvre_velocity_noise,
            0.0,
            1e6,
            false,
        )?;
        check_range(
            "manoeuvre_probability",
            self.manoeuvre_probability,
            0.5,
            1.0 - 1e-12,
            false,
        )?;
        Ok(())
    }
}

/// The detector's state: the window of IMU samples and the last odometry that said "moving".
#[derive(Debug, Clone, Default)]
pub struct StillDetector {
    window: VecDeque<(f64, Vector3<f64>, Vector3<f64>)>,
    moving_until: f64,
    still: bool,
    since: Option<f64>,
    intervals: Vec<(f64, f64)>,
    /// Sum and count of the specific force over the current still phase.
    phase_sum: Vector3<f64>,
    phase_n: usize,
}

impl StillDetector {
    /// Whether `t` is within `manoeuvre_s` of the end of a still phase (the rover starting).
    pub fn starting(&self, c: &Constraints, t: f64) -> bool {
        !self.still
            && self
                .intervals
                .last()
                .is_some_and(|&(_, end)| t >= end && t - end < c.manoeuvre_s)
    }
}

impl StillDetector {
    /// An odometry measurement at `t`: fast enough, it says "moving" for one window.
    pub fn odometry(&mut self, c: &Constraints, t: f64, speed: f64, yaw_rate: f64) {
        if speed > c.still_odometry_speed || yaw_rate.abs() > c.still_odometry_rate {
            self.moving_until = t + c.still_window_s;
        }
    }

    /// An IMU sample at `t` (body frame) with the current gyro bias estimate and the sensors'
    /// standard deviations per sample, `(gyro, accel)`; returns whether the rover is still now.
    pub fn imu(
        &mut self,
        c: &Constraints,
        (gyro_sigma, accel_sigma): (f64, f64),
        t: f64,
        gyro: Vector3<f64>,
        accel: Vector3<f64>,
        bias: Vector3<f64>,
    ) -> bool {
        self.window.push_back((t, gyro, accel));
        while self
            .window
            .front()
            .is_some_and(|(t0, _, _)| *t0 < t - c.still_window_s)
        {
            self.window.pop_front();
        }
        let full = self
            .window
            .front()
            .is_some_and(|(t0, _, _)| t - t0 >= 0.9 * c.still_window_s);
        let still = full && t >= self.moving_until && {
            let n = self.window.len() as f64;
            let mean_a = self.window.iter().map(|s| s.2).sum::<Vector3<f64>>() / n;
            let tg = self
                .window
                .iter()
                .map(|s| (s.1 - bias).norm_squared())
                .sum::<f64>()
                / (n * 3.0 * gyro_sigma * gyro_sigma);
            let ta = self
                .window
                .iter()
                .map(|s| (s.2 - mean_a).norm_squared())
                .sum::<f64>()
                / (n * 3.0 * accel_sigma * accel_sigma);
            let shifted = self.still && self.phase_n > 0 && {
                let np = self.phase_n as f64;
                let d = mean_a - self.phase_sum / np;
                d.norm_squared() / (3.0 * accel_sigma * accel_sigma * (1.0 / n + 1.0 / np))
                    >= c.still_shift_ratio
            };
            tg < c.still_gyro_ratio && ta < c.still_accel_ratio && !shifted
        };
        if still {
            self.phase_sum += accel;
            self.phase_n += 1;
        } else {
            self.phase_sum = Vector3::zeros();
            self.phase_n = 0;
        }
        match (self.still, still) {
            (false, true) => self.since = Some(t),
            (true, false) => {
                if let Some(s) = self.since.take() {
                    self.intervals.push((s, t));
                }
            }
            _ => {}
        }
        self.still = still;
        still
    }

    /// The per-axis variance of the specific force over the window (zeros before two samples).
    pub fn accel_variance(&self) -> Vector3<f64> {
        let n = self.window.len();
        if n < 2 {
            return Vector3::zeros();
        }
        let mean = self.window.iter().map(|s| s.2).sum::<Vector3<f64>>() / n as f64;
        self.window
            .iter()
            .map(|s| (s.2 - mean).component_mul(&(s.2 - mean)))
            .sum::<Vector3<f64>>()
            / (n - 1) as f64
    }

    /// Whether the last sample was still.
    pub fn is_still(&self) -> bool {
        self.still
    }

    /// The still intervals `(start, end)` detected so far, the current one ending at `now`.
    pub fn intervals(&self, now: f64) -> Vec<(f64, f64)> {
        let mut out = self.intervals.clone();
        if let Some(s) = self.since {
            out.push((s, now));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        // uniform on [-sqrt(3), sqrt(3)]: unit variance
        (((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0) * 3f64.sqrt()
    }

    #[test]
    fn rest_then_a_turn_then_rest() {
        let c = Constraints::default();
        let mut d = StillDetector::default();
        let (sg, sa) = (0.004, 0.2);
        let mut seed = 1;
        let bias = Vector3::new(3e-4, -1e-4, 2e-4);
        let mut decisions = Vec::new();
        for k in 0..1250 {
            let t = k as f64 * 0.008;
            let turning = (4.0..6.0).contains(&t);
            let rate = if turning { 0.05 } else { 0.0 };
            let gyro = bias
                + Vector3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * sg
                + Vector3::new(0.0, 0.0, rate);
            let accel = Vector3::new(0.0, 0.0, 9.81)
                + Vector3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * sa;
            decisions.push((t, d.imu(&c, (sg, sa), t, gyro, accel, bias)));
        }
        let frac = |lo: f64, hi: f64| {
            let v: Vec<bool> = decisions
                .iter()
                .filter(|(t, _)| (lo..hi).contains(t))
                .map(|d| d.1)
                .collect();
            v.iter().filter(|s| **s).count() as f64 / v.len() as f64
        };
        assert!(frac(0.5, 4.0) > 0.97, "still at rest: {}", frac(0.5, 4.0));
        assert_eq!(frac(4.05, 6.0), 0.0, "a 0.05 rad/s turn is motion");
        assert!(frac(6.5, 10.0) > 0.97);
        let iv = d.intervals(10.0);
        assert!(iv.len() >= 2 && iv[0].1 >= 4.0 && iv[0].1 < 4.1, "{iv:?}");
        // odometry vetoes a still-looking IMU
        d.odometry(&c, 10.0, 0.1, 0.0);
        let g = bias;
        assert!(!d.imu(&c, (sg, sa), 10.008, g, Vector3::new(0.0, 0.0, 9.81), bias));
    }
}
