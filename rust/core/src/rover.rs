//! The SOLERO rover (paper Sect. 2): the wheel order every module agrees on, and the chassis
//! geometry the estimators and controllers need.
//!
//! The six wheels are always indexed in one order: a front wheel on the fork, two bogies with two
//! wheels each, a rear wheel fixed to the body. `front_left` is the front wheel of the left bogie,
//! `rear_left` its rear wheel.
//!
//! [`RoverGeometry`] is read by code from the MuJoCo model (`models/solero.xml`), never typed again,
//! so that model and algorithms cannot drift apart. All positions are in the body frame (x forward,
//! y left, z up, origin at the rover centre O, the midpoint between the two bogie pivots) at the
//! nominal pose (all joints at zero, standing on flat ground).

use nalgebra::Vector3;
use thiserror::Error;

pub mod contacts;

/// Number of wheels.
pub const N_WHEELS: usize = 6;

/// Wheel names, in the order used by every array with a wheel axis.
pub const WHEEL_NAMES: [&str; N_WHEELS] = [
    "front",
    "front_left",
    "front_right",
    "rear_left",
    "rear_right",
    "rear",
];

/// Index of a wheel by name, `None` for an unknown name.
pub fn wheel_index(name: &str) -> Option<usize> {
    WHEEL_NAMES.iter().position(|w| *w == name)
}

/// What can be wrong with a rover geometry.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum RoverError {
    /// A length, mass or torque that must be positive and finite is not.
    #[error("{name}: expected a finite value > 0, got {}", crate::show_number(*.value))]
    NotPositive { name: String, value: f64 },
    /// A position with NaN or infinity.
    #[error("{name}: expected finite coordinates, got {value:?}")]
    NonFinite { name: String, value: [f64; 3] },
    /// Positions that contradict the chassis layout.
    #[error("{name}: {expected}")]
    Layout { name: String, expected: String },
}

/// The front fork's four-bar linkage at the nominal pose (body frame, metres). Both links pivot
/// about the body y axis; the coupler carries the steering axis and the front wheel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForkGeometry {
    /// Body-side pivot of the upper link.
    pub upper_pivot: Vector3<f64>,
    /// Body-side pivot of the lower link.
    pub lower_pivot: Vector3<f64>,
    /// Coupler pin of the upper link.
    pub upper_pin: Vector3<f64>,
    /// Coupler pin of the lower link.
    pub lower_pin: Vector3<f64>,
    /// Point of the steering axis at the coupler.
    pub steering_axis: Vector3<f64>,
}

impl ForkGeometry {
    /// Upper link length, pivot to pin, metres.
    pub fn upper_length_m(&self) -> f64 {
        (self.upper_pin - self.upper_pivot).norm()
    }

    /// Lower link length, pivot to pin, metres.
    pub fn lower_length_m(&self) -> f64 {
        (self.lower_pin - self.lower_pivot).norm()
    }

    /// Distance between the coupler's two pins, metres.
    pub fn pin_distance_m(&self) -> f64 {
        (self.lower_pin - self.upper_pin).norm()
    }
}

/// The chassis geometry of a SOLERO-type rover (Shrimp family), body frame, nominal pose.
#[derive(Debug, Clone, PartialEq)]
pub struct RoverGeometry {
    /// Wheel radius, metres (all six wheels alike).
    pub wheel_radius_m: f64,
    /// Wheel centres, in [`WHEEL_NAMES`] order, metres.
    pub wheel_positions: [Vector3<f64>; N_WHEELS],
    /// Bogie pivots `[left, right]`, metres.
    pub bogie_pivots: [Vector3<f64>; 2],
    /// Half the bogie beam length: pivot to each wheel carrier along x, metres.
    pub bogie_half_length_m: f64,
    /// The front fork.
    pub fork: ForkGeometry,
    /// Rear steering axis point, metres.
    pub rear_steering_axis: Vector3<f64>,
    /// Total mass, kg.
    pub mass_kg: f64,
    /// Centre of mass of the whole rover, metres.
    pub centre_of_mass: Vector3<f64>,
    /// Largest wheel torque a motor gives, N·m.
    pub max_wheel_torque_nm: f64,
}

