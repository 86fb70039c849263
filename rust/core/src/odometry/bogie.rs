//! The kinematics of one bogie (Lamon & Siegwart, "3D-Odometry for rough terrain", ICRA 2003; the
//! paper's Sect. 3): from the rolling distances of its rear and front wheels and the rotation of the
//! link between them, the motion of each wheel centre and of the link's midpoint.
//!
//! The bogie is a rigid link of length `L` between the two wheel centres. In the plane of the bogie
//! (a frame that does not rotate during the cycle) the rear and front centres move by `d_r` and
//! `d_f` along directions at angles `a_r`, `a_f` to the link. Writing `c` for the component along
//! the link and `s_r = d_r sin a_r`, `s_f = d_f sin a_f` for the components across it:
//!
//! ```text
//! d_r cos a_r = d_f cos a_f = c          (the link keeps its length)
//! s_f - s_r = L * dbeta                  (the link turns by dbeta, front up positive)
//! c^2 + s_r^2 = d_r^2,  c^2 + s_f^2 = d_f^2
//! => s_f + s_r = (d_f^2 - d_r^2) / (L * dbeta)
//! ```
//!
//! When the link does not turn (flat ground, a uniform slope, a bogie straddling a step edge while
//! it translates) the last line is 0/0, and for small turns it amplifies encoder noise and slip: the
//! direction of the link's translation is then not observable from one cycle. This function solves
//! the exact equations when `|k| = |L * dbeta| >= eps` and otherwise lets the link translate along
//! a given prior direction; readings that no rigid motion fits (a slipping wheel) are treated the
//! same way. The ground estimate ([`super::ground`]) uses the exact solution as one starting point
//! of its joint estimate of the two wheels' ground directions, which also weighs the prior and the
//! noise of the readings.

/// The motion of a bogie over one cycle, in the link's frame (along, across).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BogieMotion {
    /// Displacement along the link (front positive), metres.
    pub along: f64,
    /// Rear wheel centre displacement across the link (up positive), metres.
    pub across_rear: f64,
    /// Front wheel centre displacement across the link, metres.
    pub across_front: f64,
}

impl BogieMotion {
    /// Displacement of the link's midpoint across the link, metres.
    pub fn across_mid(&self) -> f64 {
        0.5 * (self.across_rear + self.across_front)
    }

    /// Direction of the rear wheel centre's motion relative to the link, radians (None when it did
    /// not move measurably).
    pub fn direction_rear(&self, min_motion: f64) -> Option<f64> {
        direction(self.along, self.across_rear, min_motion)
    }

    /// Direction of the front wheel centre's motion relative to the link, radians.
    pub fn direction_front(&self, min_motion: f64) -> Option<f64> {
        direction(self.along, self.across_front, min_motion)
    }
}

/// The direction of a displacement (along, across) as an angle in (-pi/2, pi/2] of the ground
/// tangent: reversing gives the same tangent as driving forward.
fn direction(along: f64, across: f64, min_motion: f64) -> Option<f64> {
    if along.hypot(across) < min_motion {
        return None;
    }
    let (a, b) = if along < 0.0 {
        (-along, -across)
    } else {
        (along, across)
    };
    Some(b.atan2(a))
}

