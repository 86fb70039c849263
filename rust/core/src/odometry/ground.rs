//! 3D-Odometry's estimate of the ground under each bogie's two wheels (paper Sect. 3).
//!
//! The ground directions under a bogie's two wheels are estimated jointly, as a 2-state filter per
//! bogie: a random-walk prior; the track (the following wheel rolls where the leading wheel rolled
//! a link length before, so what the leader met is a measurement of the follower's ground, weighed
//! by how much the leader's ground changed around that point); and the link's two rigid-body
//! constraints as the measurement, solved by Gauss-Newton from the prior and from the exact
//! kinematic solution. Where a link does not turn (flat ground, a uniform slope, a link straddling
//! a step) the constraints fix only the difference of the two directions, and the common direction
//! stays with the prior and the track. The prior is anchored: once a link has not turned (within
//! `ANCHOR_ROTATION_RAD`) over `ANCHOR_WINDOW_LINKS` link lengths of travel, its rear wheel has
//! rolled where its front wheel rolled, so both lie on one plane parallel to the link, and their
//! ground direction is set to the link's. Without it, a direction misjudged at an edge, or angle
//! noise, drove the height on flat ground (2 % of the distance with the simulator's sensors).

use super::bogie::bogie_motion;
use super::integrate::Reading;
use super::settings::OdometrySettings;
use crate::rover::N_WHEELS;
use nalgebra::{Matrix2, Vector2};
use std::collections::VecDeque;

/// Floor of a rolling distance's standard deviation, m.
pub(super) const ROLLING_FLOOR_M: f64 = 1e-5;
/// Gauss-Newton iterations of the ground-direction update (it converges in two or three).
const GROUND_ITERATIONS: usize = 8;
/// Normalised innovation (chi-square, 2 degrees of freedom, 99 %) above which a turning link's
/// prior is widened.
const INNOVATION_GATE: f64 = 9.21;
/// Correlation of the two wheels' ground directions after an anchor (both set to the link's).
const ANCHOR_CORRELATION: f64 = 0.9;

/// The anchor's window, in link lengths of travel, and the largest link rotation within it.
pub(super) const ANCHOR_WINDOW_LINKS: f64 = 1.05;
const ANCHOR_ROTATION_RAD: f64 = 0.01;

/// Standard deviation of the ground direction a following wheel meets against the one its leading
/// wheel met a link length before (their paths part in turns and over side slopes), rad.
const TRACK_NOISE_RAD: f64 = 0.03;
/// How far either side of a link length behind the track is read, m.
const TRACK_WINDOW_M: f64 = 0.01;
/// The most points a bogie's track and link history keep (they span two link lengths and one
/// anchor window of travel; the cap bounds them for a rover that dithers or commits every cycle).
const MAX_TRACK_POINTS: usize = 4096;
/// The largest variance of a ground direction, rad² (a quarter turn: nothing is known).
const MAX_GROUND_VARIANCE: f64 = std::f64::consts::FRAC_PI_2 * std::f64::consts::FRAC_PI_2;

/// (front wheel, rear wheel) of each bogie, left then right.
pub(super) const BOGIE_WHEELS: [(usize, usize); 2] = [(1, 3), (2, 4)];

/// Scales a ground-direction covariance down so that neither variance exceeds
/// `MAX_GROUND_VARIANCE` (keeping the correlation); a non-finite one becomes that bound.
fn cap_variance(cov: &mut Matrix2<f64>) {
    if !cov.iter().all(|v| v.is_finite()) {
        *cov = Matrix2::identity() * MAX_GROUND_VARIANCE;
        return;
    }
    let largest = cov[(0, 0)].max(cov[(1, 1)]);
    if largest > MAX_GROUND_VARIANCE {
        *cov *= MAX_GROUND_VARIANCE / largest;
    }
}

/// Where a bogie was along its path and the ground directions under its wheels there.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(super) struct TrackPoint {
    /// [rear, front] wheel's rolling so far, m.
    position: [f64; 2],
    /// [rear, front] world ground elevation, rad.
    elevation: [f64; 2],
    /// [rear, front] their variances, rad².
    variance: [f64; 2],
}

