//! The two odometries of the paper's Sect. 3, integrated cycle by cycle.
//!
//! **3D-Odometry** (Lamon & Siegwart, ICRA 2003): each bogie's kinematics ([`super::bogie`]) gives
//! the motion of its link midpoint in the bogie's plane from its two wheels' rolling distances and
//! the rotation of its link (bogie angle + pitch). The two midpoints give the displacement of the
//! rover centre O, `[x, y, z]`, and the change of heading; roll and pitch come from the
//! inclinometer. The wheel-centre motions also give every wheel's ground contact angle.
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
//!
//! Slip check by redundancy: where the bogies' forward motion exceeds `bogie_slip_ratio` times the
//! front and rear wheels' (a stall with the bogie wheels spinning), the step's motion is scaled
//! to the front and rear wheels' and its heading change taken from the steered wheels.
//!
//! The heading change about the body's z axis becomes the Euler (z-y-x) heading change with the
//! pitch change: `dpsi = (r + dtheta sin(phi)) / (cos(theta) cos(phi))`.
//!
//! **Standard method**: planar odometry in the plane the inclinometer gives: the mean rolling
//! distance of the bogie wheels along the body x axis, the heading change from the left/right
//! difference, projected into the world with the measured roll and pitch.
//!
//! Rolling distance of a wheel: `R * (d_encoder + d_pitch)`: the wheel carriers stay parallel to
//! the body, so a wheel turns in the world by its encoder angle plus the body's pitch change. The
//! standard method uses the encoders alone, as a planar odometry does.

use super::bogie::bogie_motion;
use super::fork::front_wheel_centre;
use super::OdometryError;
use crate::geometry::{quat_from_euler_zyx, wrap_angle};
use crate::rover::{RoverGeometry, N_WHEELS};
use crate::Pose;
use nalgebra::{Isometry3, Matrix2, Matrix3, Translation3, Vector2, Vector3};

/// Which odometry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// The paper's 3D-Odometry (bogie kinematics).
    ThreeD,
    /// Planar odometry projected with the inclinometer's attitude.
    Standard,
}

impl Method {
    /// Parses `"3d" | "standard"`.
    pub fn parse(name: &str) -> Result<Self, OdometryError> {
        match name {
            "3d" => Ok(Method::ThreeD),
            "standard" => Ok(Method::Standard),
            other => Err(OdometryError::InvalidSetting {
                name: "method".into(),
                expected: "'3d' or 'standard'".into(),
                got: format!("'{other}'"),
            }),
        }
    }
}

/// Settings of the odometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometrySettings {
    /// The method.
    pub method: Method,
    /// Link rotation below which a bogie is treated as not turning (regularisation), rad.
    pub min_link_rotation_rad: f64,
    /// Wheel-centre motion below which a contact angle is not updated, m.
    pub min_contact_motion_m: f64,
    /// Rolling distance after which a kinematic step is committed, m. Between commits the pose is
    /// the last committed one plus the step so far; committing over a few millimetres rather than
    /// every cycle keeps angle-sensor noise and quantisation small against the motion.
    pub min_step_m: f64,
    /// How fast the ground direction under a wheel may change with travel (the variance growth of
    /// its random walk), rad²/m.
    pub ground_change_rad2_per_m: f64,
    /// Standard deviation of a wheel's rolling distance as a fraction of it (slip, radius changes).
    pub rolling_noise: f64,
    /// Largest ground direction relative to a bogie link that a kinematic solution may report
    /// (steeper solutions are taken as slip and ignored), rad.
    pub max_contact_angle_rad: f64,
    /// Travel over which the ground direction under a wheel relaxes toward the body's (the
    /// standard method's assumption that the rover moves along its own x axis), m; 0 turns it off.
    /// Kinematic measurements at edges are strong and override it; on smooth ground it keeps the
    /// angle sensors' noise from accumulating into height.
    pub ground_memory_m: f64,
    /// Standard deviation of a bogie link's measured rotation over one step (bogie angle sensor and
    /// inclinometer noise, both ends of the step), rad. A rotation within a few of these is noise:
    /// the kinematic direction it implies is weighted accordingly (on smooth ground that direction
    /// comes from the wheels' tiny rolling differences divided by the rotation, and quantised
    /// encoders with noisy angles would otherwise drive the height).
    pub link_rotation_noise_rad: f64,
    /// Heading change from the steered front and rear wheels instead of the bogies' difference.
    pub heading_from_steering: bool,
    /// Slip check by redundancy: where the bogies' forward motion exceeds this many times the
    /// front and rear wheels' (plus half a millimetre), the bogie wheels are taken as spinning
    /// (a driven wheel that slips over-counts): the step's motion is scaled to the front and rear
    /// wheels' and its heading change taken from the steered wheels. 0 turns it off; otherwise > 1.
    pub bogie_slip_ratio: f64,
}

impl Default for OdometrySettings {
    fn default() -> Self {
        OdometrySettings {
            method: Method::ThreeD,
            min_link_rotation_rad: 2e-4,
            min_contact_motion_m: 2e-4,
            min_step_m: 8e-3,
            ground_change_rad2_per_m: 3.0,
            rolling_noise: 0.03,
            max_contact_angle_rad: 0.9,
            ground_memory_m: 0.0,
            link_rotation_noise_rad: 1.7e-3,
            heading_from_steering: false,
            bogie_slip_ratio: 1.3,
        }
    }
}

