//! **The standard method**: planar odometry in the plane the inclinometer gives: the mean rolling
//! distance of the bogie wheels along the body x axis, the heading change from the left/right
//! difference (projected into the world with the measured roll and pitch by
//! [`super::Odometry::update`]). It reads the encoders alone, as a planar odometry does.

use super::integrate::Odometry;
use crate::rover::N_WHEELS;
use nalgebra::Vector3;

impl Odometry {
    /// The step with rolling distances `d` (encoders alone): the motion along body x, the heading
    /// change, and no contact angle measured.
    pub(super) fn standard(&self, d: &[f64; N_WHEELS]) -> (Vector3<f64>, f64, [bool; N_WHEELS]) {
        let left = 0.5 * (d[1] + d[3]);
        let right = 0.5 * (d[2] + d[4]);
        let forward = 0.5 * (left + right);
        (
            Vector3::new(forward, 0.0, 0.0),
            (right - left) / (self.track * self.settings.track_scale),
            [false; N_WHEELS],
        )
    }
}