/// One step of a bogie link, for the ground-direction update: the rolling distances of its rear
/// and front wheels and their standard deviations, its rotation `L dbeta` and its standard
/// deviation (m), and its world elevation (rad).
struct LinkStep {
    d_rear: f64,
    d_front: f64,
    rotation: f64,
    elevation: f64,
    sigma_rear: f64,
    sigma_front: f64,
    sigma_rotation: f64,
}

/// A MAP estimate of the ground elevations under a link's (rear, front) wheels.
struct GroundFit {
    ground: Vector2<f64>,
    covariance: Matrix2<f64>,
    /// Prior plus measurement terms of the negative log-posterior at `ground`.
    cost: f64,
}

impl LinkStep {
    /// The constraints' residuals, their Jacobian in the ground elevations, and their noise
    /// covariance at ground elevations `g` (rear, front).
    fn residual(&self, g: &Vector2<f64>) -> (Vector2<f64>, Matrix2<f64>, Matrix2<f64>) {
        let (dr, df) = (self.d_rear, self.d_front);
        let (ar, af) = (g[0] - self.elevation, g[1] - self.elevation);
        let h = Vector2::new(
            df * af.cos() - dr * ar.cos(),
            df * af.sin() - dr * ar.sin() - self.rotation,
        );
        let jac = Matrix2::new(dr * ar.sin(), -df * af.sin(), -dr * ar.cos(), df * af.cos());
        let (sr, sf) = (self.sigma_rear, self.sigma_front);
        let noise = Matrix2::from_diagonal(&Vector2::new(
            (sf * af.cos()).powi(2) + (sr * ar.cos()).powi(2) + ROLLING_FLOOR_M * ROLLING_FLOOR_M,
            self.sigma_rotation.powi(2)
                + (sf * af.sin()).powi(2)
                + (sr * ar.sin()).powi(2)
                + ROLLING_FLOOR_M * ROLLING_FLOOR_M,
        ));
        (h, jac, noise)
    }

    /// Gauss-Newton (the iterated Kalman update) from `start` for the prior `g0`, `p`.
    fn map(&self, start: Vector2<f64>, g0: Vector2<f64>, p: &Matrix2<f64>) -> Option<GroundFit> {
        let p_inv = p.try_inverse()?;
        let mut g = start;
        let mut gain = Matrix2::zeros();
        let mut jac = Matrix2::zeros();
        for _ in 0..GROUND_ITERATIONS {
            let (h, j, noise) = self.residual(&g);
            jac = j;
            let s_inv = (jac * p * jac.transpose() + noise).try_inverse()?;
            gain = p * jac.transpose() * s_inv;
            let next = g0 + gain * (-h - jac * (g0 - g));
            let converged = (next - g).amax() < 1e-10;
            g = next;
            if converged {
                break;
            }
        }
        let (h, _, noise) = self.residual(&g);
        let dg = g - g0;
        let cost = (dg.transpose() * p_inv * dg)[0] + (h.transpose() * noise.try_inverse()? * h)[0];
        let posterior = (Matrix2::identity() - gain * jac) * p;
        let covariance = (posterior + posterior.transpose()) * 0.5;
        (g.iter().all(|x| x.is_finite()) && cost.is_finite()).then_some(GroundFit {
            ground: g,
            covariance,
            cost,
        })
    }
}

/// One step of a bogie as its ground estimate sees it.
pub(super) struct BogieStep {
    /// Rolling distances of its rear and front wheels (encoder + pitch change), m.
    pub d_rear: f64,
    pub d_front: f64,
    /// The link's length, m, and its rotation over the step (front up positive), rad.
    pub link_length: f64,
    pub d_beta: f64,
    /// The link's world elevation (front up positive) and the body's pitch, mid-step, rad.
    pub link_elevation: f64,
    pub pitch_mid: f64,
}