impl OdometrySettings {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), OdometryError> {
        for (name, v) in [
            ("min_link_rotation_rad", self.min_link_rotation_rad),
            ("min_contact_motion_m", self.min_contact_motion_m),
            ("min_step_m", self.min_step_m),
            ("ground_change_rad2_per_m", self.ground_change_rad2_per_m),
            ("rolling_noise", self.rolling_noise),
            ("max_contact_angle_rad", self.max_contact_angle_rad),
        ] {
            if !(v.is_finite() && v >= 0.0) || (v == 0.0 && name != "min_step_m") {
                return Err(OdometryError::InvalidSetting {
                    name: name.into(),
                    expected: "a finite value > 0 (min_step_m: >= 0)".into(),
                    got: v.to_string(),
                });
            }
        }
        if !(self.link_rotation_noise_rad.is_finite() && self.link_rotation_noise_rad >= 0.0) {
            return Err(OdometryError::InvalidSetting {
                name: "link_rotation_noise_rad".into(),
                expected: "a finite value >= 0".into(),
                got: self.link_rotation_noise_rad.to_string(),
            });
        }
        if !(self.ground_memory_m.is_finite() && self.ground_memory_m >= 0.0) {
            return Err(OdometryError::InvalidSetting {
                name: "ground_memory_m".into(),
                expected: "a finite value >= 0 (0: off)".into(),
                got: self.ground_memory_m.to_string(),
            });
        }
        let ratio = self.bogie_slip_ratio;
        if !(ratio.is_finite() && (ratio == 0.0 || ratio > 1.0)) {
            return Err(OdometryError::InvalidSetting {
                name: "bogie_slip_ratio".into(),
                expected: "0 (off) or a finite value > 1".into(),
                got: ratio.to_string(),
            });
        }
        Ok(())
    }
}

/// One cycle of readings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// Time, s.
    pub t: f64,
    /// Encoder angles, rad, [`crate::rover::WHEEL_NAMES`] order.
    pub wheel_angle: [f64; N_WHEELS],
    /// Bogie angles [left, right], rad (rotation of the beam about body +y).
    pub bogie: [f64; 2],
    /// Fork angle (upper link about body +y), rad.
    pub fork: f64,
    /// Steering angles [front, rear], rad (positive turns the wheel to the left).
    pub steering: [f64; 2],
    /// Inclinometer roll, rad.
    pub roll: f64,
    /// Inclinometer pitch, rad.
    pub pitch: f64,
}

impl Reading {
    fn is_finite(&self) -> bool {
        self.wheel_angle
            .iter()
            .chain(&self.bogie)
            .chain(&self.steering)
            .chain([&self.t, &self.fork, &self.roll, &self.pitch])
            .all(|v| v.is_finite())
    }
}

/// The outcome of one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// The pose `world_from_body` after the cycle.
    pub pose: Pose,
    /// Displacement of O over the cycle, world frame, m.
    pub displacement: Vector3<f64>,
    /// Heading change over the cycle, rad.
    pub yaw_change: f64,
    /// Ground contact angle of each wheel: the elevation of the ground tangent under it relative to
    /// the body x axis in the body x-z plane, rad (positive: the ground rises ahead). Held from the
    /// last cycle in which the wheel moved measurably.
    pub contact_angle: [f64; N_WHEELS],
    /// Whether each contact angle was updated this cycle.
    pub contact_updated: [bool; N_WHEELS],
}

/// Odometry state: the last reading and pose.
#[derive(Debug, Clone)]
pub struct Odometry {
    geometry: RoverGeometry,
    settings: OdometrySettings,
    /// The last committed reading (the key) and the pose there.
    last: Option<Reading>,
    last_t: Option<f64>,
    key_pose: Pose,
    yaw: f64,
    /// The pose reported at the last reading (committed or not).
    output: Pose,
    output_yaw: f64,
    contact_angle: [f64; N_WHEELS],
    /// World elevation of the ground tangent under each wheel (rad), the prior of the kinematics.
    ground_elevation: [f64; N_WHEELS],
    /// Per bogie, the covariance of the ground elevations under its (rear, front) wheels, rad².
    ground_cov: [Matrix2<f64>; 2],
    /// Per bogie, (travel, link elevation) over the last stretch of travel: the anchor's window.
    link_history: [std::collections::VecDeque<(f64, f64)>; 2],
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
    wheel_track: [std::collections::VecDeque<TrackPoint>; 2],
    /// Per bogie, this step's track point, taken into the track on commit.
    pending_track: [TrackPoint; 2],
    /// Per bogie, the lowest and highest link elevation in the history.
    link_range: [(f64, f64); 2],
    cycles: usize,
    // Derived geometry.
    link_length: [f64; 2],
    mid_from_o: [Vector3<f64>; 2],
    track: f64,
}

/// Floor of a rolling distance's standard deviation, m.
const ROLLING_FLOOR_M: f64 = 1e-5;
/// The slip check's allowance on top of `bogie_slip_ratio`, m per step.
const BOGIE_EXCESS_FLOOR_M: f64 = 5e-4;
/// Gauss-Newton iterations of the ground-direction update (it converges in two or three).
const GROUND_ITERATIONS: usize = 8;
/// Normalised innovation (chi-square, 2 degrees of freedom, 99 %) above which a turning link's
/// prior is widened.
const INNOVATION_GATE: f64 = 9.21;
/// Correlation of the two wheels' ground directions after an anchor (both set to the link's).
const ANCHOR_CORRELATION: f64 = 0.9;

/// The anchor's window, in link lengths of travel, and the largest link rotation within it.
const ANCHOR_WINDOW_LINKS: f64 = 1.05;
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

/// `x`, or `floor` with the sign of `x` where `|x| < floor`.
fn away_from_zero(x: f64, floor: f64) -> f64 {
    if x.abs() < floor {
        floor.copysign(x)
    } else {
        x
    }
}

