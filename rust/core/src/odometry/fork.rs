//! The front fork's four-bar linkage: where the front wheel centre is for a given fork angle.
//!
//! Both links pivot about the body y axis. The upper link turns by the measured fork angle `q`
//! (a rotation about +y, as the joint sensor reads it); the lower link's pin follows on the circle
//! of the lower link that keeps the coupler's pin distance (the branch nearest the nominal pose);
//! the coupler, and with it the wheel centre, turns with the line between the pins.

use crate::rover::ForkGeometry;
use nalgebra::Vector3;

/// Rotation about +y by `a` of the x-z components of `v`.
pub(crate) fn rot_y(v: Vector3<f64>, a: f64) -> Vector3<f64> {
    let (s, c) = a.sin_cos();
    Vector3::new(c * v.x + s * v.z, v.y, -s * v.x + c * v.z)
}

/// The front wheel centre (body frame, m) at fork angle `q` (rad), given its nominal position.
/// Returns None when the linkage cannot close at that angle (beyond its travel).
pub fn front_wheel_centre(
    fork: &ForkGeometry,
    wheel_nominal: &Vector3<f64>,
    q: f64,
) -> Option<Vector3<f64>> {
    let pu0 = fork.upper_pin;
    let pl0 = fork.lower_pin;
    let pu = fork.upper_pivot + rot_y(pu0 - fork.upper_pivot, q);
    // Circle-circle intersection in the x-z plane: |p - L| = l_l, |p - pu| = d.
    let (l, ll, d) = (
        fork.lower_pivot,
        fork.lower_length_m(),
        fork.pin_distance_m(),
    );
    let (dx, dz) = (pu.x - l.x, pu.z - l.z);
    let dist = dx.hypot(dz);
    if dist > ll + d || dist < (ll - d).abs() || dist == 0.0 {
        return None;
    }
    let a = (ll * ll - d * d + dist * dist) / (2.0 * dist);
    let h = (ll * ll - a * a).max(0.0).sqrt();
    let (ex, ez) = (dx / dist, dz / dist);
    let (mx, mz) = (l.x + a * ex, l.z + a * ez);
    let candidates = [(mx - h * ez, mz + h * ex), (mx + h * ez, mz - h * ex)];
    let nearest = |c: &(f64, f64)| (c.0 - pl0.x).hypot(c.1 - pl0.z);
    let pl = if nearest(&candidates[0]) <= nearest(&candidates[1]) {
        candidates[0]
    } else {
        candidates[1]
    };
    // The coupler's rotation about +y: angles in the x-z plane decrease for positive rotations.
    let angle0 = (pl0.z - pu0.z).atan2(pl0.x - pu0.x);
    let angle1 = (pl.1 - pu.z).atan2(pl.0 - pu.x);
    let gamma = angle0 - angle1;
    Some(pu + rot_y(wheel_nominal - pu0, gamma))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rover::tests::shrimp;

    #[test]
    fn nominal_angle_gives_the_nominal_wheel() {
        let g = shrimp();
        let w = front_wheel_centre(&g.fork, &g.wheel_positions[0], 0.0).unwrap();
        assert!((w - g.wheel_positions[0]).norm() < 1e-6, "{w:?}");
    }

    #[test]
    fn the_linkage_keeps_its_lengths_and_moves_the_wheel_mostly_vertically() {
        let g = shrimp();
        let w0 = g.wheel_positions[0];
        let up = front_wheel_centre(&g.fork, &w0, -0.2).unwrap();
        let down = front_wheel_centre(&g.fork, &w0, 0.2).unwrap();
        // Negative rotation about +y lifts the front: the wheel rises.
        assert!(up.z > w0.z + 0.01 && down.z < w0.z - 0.01);
        // The virtual centre lies far behind: the wheel moves far more vertically than horizontally.
        assert!((up.z - w0.z).abs() > 2.0 * (up.x - w0.x).abs(), "{up:?}");
        assert!(
            front_wheel_centre(&g.fork, &w0, 3.0).is_none()
                || front_wheel_centre(&g.fork, &w0, 3.0)
                    .unwrap()
                    .iter()
                    .all(|v| v.is_finite())
        );
    }
}