/// The ground under the bogies: per wheel its world elevation, per bogie the joint covariance of
/// its two wheels', the track its wheels leave and the history of its link (the anchor's window).
#[derive(Debug, Clone)]
pub(super) struct Ground {
    /// World elevation of the ground tangent under each wheel (rad), the prior of the kinematics.
    pub(super) elevation: [f64; N_WHEELS],
    /// Per bogie, the covariance of the ground elevations under its (rear, front) wheels, rad².
    pub(super) cov: [Matrix2<f64>; 2],
    /// Per bogie, (travel, link elevation) over the last stretch of travel: the anchor's window.
    link_history: [VecDeque<(f64, f64)>; 2],
    /// Per bogie, the rolling distance travelled so far (committed steps), m.
    bogie_travel: [f64; 2],
    /// Per bogie, this step's (travel, link elevation), taken into the history on commit.
    pending_link: [(f64, f64); 2],
    /// Per bogie, how far its [rear, front] wheels have rolled (signed), m.
    bogie_position: [[f64; 2]; 2],
    /// Per bogie, the track its wheels leave: (position, [rear, front] ground elevation and
    /// variance) at each committed step, back to two link lengths of the rear wheel's rolling
    /// (and at most `MAX_TRACK_POINTS`). The wheel that follows rolls where the leading one rolled
    /// a link length before.
    wheel_track: [VecDeque<TrackPoint>; 2],
    /// Per bogie, this step's track point, taken into the track on commit.
    pending_track: [TrackPoint; 2],
    /// Per bogie, the lowest and highest link elevation in the history.
    link_range: [(f64, f64); 2],
}

impl Ground {
    /// Nothing known yet: level ground, 0.05 rad of uncertainty.
    pub(super) fn new() -> Self {
        Ground {
            elevation: [0.0; N_WHEELS],
            cov: [Matrix2::identity() * (0.05 * 0.05); 2],
            link_history: Default::default(),
            bogie_travel: [0.0; 2],
            pending_link: [(0.0, 0.0); 2],
            bogie_position: [[0.0; 2]; 2],
            wheel_track: Default::default(),
            pending_track: [TrackPoint::default(); 2],
            link_range: [(f64::INFINITY, f64::NEG_INFINITY); 2],
        }
    }

    /// At the first reading: until the kinematics says otherwise, the ground under each bogie is
    /// parallel to its link (both wheels touch it), and under the front and rear wheels to the
    /// body.
    pub(super) fn start(&mut self, r: &Reading) {
        self.elevation = [-r.pitch; N_WHEELS];
        for (side, (front, rear)) in BOGIE_WHEELS.into_iter().enumerate() {
            let link = -(r.pitch + r.bogie[side]);
            self.elevation[front] = link;
            self.elevation[rear] = link;
        }
    }