impl RoverGeometry {
    /// Checks finiteness, positivity and the layout the algorithms assume: the front wheel ahead of
    /// the bogie wheels, the rear wheel behind them, left wheels at y > 0, wheels below the pivots.
    pub fn validate(&self) -> Result<(), RoverError> {
        let positive = [
            ("wheel_radius_m", self.wheel_radius_m),
            ("bogie_half_length_m", self.bogie_half_length_m),
            ("fork upper link length", self.fork.upper_length_m()),
            ("fork lower link length", self.fork.lower_length_m()),
            ("fork pin distance", self.fork.pin_distance_m()),
            ("mass_kg", self.mass_kg),
            ("max_wheel_torque_nm", self.max_wheel_torque_nm),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(RoverError::NotPositive {
                    name: name.into(),
                    value,
                });
            }
        }
        let mut points: Vec<(String, Vector3<f64>)> = WHEEL_NAMES
            .iter()
            .zip(&self.wheel_positions)
            .map(|(n, p)| (format!("wheel_positions[{n}]"), *p))
            .collect();
        points.push(("bogie_pivots[left]".into(), self.bogie_pivots[0]));
        points.push(("bogie_pivots[right]".into(), self.bogie_pivots[1]));
        points.push(("fork.upper_pivot".into(), self.fork.upper_pivot));
        points.push(("fork.lower_pivot".into(), self.fork.lower_pivot));
        points.push(("fork.upper_pin".into(), self.fork.upper_pin));
        points.push(("fork.lower_pin".into(), self.fork.lower_pin));
        points.push(("fork.steering_axis".into(), self.fork.steering_axis));
        points.push(("rear_steering_axis".into(), self.rear_steering_axis));
        points.push(("centre_of_mass".into(), self.centre_of_mass));
        for (name, p) in &points {
            if p.iter().any(|v| !v.is_finite()) {
                return Err(RoverError::NonFinite {
                    name: name.clone(),
                    value: [p.x, p.y, p.z],
                });
            }
        }
        let w = &self.wheel_positions;
        let layout = |name: &str, ok: bool, expected: &str| {
            if ok {
                Ok(())
            } else {
                Err(RoverError::Layout {
                    name: name.into(),
                    expected: expected.into(),
                })
            }
        };
        layout(
            "wheel_positions",
            w[0].x > w[1].x.max(w[2].x),
            "the front wheel ahead of the bogie wheels",
        )?;
        layout(
            "wheel_positions",
            w[5].x < w[3].x.min(w[4].x),
            "the rear wheel behind the bogie wheels",
        )?;
        layout(
            "wheel_positions",
            w[1].y > 0.0 && w[3].y > 0.0 && w[2].y < 0.0 && w[4].y < 0.0,
            "left bogie wheels at y > 0, right at y < 0",
        )?;
        layout(
            "wheel_positions",
            w[1].x > w[3].x && w[2].x > w[4].x,
            "each bogie's front wheel ahead of its rear wheel",
        )?;
        layout(
            "bogie_pivots",
            self.bogie_pivots[0].y > 0.0 && self.bogie_pivots[1].y < 0.0,
            "the left pivot at y > 0, the right at y < 0",
        )?;
        layout(
            "wheel_positions",
            w.iter()
                .all(|p| p.z < self.bogie_pivots[0].z.min(self.bogie_pivots[1].z)),
            "every wheel centre below the bogie pivots",
        )?;
        Ok(())
    }

    /// The wheelbase (front to rear wheel along x), metres.
    pub fn wheelbase_m(&self) -> f64 {
        self.wheel_positions[0].x - self.wheel_positions[5].x
    }

    /// The track (between the left and right bogie wheels along y), metres.
    pub fn track_m(&self) -> f64 {
        self.wheel_positions[1].y - self.wheel_positions[2].y
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The Shrimp III numbers of MODELLING.md, shifted to the origin O at the bogie pivots.
    pub fn shrimp() -> RoverGeometry {
        let o = Vector3::new(0.0, 0.0, 0.2195);
        let v = |x: f64, y: f64, z: f64| Vector3::new(x, y, z) - o;
        RoverGeometry {
            wheel_radius_m: 0.058,
            wheel_positions: [
                v(0.271, 0.0, 0.058),
                v(0.089, 0.182, 0.058),
                v(0.089, -0.182, 0.058),
                v(-0.089, 0.182, 0.058),
                v(-0.089, -0.182, 0.058),
                v(-0.252, 0.0, 0.058),
            ],
            bogie_pivots: [v(0.0, 0.1465, 0.2195), v(0.0, -0.1465, 0.2195)],
            bogie_half_length_m: 0.089,
            fork: ForkGeometry {
                upper_pivot: v(0.053, 0.0, 0.2195),
                lower_pivot: v(0.072, 0.0, 0.1695),
                upper_pin: v(0.1615, 0.0, 0.2195),
                lower_pin: v(0.19308, 0.0, 0.15535),
                steering_axis: v(0.271, 0.0, 0.138),
            },
            rear_steering_axis: v(-0.252, 0.0, 0.138),
            mass_kg: 6.3,
            centre_of_mass: v(-0.036, 0.0, 0.138),
            max_wheel_torque_nm: 0.754,
        }
    }

    #[test]
    fn wheel_order_is_a_bijection() {
        for (i, name) in WHEEL_NAMES.iter().enumerate() {
            assert_eq!(wheel_index(name), Some(i));
        }
        assert_eq!(wheel_index("middle"), None);
    }

    #[test]
    fn shrimp_geometry_is_valid() {
        let g = shrimp();
        g.validate().unwrap();
        assert!((g.wheelbase_m() - 0.523).abs() < 1e-12);
        assert!((g.track_m() - 0.364).abs() < 1e-12);
    }

    #[test]
    fn invalid_geometries_are_refused_by_name() {
        let mut g = shrimp();
        g.wheel_radius_m = -0.1;
        assert!(g
            .validate()
            .unwrap_err()
            .to_string()
            .contains("wheel_radius_m"));
        let mut g = shrimp();
        g.wheel_positions[0].x = -1.0;
        assert!(matches!(g.validate(), Err(RoverError::Layout { .. })));
        let mut g = shrimp();
        g.centre_of_mass.y = f64::NAN;
        assert!(g
            .validate()
            .unwrap_err()
            .to_string()
            .contains("centre_of_mass"));
        let mut g = shrimp();
        g.wheel_positions.swap(1, 2);
        assert!(g.validate().is_err());
    }
}