/// Where a bogie was along its path and the ground directions under its wheels there.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct TrackPoint {
    /// [rear, front] wheel's rolling so far, m.
    position: [f64; 2],
    /// [rear, front] world ground elevation, rad.
    elevation: [f64; 2],
    /// [rear, front] their variances, rad².
    variance: [f64; 2],
}

/// (front wheel, rear wheel) of each bogie, left then right.
const BOGIE_WHEELS: [(usize, usize); 2] = [(1, 3), (2, 4)];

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

fn rotation(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    quat_from_euler_zyx(roll, pitch, yaw)
        .to_rotation_matrix()
        .into_inner()
}

impl Odometry {
    /// A new odometry whose first reading will be taken at `initial_pose` (x, y, z and heading are
    /// used; roll and pitch always come from the inclinometer).
    pub fn new(
        geometry: RoverGeometry,
        settings: OdometrySettings,
        initial_pose: Pose,
    ) -> Result<Self, OdometryError> {
        geometry.validate()?;
        settings.validate()?;
        let w = &geometry.wheel_positions;
        // Bogie wheels: 1 front_left, 3 rear_left, 2 front_right, 4 rear_right.
        let link_length = [(w[1] - w[3]).norm(), (w[2] - w[4]).norm()];
        let mid_from_o = [(w[1] + w[3]) * 0.5, (w[2] + w[4]) * 0.5];
        let track = geometry.track_m();
        let yaw = crate::geometry::euler_zyx_from_quat(&initial_pose.rotation).z;
        Ok(Odometry {
            geometry,
            settings,
            last: None,
            last_t: None,
            key_pose: initial_pose,
            yaw,
            output: initial_pose,
            output_yaw: yaw,
            contact_angle: [0.0; N_WHEELS],
            ground_elevation: [0.0; N_WHEELS],
            ground_cov: [Matrix2::identity() * (0.05 * 0.05); 2],
            link_history: Default::default(),
            bogie_travel: [0.0; 2],
            pending_link: [(0.0, 0.0); 2],
            bogie_position: [[0.0; 2]; 2],
            wheel_track: Default::default(),
            pending_track: [TrackPoint::default(); 2],
            link_range: [(f64::INFINITY, f64::NEG_INFINITY); 2],
            cycles: 0,
            link_length,
            mid_from_o,
            track,
        })
    }

    /// The current pose `world_from_body` (at the last reading).
    pub fn pose(&self) -> Pose {
        self.output
    }

    /// The current contact angles, rad.
    pub fn contact_angles(&self) -> [f64; N_WHEELS] {
        self.contact_angle
    }