/// Solves the bogie kinematics for rolling distances `d_rear`, `d_front` (m, positive forward), a
/// link of length `link_length` (m) and its rotation `d_beta` (rad, front up positive).
///
/// When the link turns by less than `eps / link_length` the kinematics cannot tell the direction of
/// the link's translation (see the module docs); the translation then follows `prior`, the direction
/// of the ground under the bogie relative to the link (rad), as last estimated. Readings no rigid
/// motion fits (a slipping wheel) are treated the same way. Returns the motion and whether it came
/// from the kinematics (true) or the prior (false).
pub fn bogie_motion(
    d_rear: f64,
    d_front: f64,
    link_length: f64,
    d_beta: f64,
    eps: f64,
    prior: f64,
) -> (BogieMotion, bool) {
    let k = link_length * d_beta;
    let from_prior = || {
        let mean = 0.5 * (d_rear + d_front);
        let across = mean * prior.sin();
        BogieMotion {
            along: mean * prior.cos(),
            across_rear: across - 0.5 * k,
            across_front: across + 0.5 * k,
        }
    };
    if k.abs() < eps {
        return (from_prior(), false);
    }
    let sum = (d_front * d_front - d_rear * d_rear) / k;
    let (across_front, across_rear) = (0.5 * (sum + k), 0.5 * (sum - k));
    let tol = 1e-9 + 0.05 * d_rear.abs().max(d_front.abs());
    if across_front.abs() > d_front.abs() + tol || across_rear.abs() > d_rear.abs() + tol {
        return (from_prior(), false);
    }
    let across_front = across_front.clamp(-d_front.abs(), d_front.abs());
    let across_rear = across_rear.clamp(-d_rear.abs(), d_rear.abs());
    let c2 = 0.5
        * ((d_rear * d_rear - across_rear * across_rear)
            + (d_front * d_front - across_front * across_front));
    let sign = if d_rear + d_front < 0.0 { -1.0 } else { 1.0 };
    (
        BogieMotion {
            along: sign * c2.max(0.0).sqrt(),
            across_rear,
            across_front,
        },
        true,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const L: f64 = 0.178;
    const EPS: f64 = 1e-5;

    /// Displacements of the two wheel centres of a link moved by hand: the inverse problem.
    fn forward_case(rear: (f64, f64), front: (f64, f64), beta0: f64) -> (f64, f64, f64) {
        // Rear moves by `rear`, front by `front` (world x, z); returns d_r, d_f, d_beta.
        let p_r = (0.0, 0.0);
        let p_f = (L * beta0.cos(), L * beta0.sin());
        let q_r = (p_r.0 + rear.0, p_r.1 + rear.1);
        let q_f = (p_f.0 + front.0, p_f.1 + front.1);
        let beta1 = (q_f.1 - q_r.1).atan2(q_f.0 - q_r.0);
        (rear.0.hypot(rear.1), front.0.hypot(front.1), beta1 - beta0)
    }

    #[test]
    fn climbing_a_known_ramp() {
        // Rear wheel on flat ground, front wheel on a 30 degree ramp: the front centre moves along
        // the ramp, the rear along the ground, and the link keeps its length.
        let beta0: f64 = 0.0;
        let ramp = 30f64.to_radians();
        let dr = 0.002;
        // Find the front displacement that keeps the length: solve for t with a tiny Newton loop.
        let mut t = dr;
        for _ in 0..50 {
            let f = ((L + t * ramp.cos() - dr).powi(2) + (t * ramp.sin()).powi(2)).sqrt() - L;
            let df =
                ((L + t * ramp.cos() - dr) * ramp.cos() + t * ramp.sin() * ramp.sin()) / (f + L);
            t -= f / df;
        }
        let (d_r, d_f, d_beta) = forward_case((dr, 0.0), (t * ramp.cos(), t * ramp.sin()), beta0);
        let (m, solved) = bogie_motion(d_r, d_f, L, d_beta, EPS, 0.0);
        assert!(solved);
        let a_r = m.direction_rear(1e-6).unwrap();
        let a_f = m.direction_front(1e-6).unwrap();
        // Angles relative to the link (which turned by d_beta/2 on average): first-order accurate.
        assert!(
            (a_r - (0.0 - d_beta / 2.0)).abs() < 2e-3,
            "rear direction {a_r}"
        );
        assert!(
            (a_f - (ramp - d_beta / 2.0)).abs() < 2e-3,
            "front direction {a_f} vs {ramp}"
        );
        // The midpoint rises by half the front's rise.
        assert!((m.across_mid() - 0.5 * t * ramp.sin()).abs() < 2e-5);
    }

    #[test]
    fn pure_rotation_about_the_rear_wheel() {
        // The rear centre stays, the front swings up: all its motion is across the link.
        let d_beta = 0.01;
        let (m, _) = bogie_motion(0.0, L * d_beta, L, d_beta, EPS, 0.0);
        assert!(m.along.abs() < 1e-9, "{m:?}");
        assert!((m.across_front - L * d_beta).abs() < 1e-9);
        assert!(m.across_rear.abs() < 1e-9);
    }

    #[test]
    fn standing_still_and_flat_ground_give_no_nan() {
        let (still, _) = bogie_motion(0.0, 0.0, L, 0.0, EPS, 0.0);
        assert_eq!(
            (still.along, still.across_rear, still.across_front),
            (0.0, 0.0, 0.0)
        );
        assert_eq!(still.direction_rear(1e-6), None);
        let (flat, solved) = bogie_motion(0.003, 0.003, L, 0.0, EPS, 0.0);
        assert!(!solved, "a non-turning link follows the prior");
        assert!((flat.along - 0.003).abs() < 1e-15 && flat.across_mid().abs() < 1e-15);
        let (back, _) = bogie_motion(-0.003, -0.003, L, 0.0, EPS, 0.0);
        // Straddling a step: the link is tilted but the ground under it is level.
        let (straddle, _) = bogie_motion(0.003, 0.003, L, 0.0, EPS, -0.15);
        assert!((straddle.across_mid() - 0.003 * (-0.15f64).sin()).abs() < 1e-15);
        assert!((back.along + 0.003).abs() < 1e-15);
        assert_eq!(back.direction_front(1e-6), Some(0.0));
    }

    #[test]
    fn a_slipping_wheel_is_clamped_not_nan() {
        // Front wheel spinning in place: rolling distance without link motion.
        let (m, _) = bogie_motion(0.0, 0.01, L, 1e-7, EPS, 0.0);
        assert!(m.along.is_finite() && m.across_front.is_finite() && m.across_rear.is_finite());
        // Inconsistent readings fall back to the prior with the measured rotation.
        let (m, solved) = bogie_motion(0.003, 0.0031, L, 2e-4, EPS, 0.0);
        assert!(!solved);
        assert!((m.across_front - m.across_rear - L * 2e-4).abs() < 1e-12);
        assert!(m.across_mid().abs() < 1e-12 && m.along > 0.002);
        let (m, _) = bogie_motion(0.002, -0.05, L, 0.3, EPS, 0.0);
        assert!(m.along.is_finite());
    }
}
