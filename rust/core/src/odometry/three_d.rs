//! **3D-Odometry** (Lamon & Siegwart, ICRA 2003), one step: each bogie's kinematics
//! ([`super::bogie`]) gives the motion of its link midpoint in the bogie's plane from its two
//! wheels' rolling distances and the rotation of its link (bogie angle + pitch), along the ground
//! directions under its wheels ([`super::ground`]). The two midpoints give the displacement of the
//! rover centre O, `[x, y, z]`, and the change of heading; roll and pitch come from the
//! inclinometer. The wheel-centre motions also give every wheel's ground contact angle.
//!
//! Slip check by redundancy: where the bogies' forward motion exceeds `bogie_slip_ratio` times the
//! front and rear wheels' (a stall with the bogie wheels spinning), the step's motion is scaled
//! to the front and rear wheels' and its heading change taken from the steered wheels.

use super::fork::front_wheel_centre;
use super::ground::{BogieStep, BOGIE_WHEELS, ROLLING_FLOOR_M};
use super::integrate::{Odometry, Reading};
use crate::rover::N_WHEELS;
use nalgebra::{Matrix3, Vector3};

/// The slip check's allowance on top of `bogie_slip_ratio`, m per step.
const BOGIE_EXCESS_FLOOR_M: f64 = 5e-4;
/// The fraction of its rolling that the rear wheel's centre must move for its motion to be taken
/// as its path (its contact angle); below it the track's ground is taken. On the contact-angle
/// experiment's runs 0.9 gave 15.4 and 7.8° RMS under the rear wheel (block, hills), the track
/// alone 13.4 and 5.5° but a stall at the 6 cm block's face at μ 0.8 (the track's angle there is
/// the bogies' capped one), 0.7 gave 15.1 and 9.7°.
const REAR_ROLLING_FRACTION: f64 = 0.9;

impl Odometry {
    /// The step from `prev` to `r` with rolling distances `d` (encoder + pitch change): the mean
    /// link-midpoint motion (body frame), the body's heading change about its z axis, and which
    /// contact angles were measured.
    pub(super) fn three_d(
        &mut self,
        prev: &Reading,
        r: &Reading,
        d: &[f64; N_WHEELS],
    ) -> (Vector3<f64>, f64, [bool; N_WHEELS]) {
        let g = &self.geometry;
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
            let step = BogieStep {
                d_rear: d[rear],
                d_front: d[front],
                link_length: ll,
                d_beta,
                link_elevation,
                pitch_mid,
            };
            let [measured_rear, measured_front] = self.ground.step(&self.settings, side, &step);
            updated[rear] = measured_rear;
            updated[front] = measured_front;
            let cov = self.ground.cov[side];
            let kk = ll * d_beta;
            // The motion: each wheel centre along its estimated ground direction, made rigid (the
            // two across-link components differ by exactly the measured rotation).
            let (a_rear, a_front) = (
                self.ground.elevation[rear] - link_elevation,
                self.ground.elevation[front] - link_elevation,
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
                self.contact_angle[wheel] = self.ground.elevation[wheel] + pitch_mid;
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
            // The difference of the two bogies along body x; their link midpoints lie at the wheels' y
            // (times the effective track's ratio to it, `track_scale`).
            (mids[1].x - mids[0].x)
                / ((self.mid_from_o[0].y - self.mid_from_o[1].y) * self.settings.track_scale)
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
        // The rear wheel is fixed to the body: its motion is the body's, a measurement of its path
        // where its centre moved about as far as its rim rolled (it rolled true) and the slip
        // check found nothing. Elsewhere (the rover stalled, the bogie wheels spinning) its ground
        // is the one the rear bogie wheels met an offset before (`super::rear_track`): a stall
        // against a face read 30-84° under a rear wheel on flat ground from the motion, and the
        // optimiser braked the bogie wheels at their torque cap. Before the track reaches that far
        // back, the motion's angle is taken unless the step is flagged.
        let rear_bogies = 0.5 * (self.ground.elevation[3] + self.ground.elevation[4]);
        let behind = self.rear_track.step(mean.x, rear_bogies, self.rear_offset);
        let motion = o_motion + (rot - Matrix3::identity()) * g.wheel_positions[5];
        let kinematic = if bogies_slip {
            None
        } else {
            motion_elevation(&motion, min_motion)
        };
        let rolled_true = motion.x.hypot(motion.z) >= REAR_ROLLING_FRACTION * d[5].abs();
        let rear = match (kinematic, behind) {
            (Some(angle), _) if rolled_true => Some(angle),
            (_, Some(world)) => Some(world + pitch_mid),
            (angle, None) => angle,
        };
        if let Some(angle) = rear {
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