    /// Takes one cycle of readings.
    pub fn update(&mut self, r: &Reading) -> Result<Step, OdometryError> {
        if !r.is_finite() {
            return Err(OdometryError::NonFinite {
                what: "reading".into(),
                index: self.cycles,
            });
        }
        let Some(prev) = self.last else {
            // The first reading fixes the attitude and the encoder origins.
            self.key_pose = Isometry3::from_parts(
                self.key_pose.translation,
                quat_from_euler_zyx(r.roll, r.pitch, self.yaw),
            );
            self.output = self.key_pose;
            self.output_yaw = self.yaw;
            // Until the kinematics says otherwise, the ground under each bogie is parallel to its
            // link (both wheels touch it), and under the front and rear wheels to the body.
            self.ground_elevation = [-r.pitch; N_WHEELS];
            for (side, (front, rear)) in BOGIE_WHEELS.into_iter().enumerate() {
                let link = -(r.pitch + r.bogie[side]);
                self.ground_elevation[front] = link;
                self.ground_elevation[rear] = link;
            }
            self.last = Some(*r);
            self.last_t = Some(r.t);
            self.cycles += 1;
            return Ok(Step {
                pose: self.key_pose,
                displacement: Vector3::zeros(),
                yaw_change: 0.0,
                contact_angle: self.contact_angle,
                contact_updated: [false; N_WHEELS],
            });
        };
        if let Some(last_t) = self.last_t {
            if r.t <= last_t {
                return Err(OdometryError::NotIncreasing {
                    index: self.cycles,
                    t: r.t,
                    previous: last_t,
                });
            }
        }
        self.last_t = Some(r.t);
        // The step from the last committed reading (the key) to this one.
        let key = prev;
        let saved_contacts = self.contact_angle;
        let saved_ground = (self.ground_elevation, self.ground_cov);
        let (body_disp, yaw_change, updated) = match self.settings.method {
            Method::ThreeD => self.three_d(&key, r),
            Method::Standard => self.standard(&key, r),
        };
        let (roll_m, pitch_m) = (0.5 * (key.roll + r.roll), 0.5 * (key.pitch + r.pitch));
        // Body yaw rate r to Euler (z-y-x) yaw rate: r = psi' cos(theta) cos(phi) - theta' sin(phi).
        // On a side slope a pitch change alone turns the body about its own z axis: crossing a
        // 20° side slope while pitching up by 23° is 8° of body yaw that is no heading change.
        let d_pitch = r.pitch - key.pitch;
        let yaw_new = self.yaw
            + (yaw_change + d_pitch * roll_m.sin())
                / away_from_zero(pitch_m.cos() * roll_m.cos(), 1e-3);
        let r_key = rotation(key.roll, key.pitch, self.yaw);
        let r_new = rotation(r.roll, r.pitch, yaw_new);
        let r_mid = rotation(roll_m, pitch_m, 0.5 * (self.yaw + yaw_new));
        let displacement = match self.settings.method {
            // body_disp: the mean link-midpoint motion; O moves by it minus the rotation of its lever.
            Method::ThreeD => {
                let lever = (self.mid_from_o[0] + self.mid_from_o[1]) * 0.5;
                r_mid * body_disp - (r_new - r_key) * lever
            }
            Method::Standard => r_mid * body_disp,
        };
        let t = self.key_pose.translation.vector + displacement;
        let pose = Isometry3::from_parts(
            Translation3::from(t),
            quat_from_euler_zyx(r.roll, r.pitch, wrap_angle(yaw_new)),
        );
        let travel = self.travel(&key, r);
        let commit = travel >= self.settings.min_step_m;
        self.cycles += 1;
        let previous_output = self.output.translation.vector;
        let previous_yaw = self.output_yaw;
        self.output = pose;
        self.output_yaw = yaw_new;
        if commit {
            self.key_pose = pose;
            self.yaw = wrap_angle(yaw_new);
            self.last = Some(*r);
            if self.settings.method == Method::ThreeD {
                for side in 0..2 {
                    let point = self.pending_track[side];
                    self.bogie_position[side] = point.position;
                    let reach = 2.0 * self.link_length[side];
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
                    let window = ANCHOR_WINDOW_LINKS * self.link_length[side];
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
        } else {
            self.contact_angle = saved_contacts;
            (self.ground_elevation, self.ground_cov) = saved_ground;
        }
        Ok(Step {
            pose,
            displacement: t - previous_output,
            yaw_change: yaw_new - previous_yaw,
            contact_angle: self.contact_angle,
            contact_updated: if commit { updated } else { [false; N_WHEELS] },
        })
    }

    /// The largest rolling distance of the bogie wheels since `key`, m.
    fn travel(&self, key: &Reading, r: &Reading) -> f64 {
        [1usize, 2, 3, 4]
            .iter()
            .map(|&i| {
                (self.geometry.wheel_radius_m * (r.wheel_angle[i] - key.wheel_angle[i])).abs()
            })
            .fold(0.0, f64::max)
    }

    /// Rolling distances of the wheels over the cycle, m (encoder + pitch change for 3D-Odometry).
    fn rolling(&self, prev: &Reading, r: &Reading, with_pitch: bool) -> [f64; N_WHEELS] {
        let dp = if with_pitch {
            r.pitch - prev.pitch
        } else {
            0.0
        };
        let mut d = [0.0; N_WHEELS];
        for (i, di) in d.iter_mut().enumerate() {
            *di = self.geometry.wheel_radius_m * (r.wheel_angle[i] - prev.wheel_angle[i] + dp);
        }
        d
    }

    fn standard(&self, prev: &Reading, r: &Reading) -> (Vector3<f64>, f64, [bool; N_WHEELS]) {
        let d = self.rolling(prev, r, false);
        let left = 0.5 * (d[1] + d[3]);
        let right = 0.5 * (d[2] + d[4]);
        let forward = 0.5 * (left + right);
        (
            Vector3::new(forward, 0.0, 0.0),
            (right - left) / self.track,
            [false; N_WHEELS],
        )
    }

    fn three_d(&mut self, prev: &Reading, r: &Reading) -> (Vector3<f64>, f64, [bool; N_WHEELS]) {
        let d = self.rolling(prev, r, true);
        let g = &self.geometry;
        let eps_rot = self.settings.min_link_rotation_rad;
        let min_motion = self.settings.min_contact_motion_m;
        let d_pitch = r.pitch - prev.pitch;
        let pitch_mid = 0.5 * (r.pitch + prev.pitch);
        let mut mids = [Vector3::zeros(); 2];
        let mut updated = [false; N_WHEELS];
        // (front wheel index, rear wheel index) per bogie, left then right.
        for (side, (front, rear)) in BOGIE_WHEELS.into_iter().enumerate() {
            let q_mid = 0.5 * (prev.bogie[side] + r.bogie[side]);
            // The link turns (front up positive) by minus the rotation about +y of beam and body.
            let d_beta = -((r.bogie[side] - prev.bogie[side]) + d_pitch);
            let ll = self.link_length[side];
            // The link's elevation in the world (front up positive).
            let link_elevation = -(pitch_mid + q_mid);
            let travel = 0.5 * (d[rear].abs() + d[front].abs());
            // Predict: the ground direction under each wheel changes as it travels (random walk),
            // relaxing toward the body's direction over `ground_memory_m` of travel.
            let relax = if self.settings.ground_memory_m > 0.0 {
                1.0 - (-travel / self.settings.ground_memory_m).exp()
            } else {
                0.0
            };
            let mut cov = self.ground_cov[side];
            for (j, wheel) in [rear, front].into_iter().enumerate() {
                cov[(j, j)] += self.settings.ground_change_rad2_per_m * travel;
                self.ground_elevation[wheel] += relax * (-pitch_mid - self.ground_elevation[wheel]);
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
            let position = [pr + d[rear], pf + d[front]];
            let (follower, leader, behind) = if d[rear] + d[front] >= 0.0 {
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
                let innovation = sum / n - self.ground_elevation[wheel];
                let column = cov.column(follower).into_owned();
                let gain = column / (cov[(follower, follower)] + r_track);
                self.ground_elevation[rear] += gain[0] * innovation;
                self.ground_elevation[front] += gain[1] * innovation;
                cov -= gain * column.transpose();
            }
            // Anchor: a link that has not turned over more than its length of travel has had its
            // rear wheel roll where its front wheel rolled, on one plane with it; the ground under
            // both is then parallel to the link (this is what the kinematics cannot see on flat
            // ground or a uniform slope, where no rotation conditions it).
            // (The history takes this step's sample when the step is committed: `update`.)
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
                    self.ground_elevation[wheel] = link_elevation;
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
            let g0 = Vector2::new(self.ground_elevation[rear], self.ground_elevation[front]);
            let (dr, df) = (d[rear], d[front]);
            let kk = ll * d_beta;
            if dr.abs() >= min_motion && df.abs() >= min_motion {
                let sd = |x: f64| self.settings.rolling_noise * x.abs() + ROLLING_FLOOR_M;
                let link = LinkStep {
                    d_rear: dr,
                    d_front: df,
                    rotation: kk,
                    elevation: link_elevation,
                    sigma_rear: sd(dr),
                    sigma_front: sd(df),
                    sigma_rotation: ll * self.settings.link_rotation_noise_rad,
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
                let (m, solved) = bogie_motion(dr, df, ll, d_beta, ll * eps_rot, 0.0);
                if let (true, Some(a_r), Some(a_f)) = (
                    solved,
                    m.direction_rear(min_motion),
                    m.direction_front(min_motion),
                ) {
                    let exact = Vector2::new(a_r + link_elevation, a_f + link_elevation);
                    if let Some(other) = link.map(exact, g0, &cov_step) {
                        if best.as_ref().is_none_or(|b| other.cost < b.cost) {
                            best = Some(other);
                        }
                    }
                }
                let steepest = self.settings.max_contact_angle_rad;
                if let Some(fit) = best.filter(|f| {
                    (f.ground[0] - link_elevation).abs() <= steepest
                        && (f.ground[1] - link_elevation).abs() <= steepest
                }) {
                    for (j, wheel) in [rear, front].into_iter().enumerate() {
                        updated[wheel] = fit.covariance[(j, j)] < 0.5 * cov[(j, j)];
                        self.ground_elevation[wheel] = fit.ground[j];
                    }
                    cov = fit.covariance;
                    cap_variance(&mut cov);
                }
                // else: no rigid motion of the link fits these readings (a wheel slipping)
            }
            self.ground_cov[side] = cov;
            self.pending_track[side] = TrackPoint {
                position,
                elevation: [self.ground_elevation[rear], self.ground_elevation[front]],
                variance: [cov[(0, 0)], cov[(1, 1)]],
            };
            // The motion: each wheel centre along its estimated ground direction, made rigid (the
            // two across-link components differ by exactly the measured rotation).
            let (a_rear, a_front) = (
                self.ground_elevation[rear] - link_elevation,
                self.ground_elevation[front] - link_elevation,
            );
            let s_rear = d[rear] * a_rear.sin();
            let s_front = d[front] * a_front.sin();
            // Each wheel's across motion with the measured rotation gives the midpoint's; the better
            // known wheel weighs more (a wheel meeting an edge or dropping off one is the uncertain
            // one, and the link turns about the other). Equal weights had the midpoint follow the
            // uncertain wheel's lagging direction: 17 against the standard method's 14 mm of z RMS
            // over the 5 cm block.
            let var_r = (d[rear] * a_rear.cos()).powi(2) * cov[(0, 0)] + ROLLING_FLOOR_M.powi(2);
            let var_f = (d[front] * a_front.cos()).powi(2) * cov[(1, 1)] + ROLLING_FLOOR_M.powi(2);
            let mid = ((s_rear + 0.5 * kk) / var_r + (s_front - 0.5 * kk) / var_f)
                / (1.0 / var_r + 1.0 / var_f);
            let (sr, sf) = (mid - 0.5 * kk, mid + 0.5 * kk);
            let c2 = 0.5 * ((d[rear] * d[rear] - sr * sr) + (d[front] * d[front] - sf * sf));
            let sign = if d[rear] + d[front] < 0.0 { -1.0 } else { 1.0 };
            let along = sign * c2.max(0.0).sqrt();
            // Link direction and its upward normal in the body x-z plane (beam turned by q about +y).
            let u = Vector3::new(q_mid.cos(), 0.0, -q_mid.sin());
            let n = Vector3::new(q_mid.sin(), 0.0, q_mid.cos());
            mids[side] = u * along + n * mid;
            for wheel in [rear, front] {
                // Contact angle relative to the body: ground elevation minus the body's (-pitch).
                self.contact_angle[wheel] = self.ground_elevation[wheel] + pitch_mid;
            }
        }
        // Heading change: by default from the two bogies; optionally from the steered wheels, whose
        // lateral motions differ by the turn times the wheelbase (they skid less than the bogie
        // wheels in a turn, but their own lateral slip in rough terrain is not modelled).
        let (sf, sr) = (
            0.5 * (prev.steering[0] + r.steering[0]),
            0.5 * (prev.steering[1] + r.steering[1]),
        );
        let wheelbase = g.wheel_positions[0].x - g.wheel_positions[5].x;
        let mut mean = (mids[0] + mids[1]) * 0.5;
        // Redundancy check: the front and rear wheels' forward rolling against the bogies'. A
        // driven wheel that slips over-counts; four bogie wheels spinning while the front and rear
        // wheels hold (a stall on a slope) would otherwise be read as motion and as a turn.
        let v_fr = 0.5 * (d[0] * sf.cos() + d[5] * sr.cos());
        let ratio = self.settings.bogie_slip_ratio;
        let bogies_slip = ratio > 0.0
            && mean.x.abs() > ratio * v_fr.abs() + BOGIE_EXCESS_FLOOR_M
            && mean.x * v_fr >= 0.0;
        if bogies_slip {
            mean *= v_fr.abs() / mean.x.abs();
        }
        let yaw_change = if self.settings.heading_from_steering || bogies_slip {
            (d[0] * sf.sin() - d[5] * sr.sin()) / wheelbase
        } else {
            // The difference of the two bogies along body x; their link midpoints lie at the wheels' y.
            (mids[1].x - mids[0].x) / (self.mid_from_o[0].y - self.mid_from_o[1].y)
        };
        // The front and rear wheels' motion in the body frame: O's motion, the body's rotation, and
        // (front) the fork's articulation.
        let rot =
            nalgebra::UnitQuaternion::from_euler_angles(r.roll - prev.roll, d_pitch, yaw_change)
                .to_rotation_matrix()
                .into_inner();
        let lever = (self.mid_from_o[0] + self.mid_from_o[1]) * 0.5;
        let o_motion = mean - (rot - Matrix3::identity()) * lever;
        let w_front_prev = front_wheel_centre(&g.fork, &g.wheel_positions[0], prev.fork);
        let w_front_new = front_wheel_centre(&g.fork, &g.wheel_positions[0], r.fork);
        if let (Some(a), Some(b)) = (w_front_prev, w_front_new) {
            let motion = o_motion + rot * b - a;
            if let Some(angle) = motion_elevation(&motion, min_motion) {
                self.contact_angle[0] = angle;
                updated[0] = true;
            }
        }
        let w_rear = g.wheel_positions[5];
        let motion = o_motion + (rot - Matrix3::identity()) * w_rear;
        if let Some(angle) = motion_elevation(&motion, min_motion) {
            self.contact_angle[5] = angle;
            updated[5] = true;
        }
        (mean, yaw_change, updated)
    }
}

/// Elevation of a body-frame motion in the x-z plane as a ground tangent, rad.
fn motion_elevation(m: &Vector3<f64>, min_motion: f64) -> Option<f64> {
    if m.x.hypot(m.z) < min_motion {
        return None;
    }
    let (x, z) = if m.x < 0.0 { (-m.x, -m.z) } else { (m.x, m.z) };
    Some(z.atan2(x))
}

/// Runs the odometry over a whole sequence of readings; one [`Step`] per reading.
pub fn run(
    geometry: &RoverGeometry,
    settings: OdometrySettings,
    initial_pose: Pose,
    readings: &[Reading],
) -> Result<Vec<Step>, OdometryError> {
    let mut odo = Odometry::new(geometry.clone(), settings, initial_pose)?;
    readings.iter().map(|r| odo.update(r)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rover::tests::shrimp;

    fn reading(t: f64, wheel: f64, bogie: [f64; 2], pitch: f64) -> Reading {
        Reading {
            t,
            wheel_angle: [wheel; 6],
            bogie,
            fork: 0.0,
            steering: [0.0; 2],
            roll: 0.0,
            pitch,
        }
    }

    /// Exact readings of both bogies rolling over a step `h` high at `x_edge` (level body, front and
    /// rear wheels rolling what the link midpoint travels), and the midpoint's (x, z) truth.
    fn over_a_step(
        g: &RoverGeometry,
        h: f64,
        x_edge: f64,
        length: f64,
    ) -> (Vec<Reading>, Vec<(f64, f64)>) {
        let r = g.wheel_radius_m;
        let ll = (g.wheel_positions[1] - g.wheel_positions[3]).norm();
        let c = (r * r - (r - h) * (r - h)).sqrt();
        let z = |x: f64| {
            if x <= x_edge - c {
                r
            } else if x < x_edge {
                h + (r * r - (x_edge - x) * (x_edge - x)).sqrt()
            } else {
                r + h
            }
        };
        let rear_of = |xf: f64| {
            let zf = z(xf);
            let (mut lo, mut hi) = (xf - ll, xf);
            for _ in 0..80 {
                let m = 0.5 * (lo + hi);
                let dist = ((xf - m).powi(2) + (zf - z(m)).powi(2)).sqrt();
                if dist > ll {
                    lo = m;
                } else {
                    hi = m;
                }
            }
            0.5 * (lo + hi)
        };
        let (mut readings, mut truth) = (Vec::new(), Vec::new());
        let (mut sf, mut sr, mut sm) = (0.0, 0.0, 0.0);
        let mut last: Option<(f64, f64, f64, f64)> = None;
        let n = (length / 1e-3) as usize;
        for k in 0..n {
            let xf = ll * 0.5 + k as f64 * 1e-3;
            let xr = rear_of(xf);
            let (zf, zr) = (z(xf), z(xr));
            let (xm, zm) = (0.5 * (xf + xr), 0.5 * (zf + zr));
            if let Some((pxf, pxr, pxm, pzm)) = last {
                sf += (xf - pxf).hypot(zf - z(pxf));
                sr += (xr - pxr).hypot(zr - z(pxr));
                sm += (xm - pxm).hypot(zm - pzm);
            }
            last = Some((xf, xr, xm, zm));
            let q = -(zf - zr).atan2(xf - xr);
            let mut reading = reading(k as f64 * 0.02, sm / r, [q; 2], 0.0);
            reading.wheel_angle = [sm / r, sf / r, sf / r, sr / r, sr / r, sm / r];
            readings.push(reading);
            truth.push((xm, zm));
        }
        (readings, truth)
    }

    #[test]
    fn a_bogie_climbing_a_step_tracks_its_midpoint_and_keeps_the_lower_wheels_direction() {
        // Both bogies over steps of 1-2 cm (wheel radius 5.8 cm; higher steps meet the wheel
        // steeper than `max_contact_angle_rad`): the front wheels climb while the rear wheels roll
        // on; the link then straddles the edge without turning until the rear wheels climb. Its
        // midpoint rises by h/2 and then by h/2 again. The joint update must keep the rear wheels'
        // direction (flat) when the link stops turning, rather than the mean of the climbing and
        // the flat wheel's; the standard method sees a level body and stays at 0 (an error of h).
        // Measured: straddling 2-4 % of h/2 high; at the end 10-19 % of h high (the random-walk
        // prior lags the rear wheels' climb, whose direction falls 45° over 5 cm).
        let g = shrimp();
        for h in [0.01, 0.015, 0.02] {
            let (readings, truth) = over_a_step(&g, h, 0.5, 0.8);
            // exact readings: the odometry is told so (its defaults allow 3 % slip per step and
            // 12-bit angle sensors), and solves every millimetre
            let settings = OdometrySettings {
                rolling_noise: 0.005,
                link_rotation_noise_rad: 2e-4,
                min_step_m: 1e-3,
                ..Default::default()
            };
            let steps = run(&g, settings, Pose::identity(), &readings).unwrap();
            let z0 = truth[0].1;
            let worst = steps
                .iter()
                .zip(&truth)
                .map(|(s, (_, z))| (s.pose.translation.vector.z - (z - z0)).abs())
                .fold(0.0, f64::max);
            let end = steps.last().unwrap().pose.translation.vector.z;
            // straddling: the front wheels up, the rear ones not yet at the edge
            let k = truth.iter().position(|(x, _)| *x >= 0.5 - 0.01).unwrap();
            let mid = steps[k].pose.translation.vector.z;
            eprintln!("step {h}: straddling at {mid:.4}, end {end:.4}, worst error {worst:.2e} m");
            assert!(
                (mid - 0.5 * h).abs() < 0.05 * h,
                "h {h}: straddles at {mid}"
            );
            assert!((end - h).abs() < 0.25 * h, "h {h}: ends at {end}");
            assert!(worst < 0.25 * h, "h {h}: worst error {worst}");
        }
    }

    #[test]
    fn pitching_on_a_side_slope_without_turning_changes_the_euler_heading_only_as_the_body_does() {
        // The body turns about its own y axis only (no rotation about its z axis: all wheels roll
        // alike), starting rolled by 20°. Its Euler (z-y-x) heading then changes by the integral
        // of pitch' sin(roll) / (cos(pitch) cos(roll)); dropping that term was 8° of heading error
        // on the full-3D run's hills.
        let g = shrimp();
        let start = Matrix3::from(nalgebra::Rotation3::from_euler_angles(0.35, 0.0, 0.0));
        let (mut readings, mut truth_yaw) = (Vec::new(), 0.0);
        for k in 0..200 {
            let beta = k as f64 * 0.002; // 0.4 rad of pitching in all
            let rot = start * Matrix3::from(nalgebra::Rotation3::from_euler_angles(0.0, beta, 0.0));
            let (roll, pitch, yaw) = nalgebra::Rotation3::from_matrix_unchecked(rot).euler_angles();
            truth_yaw = yaw;
            let mut r = reading(k as f64 * 0.02, k as f64 * 0.01, [-pitch; 2], pitch);
            r.roll = roll;
            readings.push(r);
        }
        assert!(
            truth_yaw.abs() > 0.1,
            "the case must turn the Euler heading: {truth_yaw}"
        );
        for method in [Method::ThreeD, Method::Standard] {
            let s = OdometrySettings {
                method,
                ..Default::default()
            };
            let steps = run(&g, s, Pose::identity(), &readings).unwrap();
            let yaw = crate::geometry::euler_zyx_from_quat(&steps.last().unwrap().pose.rotation).z;
            assert!(
                (yaw - truth_yaw).abs() < 2e-3,
                "{method:?}: {yaw} vs {truth_yaw}"
            );
        }
    }

    #[test]
    fn spinning_bogie_wheels_are_read_through_the_front_and_rear_wheels() {
        // A stall on a slope: the four bogie wheels spin (the left ones faster) while the front and
        // rear wheels roll 1 mm per cycle. Without the check the odometry reads 5-6 mm per cycle
        // and a turn; with it, the front and rear wheels' motion and no turn.
        let g = shrimp();
        let r = g.wheel_radius_m;
        let readings: Vec<Reading> = (0..100)
            .map(|k| {
                let mut reading = reading(k as f64 * 0.02, 0.0, [0.0; 2], 0.0);
                let k = k as f64;
                reading.wheel_angle = [1e-3, 6e-3, 5e-3, 6e-3, 5e-3, 1e-3].map(|d| k * d / r);
                reading
            })
            .collect();
        for (ratio, expect_x, expect_turn) in [(1.3, 0.099, false), (0.0, 0.54, true)] {
            let s = OdometrySettings {
                bogie_slip_ratio: ratio,
                ..Default::default()
            };
            let steps = run(&g, s, Pose::identity(), &readings).unwrap();
            let last = steps.last().unwrap().pose;
            let yaw = crate::geometry::euler_zyx_from_quat(&last.rotation).z;
            let x = last.translation.vector.x;
            assert!((x - expect_x).abs() < 0.02, "ratio {ratio}: x {x}");
            assert_eq!(yaw.abs() > 0.05, expect_turn, "ratio {ratio}: yaw {yaw}");
        }
    }

    #[test]
    fn a_body_pitched_over_level_bogies_stays_at_its_height() {
        // The chassis pitched nose-down by 2°, the bogie links level (bogie angle -2°): the ground
        // is flat, and 3D-Odometry must not take the body's direction for the ground's.
        let g = shrimp();
        let pitch = 2f64.to_radians();
        let readings: Vec<Reading> = (0..101)
            .map(|k| reading(k as f64 * 0.02, k as f64 * 0.01, [-pitch; 2], pitch))
            .collect();
        let steps = run(&g, OdometrySettings::default(), Pose::identity(), &readings).unwrap();
        let p = steps.last().unwrap().pose.translation.vector;
        assert!(p.z.abs() < 1e-9, "{p:?}");
    }

    #[test]
    fn a_wrong_ground_direction_is_anchored_once_the_link_has_not_turned_for_its_length() {
        // Flat ground, level links, but the ground under the bogie wheels believed to rise 0.2 rad
        // (what a misjudged edge leaves behind): the height grows until the rover has rolled one
        // link length without the links turning, then stays.
        let g = shrimp();
        let mut odo =
            Odometry::new(g.clone(), OdometrySettings::default(), Pose::identity()).unwrap();
        let r = g.wheel_radius_m;
        let link = odo.link_length[0];
        let n = (3.0 * link / (0.01 * r)) as usize;
        let mut heights = Vec::new();
        for k in 0..n {
            let step = odo
                .update(&reading(k as f64 * 0.02, k as f64 * 0.01, [0.0; 2], 0.0))
                .unwrap();
            if k == 0 {
                for (front, rear) in BOGIE_WHEELS {
                    odo.ground_elevation[front] = 0.2;
                    odo.ground_elevation[rear] = 0.2;
                }
                odo.ground_cov = [Matrix2::identity() * 1e-6; 2];
            }
            heights.push((k as f64 * 0.01 * r, step.pose.translation.vector.z));
        }
        let z_at = |d: f64| heights.iter().find(|(x, _)| *x >= d).unwrap().1;
        eprintln!(
            "link {link}; {:?}",
            heights.iter().step_by(20).collect::<Vec<_>>()
        );
        assert!(
            z_at(0.5 * link) > 0.01,
            "the wrong prior moves the height first"
        );
        let settled = z_at(ANCHOR_WINDOW_LINKS * link + 0.02);
        let end = heights.last().unwrap().1;
        assert!(
            (end - settled).abs() < 1e-9,
            "anchored: {settled} then {end}"
        );
    }

    #[test]
    fn straight_on_flat_ground_both_methods_agree() {
        let g = shrimp();
        for method in [Method::ThreeD, Method::Standard] {
            let s = OdometrySettings {
                method,
                ..Default::default()
            };
            let readings: Vec<Reading> = (0..101)
                .map(|k| reading(k as f64 * 0.02, k as f64 * 0.01, [0.0; 2], 0.0))
                .collect();
            let steps = run(&g, s, Pose::identity(), &readings).unwrap();
            let p = steps.last().unwrap().pose.translation.vector;
            assert!(
                (p.x - 100.0 * 0.01 * g.wheel_radius_m).abs() < 1e-12,
                "{method:?} {p:?}"
            );
            assert!(p.y.abs() < 1e-12 && p.z.abs() < 1e-12);
        }
    }

    #[test]
    fn up_a_uniform_slope() {
        // Pitched up by 10 degrees (nose up = negative pitch), rolling forward: z rises by sin.
        let g = shrimp();
        let pitch = -10f64.to_radians();
        let readings: Vec<Reading> = (0..51)
            .map(|k| reading(k as f64 * 0.02, k as f64 * 0.02, [0.0; 2], pitch))
            .collect();
        for method in [Method::ThreeD, Method::Standard] {
            let steps = run(
                &g,
                OdometrySettings {
                    method,
                    ..Default::default()
                },
                Pose::identity(),
                &readings,
            )
            .unwrap();
            let p = steps.last().unwrap().pose.translation.vector;
            let dist = 50.0 * 0.02 * g.wheel_radius_m;
            assert!(
                (p.z - dist * 10f64.to_radians().sin()).abs() < 1e-9,
                "{method:?} z {}",
                p.z
            );
            assert!((p.x - dist * 10f64.to_radians().cos()).abs() < 1e-9);
            let c = steps.last().unwrap().contact_angle;
            if method == Method::ThreeD {
                // On a uniform slope the ground is parallel to the body: contact angles zero.
                assert!(c.iter().all(|a| a.abs() < 1e-9), "{c:?}");
            }
        }
    }

    #[test]
    fn turning_on_the_spot_changes_heading_only() {
        let g = shrimp();
        let mut readings = Vec::new();
        for k in 0..51 {
            let a = k as f64 * 0.01;
            let mut r = reading(k as f64 * 0.02, 0.0, [0.0; 2], 0.0);
            // Front and rear wheels steered to +-90 degrees roll sideways about O.
            let f = g.wheel_positions[0].x * 0.01 * k as f64 / g.wheel_radius_m;
            let b = -g.wheel_positions[5].x * 0.01 * k as f64 / g.wheel_radius_m;
            r.wheel_angle = [f, -a, a, -a, a, b];
            r.steering = [std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2];
            readings.push(r);
        }
        let s = OdometrySettings {
            heading_from_steering: true,
            ..Default::default()
        };
        let steps = run(&g, s, Pose::identity(), &readings).unwrap();
        let last = steps.last().unwrap();
        let expected = 50.0 * 0.01;
        let yaw = crate::geometry::euler_zyx_from_quat(&last.pose.rotation).z;
        assert!((yaw - expected).abs() < 1e-9, "{yaw} vs {expected}");
        assert!(last.pose.translation.vector.norm() < 1e-9);
    }

    #[test]
    fn bad_readings_are_refused() {
        let g = shrimp();
        let mut odo =
            Odometry::new(g.clone(), OdometrySettings::default(), Pose::identity()).unwrap();
        odo.update(&reading(0.0, 0.0, [0.0; 2], 0.0)).unwrap();
        assert!(matches!(
            odo.update(&reading(0.0, 0.0, [0.0; 2], 0.0)),
            Err(OdometryError::NotIncreasing { .. })
        ));
        assert!(matches!(
            odo.update(&reading(1.0, f64::NAN, [0.0; 2], 0.0)),
            Err(OdometryError::NonFinite { .. })
        ));
        let mut bad = g;
        bad.wheel_radius_m = 0.0;
        assert!(Odometry::new(bad, OdometrySettings::default(), Pose::identity()).is_err());
        assert!(OdometrySettings {
            min_link_rotation_rad: -1.0,
            ..Default::default()
        }
        .validate()
        .is_err());
        assert!(Method::parse("2d").is_err());
    }
}
