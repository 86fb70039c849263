//! The two odometries of the paper's Sect. 3, integrated cycle by cycle: [`Odometry`] takes each
//! cycle's readings, forms the step from the last committed reading, and turns the body-frame
//! motion of the method ([`super::three_d`], [`super::standard`]) into the world pose.
//!
//! The heading change about the body's z axis becomes the Euler (z-y-x) heading change with the
//! pitch change: `dpsi = (r + dtheta sin(phi)) / (cos(theta) cos(phi))`.
//!
//! Rolling distance of a wheel: `R * (d_encoder + d_pitch)`: the wheel carriers stay parallel to
//! the body, so a wheel turns in the world by its encoder angle plus the body's pitch change. The
//! standard method uses the encoders alone, as a planar odometry does.

use super::ground::Ground;
use super::rear_track::RearTrack;
use super::OdometryError;
use crate::geometry::{quat_from_euler_zyx, wrap_angle};
use crate::rover::{RoverGeometry, N_WHEELS};
use crate::Pose;
use nalgebra::{Isometry3, Matrix3, Translation3, Vector3};

pub use super::settings::{Method, OdometrySettings};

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
    pub(super) geometry: RoverGeometry,
    pub(super) settings: OdometrySettings,
    /// The last committed reading (the key) and the pose there.
    last: Option<Reading>,
    last_t: Option<f64>,
    key_pose: Pose,
    yaw: f64,
    /// The pose reported at the last reading (committed or not).
    output: Pose,
    output_yaw: f64,
    pub(super) contact_angle: [f64; N_WHEELS],
    /// The ground under the bogies (3D-Odometry).
    pub(super) ground: Ground,
    /// The ground the rear bogie wheels met, for the rear wheel (3D-Odometry).
    pub(super) rear_track: RearTrack,
    cycles: usize,
    // Derived geometry.
    pub(super) link_length: [f64; 2],
    pub(super) mid_from_o: [Vector3<f64>; 2],
    pub(super) track: f64,
    /// How far the rear wheel is behind the rear bogie wheels along body x, m.
    pub(super) rear_offset: f64,
}

/// `x`, or `floor` with the sign of `x` where `|x| < floor`.
fn away_from_zero(x: f64, floor: f64) -> f64 {
    if x.abs() < floor {
        floor.copysign(x)
    } else {
        x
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
        let rear_offset = 0.5 * (w[3].x + w[4].x) - w[5].x;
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
            ground: Ground::new(),
            rear_track: RearTrack::default(),
            cycles: 0,
            link_length,
            mid_from_o,
            track,
            rear_offset,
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
            self.ground.start(r);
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
        let saved_ground = (self.ground.elevation, self.ground.cov);
        let (body_disp, yaw_change, updated) = match self.settings.method {
            Method::ThreeD => {
                let d = self.rolling(&key, r, true);
                self.three_d(&key, r, &d)
            }
            Method::Standard => {
                let d = self.rolling(&key, r, false);
                self.standard(&d)
            }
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
                self.ground.commit(&self.link_length);
                self.rear_track.commit(3.0 * self.rear_offset);
            }
        } else {
            self.contact_angle = saved_contacts;
            (self.ground.elevation, self.ground.cov) = saved_ground;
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