/// Wheel set points for a commanded motion (paper Sect. 2: front and rear steering with a speed
/// difference between the bogie wheels, "partially skid-steered").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelSetpoints {
    /// Wheel angular speeds, rad/s, [`WHEEL_NAMES`] order (positive rolls forward).
    pub wheel_speed: [f64; N_WHEELS],
    /// Front steering angle, rad (positive turns left).
    pub steer_front: f64,
    /// Rear steering angle, rad.
    pub steer_rear: f64,
}

/// The wheel speeds and steering angles that make every wheel roll about one instantaneous centre
/// of rotation, for the centre O moving at `speed` (m/s, along body x) on a path of `curvature`
/// (1/m, positive to the left).
///
/// The centre of rotation lies on the body's lateral axis through O, at `y = 1 / curvature`, where
/// the two bogies' wheels, which do not steer, skid least. A point p of the body moves at
/// `v_p = (v - w p_y, w p_x)` with `w = v * curvature`; the steered wheels point along `v_p`, the
/// bogie wheels roll at its x component (the y component is the skid a skid-steered bogie accepts).
pub fn wheel_setpoints(
    geometry: &RoverGeometry,
    speed: f64,
    curvature: f64,
) -> Result<WheelSetpoints, RoverError> {
    for (name, value) in [("speed", speed), ("curvature", curvature)] {
        if !value.is_finite() {
            return Err(RoverError::Layout {
                name: name.into(),
                expected: format!("a finite value, got {value}"),
            });
        }
    }
    let w = speed * curvature;
    let r = geometry.wheel_radius_m;
    let mut wheel_speed = [0.0; N_WHEELS];
    let mut steer = [0.0; 2];
    for (i, p) in geometry.wheel_positions.iter().enumerate() {
        let (vx, vy) = (speed - w * p.y, w * p.x);
        match i {
            0 | 5 => {
                // Steered wheels: turn the wheel along the velocity, never beyond +-90 degrees.
                let norm = vx.hypot(vy);
                let (angle, rolling) = if norm < 1e-12 {
                    (0.0, 0.0)
                } else {
                    let a = vy.atan2(vx);
                    // Reversing: keep the steering angle small and roll backwards.
                    if a.abs() > std::f64::consts::FRAC_PI_2 {
                        (vy.atan2(vx) - std::f64::consts::PI.copysign(a), -norm)
                    } else {
                        (a, norm)
                    }
                };
                steer[usize::from(i == 5)] = angle;
                wheel_speed[i] = rolling / r;
            }
            _ => wheel_speed[i] = vx / r,
        }
    }
    Ok(WheelSetpoints {
        wheel_speed,
        steer_front: steer[0],
        steer_rear: steer[1],
    })
}