    /// Takes the step's track points and link samples into the tracks and the anchors' windows
    /// (a committed step).
    pub(super) fn commit(&mut self, link_length: &[f64; 2]) {
        for (side, &length) in link_length.iter().enumerate() {
            let point = self.pending_track[side];
            self.bogie_position[side] = point.position;
            let reach = 2.0 * length;
            let track = &mut self.wheel_track[side];
            // a point where the wheels already were (standing still) adds nothing
            if track.back().is_none_or(|p| p.position != point.position) {
                track.push_back(point);
            }
            while track.len() > MAX_TRACK_POINTS
                || track
                    .front()
                    .is_some_and(|p| (p.position[0] - point.position[0]).abs() > reach)
            {
                track.pop_front();
            }
            let sample = self.pending_link[side];
            self.bogie_travel[side] = sample.0;
            let window = ANCHOR_WINDOW_LINKS * length;
            let hist = &mut self.link_history[side];
            hist.push_back(sample);
            while hist.len() > 2
                && (sample.0 - hist[1].0 >= window || hist.len() > MAX_TRACK_POINTS)
            {
                hist.pop_front();
            }
            self.link_range[side] = hist
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &(_, e)| {
                    (lo.min(e), hi.max(e))
                });
        }
    }

    /// The ground under bogie `side`'s two wheels after step `m`: predicted, measured by the track,
    /// anchored, and measured by the link's constraints. Returns, for its [rear, front] wheels,
    /// whether the constraints measured its ground (its variance at least halved).
    pub(super) fn step(&mut self, s: &OdometrySettings, side: usize, m: &BogieStep) -> [bool; 2] {
        let (front, rear) = BOGIE_WHEELS[side];
        let (dr, df) = (m.d_rear, m.d_front);
        let (ll, d_beta, link_elevation) = (m.link_length, m.d_beta, m.link_elevation);
        let pitch_mid = m.pitch_mid;
        let eps_rot = s.min_link_rotation_rad;
        let min_motion = s.min_contact_motion_m;
        let mut updated = [false; 2];
        let travel = 0.5 * (dr.abs() + df.abs());
        // Predict: the ground direction under each wheel changes as it travels (random walk),
        // relaxing toward the body's direction over `ground_memory_m` of travel.
        let relax = if s.ground_memory_m > 0.0 {
            1.0 - (-travel / s.ground_memory_m).exp()
        } else {
            0.0
        };
        let mut cov = self.cov[side];
        for (j, wheel) in [rear, front].into_iter().enumerate() {
            cov[(j, j)] += s.ground_change_rad2_per_m * travel;
            self.elevation[wheel] += relax * (-pitch_mid - self.elevation[wheel]);
        }
        cap_variance(&mut cov);
        // Track: the following wheel rolls where the leading wheel rolled a link length before;
        // what the leading wheel met there is a measurement of the ground under the follower.
        // (Without it, a link straddling a step edge cannot tell which wheel's direction to
        // keep when it stops turning, and takes the mean of both.)
        // Both wheels roll the same path, so the follower at its own rolling `s` is where the
        // leader was at its rolling `s -+ L` (the link length is their offset where they start,
        // level; features they both cross do not change it).
        let [pr, pf] = self.bogie_position[side];
        let position = [pr + dr, pf + df];
        let (follower, leader, behind) = if dr + df >= 0.0 {
            (0, 1, position[0] - ll)
        } else {
            (1, 0, position[1] + ll)
        };
        // Where the ground changes within the position's uncertainty (at an edge, where the
        // two wheels' rolling differs by the climb), what the leader met is uncertain by that
        // change: the spread over `TRACK_WINDOW_M` either side is added to the variance.
        let (mut n, mut sum, mut var, mut low, mut high) =
            (0.0, 0.0, 0.0, f64::INFINITY, f64::NEG_INFINITY);
        for p in self.wheel_track[side].iter().rev() {
            if (p.position[leader] - behind).abs() <= TRACK_WINDOW_M {
                let e = p.elevation[leader];
                n += 1.0;
                sum += e;
                var += p.variance[leader];
                low = low.min(e);
                high = high.max(e);
            }
        }
        if n > 0.0 {
            let wheel = [rear, front][follower];
            let spread = 0.5 * (high - low);
            let r_track = var / n + TRACK_NOISE_RAD * TRACK_NOISE_RAD + spread * spread;
            let innovation = sum / n - self.elevation[wheel];
            let column = cov.column(follower).into_owned();
            let gain = column / (cov[(follower, follower)] + r_track);
            self.elevation[rear] += gain[0] * innovation;
            self.elevation[front] += gain[1] * innovation;
            cov -= gain * column.transpose();
        }
        // Anchor: a link that has not turned over more than its length of travel has had its
        // rear wheel roll where its front wheel rolled, on one plane with it; the ground under
        // both is then parallel to the link (this is what the kinematics cannot see on flat
        // ground or a uniform slope, where no rotation conditions it).
        // (The history takes this step's sample when the step is committed: `commit`.)
        let total = self.bogie_travel[side] + travel;
        self.pending_link[side] = (total, link_elevation);
        let hist = &self.link_history[side];
        let spans = hist
            .front()
            .is_some_and(|&(t0, _)| total - t0 >= ANCHOR_WINDOW_LINKS * ll);
        let (lo, hi) = self.link_range[side];
        let (lo, hi) = (lo.min(link_elevation), hi.max(link_elevation));
        if spans && hi - lo < ANCHOR_ROTATION_RAD {
            for wheel in [rear, front] {
                self.elevation[wheel] = link_elevation;
            }
            let v = ANCHOR_ROTATION_RAD * ANCHOR_ROTATION_RAD;
            cov = Matrix2::new(v, ANCHOR_CORRELATION * v, ANCHOR_CORRELATION * v, v);
        }
        // Measure: the rigid link's two constraints on the ground directions a = g - link
        // elevation under its rear and front wheels,
        //   d_f cos(a_f) - d_r cos(a_r) = 0        (the link keeps its length)
        //   d_f sin(a_f) - d_r sin(a_r) = L dbeta  (it turns by the measured rotation),
        // fused with the prior of both directions jointly (a MAP estimate by Gauss-Newton).
        // Where the link barely turns, these fix only the difference of the two directions
        // (the translation's own direction is not observable), and the joint update leaves the
        // common direction to the prior and the anchor: solving them for each wheel instead
        // turned rotation noise into directions parallel to the link, a bias wherever a link
        // straddles a step.
        let g0 = Vector2::new(self.elevation[rear], self.elevation[front]);
        let kk = ll * d_beta;
        if dr.abs() >= min_motion && df.abs() >= min_motion {
            let sd = |x: f64| s.rolling_noise * x.abs() + ROLLING_FLOOR_M;
            let link = LinkStep {
                d_rear: dr,
                d_front: df,
                rotation: kk,
                elevation: link_elevation,
                sigma_rear: sd(dr),
                sigma_front: sd(df),
                sigma_rotation: ll * s.link_rotation_noise_rad,
            };
            // Where the link turns measurably and the prior cannot explain it (a wheel meeting
            // an edge turns its direction by tens of degrees within a step, which a random
            // walk does not foresee), the prior of this step is widened once, to a normalised
            // innovation of 2 (within `MAX_GROUND_VARIANCE`); a step whose fit is then refused
            // keeps the prior as it was.
            let mut cov_step = cov;
            if kk.abs() > 3.0 * link.sigma_rotation {
                let (h0, j0, n0) = link.residual(&g0);
                if let Some(s_inv) = (j0 * cov * j0.transpose() + n0).try_inverse() {
                    let d2 = (h0.transpose() * s_inv * h0)[0];
                    if d2 > INNOVATION_GATE && d2.is_finite() {
                        cov_step *= d2 / 2.0;
                        cap_variance(&mut cov_step);
                    }
                }
            }
            // Gauss-Newton from the prior, and from the exact kinematic solution where the link
            // turned enough to give one: the constraints are far from linear in the directions,
            // and from the prior alone the iteration can stop in a local minimum beside a face.
            let mut best = link.map(g0, g0, &cov_step);
            let (bm, solved) = bogie_motion(dr, df, ll, d_beta, ll * eps_rot, 0.0);
            if let (true, Some(a_r), Some(a_f)) = (
                solved,
                bm.direction_rear(min_motion),
                bm.direction_front(min_motion),
            ) {
                let exact = Vector2::new(a_r + link_elevation, a_f + link_elevation);
                if let Some(other) = link.map(exact, g0, &cov_step) {
                    if best.as_ref().is_none_or(|b| other.cost < b.cost) {
                        best = Some(other);
                    }
                }
            }
            let steepest = s.max_contact_angle_rad;
            if let Some(fit) = best.filter(|f| {
                (f.ground[0] - link_elevation).abs() <= steepest
                    && (f.ground[1] - link_elevation).abs() <= steepest
            }) {
                for (j, wheel) in [rear, front].into_iter().enumerate() {
                    updated[j] = fit.covariance[(j, j)] < 0.5 * cov[(j, j)];
                    self.elevation[wheel] = fit.ground[j];
                }
                cov = fit.covariance;
                cap_variance(&mut cov);
            }
            // else: no rigid motion of the link fits these readings (a wheel slipping)
        }
        self.cov[side] = cov;
        self.pending_track[side] = TrackPoint {
            position,
            elevation: [self.elevation[rear], self.elevation[front]],
            variance: [cov[(0, 0)], cov[(1, 1)]],
        };
        updated
    }
}
