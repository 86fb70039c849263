//! The odometry's settings: which method, and the noise and thresholds of 3D-Odometry's ground
//! estimation ([`super::ground`]) and slip check ([`super::three_d`]).

use super::OdometryError;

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
    /// The effective track over the geometric one: the heading change from the wheels' left/right
    /// difference is divided by it (3D-Odometry's bogies and the standard method alike). Wheels
    /// that scrub sideways in a turn (SOLERO's four fixed bogie wheels, whose axles cannot all
    /// pass through the turn's centre) roll a larger left/right difference than the turn needs,
    /// as a skid-steered vehicle's do: the effective track is wider than the wheels' spacing
    /// (Borenstein and Feng's UMBmark calibrates it; `solero.odometry.calibrate_track_scale`
    /// fits it to a calibration drive). 1: the geometry's track, the paper's kinematics. A heading
    /// change taken from the steered wheels (`heading_from_steering`, or a step the slip check hands
    /// to them) is not scaled.
    pub track_scale: f64,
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
            track_scale: 1.0,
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
        if !(self.track_scale.is_finite() && self.track_scale > 0.0) {
            return Err(OdometryError::InvalidSetting {
                name: "track_scale".into(),
                expected: "a finite ratio > 0 (1: the geometric track)".into(),
                got: self.track_scale.to_string(),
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