#[cfg(test)]
mod kinematics_tests {
    use super::tests::shrimp;
    use super::*;

    #[test]
    fn straight_driving_turns_every_wheel_alike() {
        let g = shrimp();
        let s = wheel_setpoints(&g, 0.1, 0.0).unwrap();
        for w in s.wheel_speed {
            assert!((w - 0.1 / 0.058).abs() < 1e-12);
        }
        assert_eq!((s.steer_front, s.steer_rear), (0.0, 0.0));
        let back = wheel_setpoints(&g, -0.1, 0.0).unwrap();
        assert!(back
            .wheel_speed
            .iter()
            .all(|w| (w + 0.1 / 0.058).abs() < 1e-12));
        assert_eq!(back.steer_front, 0.0);
    }

    #[test]
    fn a_left_turn_about_one_centre() {
        let g = shrimp();
        let (v, k) = (0.1, 1.0); // 1 m radius to the left
        let s = wheel_setpoints(&g, v, k).unwrap();
        // The steered wheels point perpendicular to the line to the centre (0, 1/k).
        for (i, angle) in [(0, s.steer_front), (5, s.steer_rear)] {
            let p = g.wheel_positions[i];
            let to_centre = Vector3::new(0.0, 1.0 / k, p.z) - p;
            let heading = Vector3::new(angle.cos(), angle.sin(), 0.0);
            assert!(heading.dot(&to_centre).abs() < 1e-12, "wheel {i}");
            // And roll at w times their distance from the centre.
            let dist = (to_centre.x.powi(2) + to_centre.y.powi(2)).sqrt();
            assert!((s.wheel_speed[i] * g.wheel_radius_m - v * k * dist).abs() < 1e-12);
        }
        assert!(s.steer_front > 0.0 && s.steer_rear < 0.0);
        // Inner (left) bogie wheels slower than the outer (right) ones.
        assert!(s.wheel_speed[1] < s.wheel_speed[2] && s.wheel_speed[3] < s.wheel_speed[4]);
    }

    #[test]
    fn refuses_non_finite_commands() {
        assert!(wheel_setpoints(&shrimp(), f64::NAN, 0.0).is_err());
        assert!(wheel_setpoints(&shrimp(), 0.1, f64::INFINITY).is_err());
    }
}
