//! The quasi-static model of the chassis (paper Sect. 4, Eq. 1): `M · U = R`.
//!
//! The rover moves slowly (under 0.2 m/s), so dynamic forces are neglected and every part of the
//! chassis is in static equilibrium. Internal joint forces are eliminated by writing, for each
//! degree of freedom of the mechanism, one equation of virtual work; what is left are the
//! unknowns of interest. The paper's variant ([`Variant::Paper`], 20 unknowns):
//!
//! ```text
//! U = [T_0..T_5 | N_0..N_5 | L_front, L_rear | tau_0..tau_5]
//! ```
//!
//! traction `T_i` (along the ground tangent in the wheel's plane, forward positive), normal `N_i`
//! (along the ground normal, pushing the wheel away from the ground), lateral `L` (along the axle,
//! left positive) at the front and rear wheels only (three components there, two at the bogie
//! wheels), and the six wheel torques `tau_i` (positive rolls forward). [`Variant::Full3d`] adds a
//! lateral component at every wheel (24 unknowns). The 15 equations, in the body frame:
//!
//! ```text
//! rows 0..6    wheel i:      tau_i - r T_i = 0                    (moment about the axle)
//! rows 6..9    whole rover:  sum_i F_i = -m g_b                    (forces)
//! rows 9..12   whole rover:  sum_i c_i x F_i = -c_G x m g_b        (moments about O)
//! rows 12, 13  bogie b:      sum_{i in b} F_i . v_i = -sum m_c g_b . v_i   (virtual work of the
//!                            beam's rotation; v_i = e_y x (h_i - p_b), carriers translate)
//! row 14       fork:         F_0 . dc_0/dq = -m_f g_b . dw_0/dq - tau_spring  (virtual work of
//!                            the four-bar's one degree of freedom)
//! ```
//!
//! with `F_i = T_i t_i + N_i n_i + L_i a_i`, the contact point `c_i = w_i - r n_i`, `g_b` gravity
//! in the body frame (from roll and pitch), and the wheel frame `t_i` (tangent), `n_i` (normal),
//! `a_i = n_i x t_i` (axle) built from the wheel's contact angle and steering angle. Wheel motors
//! do no virtual work in rows 12-14: the carriers and the coupler carry their stators, and a
//! virtual motion of a joint moves each wheel rigidly with its carrier.

use super::TractionError;
use crate::odometry::fork::{front_wheel_centre, rot_y};
use crate::rover::{RoverGeometry, N_WHEELS, WHEEL_NAMES};
use nalgebra::{DMatrix, DVector, Vector3};

/// Standard gravity, m/s².
pub const GRAVITY: f64 = 9.81;

/// Number of equations of the model.
pub const N_EQUATIONS: usize = 15;

/// Which unknowns the model has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// The paper's: three force components at the front and rear wheels, two at the bogie wheels,
    /// and six torques (20 unknowns).
    Paper,
    /// Three force components at every wheel and six torques (24 unknowns).
    Full3d,
}

impl Variant {
    /// Parses `"paper" | "full3d"`.
    pub fn parse(name: &str) -> Result<Self, TractionError> {
        match name {
            "paper" => Ok(Variant::Paper),
            "full3d" => Ok(Variant::Full3d),
            other => Err(TractionError::Invalid {
                name: "variant".into(),
                expected: format!("'paper' or 'full3d', got '{other}'"),
            }),
        }
    }

    /// The name [`Variant::parse`] reads.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Paper => "paper",
            Variant::Full3d => "full3d",
        }
    }

    /// Number of unknowns.
    pub fn n_unknowns(self) -> usize {
        match self {
            Variant::Paper => 20,
            Variant::Full3d => 24,
        }
    }

    /// Column of wheel `i`'s traction.
    pub fn traction_col(self, i: usize) -> usize {
        i
    }

    /// Column of wheel `i`'s normal force.
    pub fn normal_col(self, i: usize) -> usize {
        N_WHEELS + i
    }

    /// Column of wheel `i`'s lateral force, if the variant has one.
    pub fn lateral_col(self, i: usize) -> Option<usize> {
        match (self, i) {
            (Variant::Paper, 0) => Some(12),
            (Variant::Paper, 5) => Some(13),
            (Variant::Paper, _) => None,
            (Variant::Full3d, _) => Some(12 + i),
        }
    }

    /// Column of wheel `i`'s torque.
    pub fn torque_col(self, i: usize) -> usize {
        self.n_unknowns() - N_WHEELS + i
    }
}

/// Masses of the parts that the equations need, kg, and the centre of mass at the nominal pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PartMasses {
    /// The whole rover, kg.
    pub total_kg: f64,
    /// Centre of mass of the whole rover at the nominal pose (body frame, m).
    pub centre_of_mass: Vector3<f64>,
    /// Each bogie wheel unit: the carrier and its wheel, kg (the beam's own weight acts at its
    /// pivot and does no work when it turns).
    pub carrier_kg: f64,
    /// What moves with the fork's coupler (coupler, steering yoke, front wheel), lumped at the
    /// front wheel centre, kg.
    pub fork_kg: f64,
}

impl PartMasses {
    /// The whole mass and centre of mass of `geometry`, parts massless (a coarse default).
    pub fn from_geometry(geometry: &RoverGeometry) -> Self {
        PartMasses {
            total_kg: geometry.mass_kg,
            centre_of_mass: geometry.centre_of_mass,
            carrier_kg: 0.0,
            fork_kg: 0.0,
        }
    }

    /// Checks signs and finiteness: positive total, non-negative parts, parts lighter than the whole.
    pub fn validate(&self) -> Result<(), TractionError> {
        if !(self.total_kg.is_finite() && self.total_kg > 0.0) {
            return Err(TractionError::Invalid {
                name: "masses.total_kg".into(),
                expected: format!("a finite mass > 0 kg, got {}", self.total_kg),
            });
        }
        for (name, v) in [
            ("masses.carrier_kg", self.carrier_kg),
            ("masses.fork_kg", self.fork_kg),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(TractionError::Invalid {
                    name: name.into(),
                    expected: format!("a finite mass >= 0 kg, got {v}"),
                });
            }
        }
        if 4.0 * self.carrier_kg + self.fork_kg >= self.total_kg {
            return Err(TractionError::Invalid {
                name: "masses".into(),
                expected: "four carriers and the fork lighter than the whole rover".into(),
            });
        }
        if self.centre_of_mass.iter().any(|v| !v.is_finite()) {
            return Err(TractionError::Invalid {
                name: "masses.centre_of_mass".into(),
                expected: "finite coordinates (m)".into(),
            });
        }
        Ok(())
    }
}

/// The state the model depends on (sensor readings and estimates), SI units, body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TractionState {
    /// Bogie angles [left, right], rad (rotation of the beam about body +y).
    pub bogie: [f64; 2],
    /// Fork angle (upper link about body +y), rad.
    pub fork: f64,
    /// Steering angles [front, rear], rad (positive turns the wheel to the left).
    pub steering: [f64; 2],
    /// Roll and pitch of the body (Z-Y-X Euler), rad.
    pub roll: f64,
    /// Pitch, rad.
    pub pitch: f64,
    /// Ground contact angle under each wheel, rad: elevation of the ground tangent relative to the
    /// body x axis in the wheel's plane (positive: the ground rises ahead), as 3D-Odometry reports it.
    pub contact_angle: [f64; N_WHEELS],
    /// Which wheels touch the ground; the forces of the others are zero.
    pub in_contact: [bool; N_WHEELS],
    /// Generalised force of the fork spring on the fork angle, N·m (positive pushes the fork
    /// angle up, i.e. the front wheel down).
    pub fork_spring_torque_nm: f64,
}

impl Default for TractionState {
    fn default() -> Self {
        TractionState {
            bogie: [0.0; 2],
            fork: 0.0,
            steering: [0.0; 2],
            roll: 0.0,
            pitch: 0.0,
            contact_angle: [0.0; N_WHEELS],
            in_contact: [true; N_WHEELS],
            fork_spring_torque_nm: 0.0,
        }
    }
}

impl TractionState {
    /// Checks finiteness and the ranges the model is meaningful in.
    pub fn validate(&self) -> Result<(), TractionError> {
        let scalars = self
            .bogie
            .iter()
            .chain(&self.steering)
            .chain(&self.contact_angle)
            .chain([
                &self.fork,
                &self.roll,
                &self.pitch,
                &self.fork_spring_torque_nm,
            ]);
        if scalars.clone().any(|v| !v.is_finite()) {
            return Err(TractionError::Invalid {
                name: "state".into(),
                expected: "finite joint angles, attitude, contact angles and spring torque".into(),
            });
        }
        for (i, a) in self.contact_angle.iter().enumerate() {
            if a.abs() >= std::f64::consts::FRAC_PI_2 {
                return Err(TractionError::Invalid {
                    name: format!("state.contact_angle[{}]", WHEEL_NAMES[i]),
                    expected: format!("an angle in (-pi/2, pi/2) rad, got {a}"),
                });
            }
        }
        if self.fork.abs() >= std::f64::consts::FRAC_PI_2 {
            return Err(TractionError::Invalid {
                name: "state.fork".into(),
                expected: format!("a fork angle in (-pi/2, pi/2) rad, got {}", self.fork),
            });
        }
        if self.roll.abs() >= std::f64::consts::FRAC_PI_2
            || self.pitch.abs() >= std::f64::consts::FRAC_PI_2
        {
            return Err(TractionError::Invalid {
                name: "state.roll/pitch".into(),
                expected: "attitude angles in (-pi/2, pi/2) rad".into(),
            });
        }
        Ok(())
    }
}

/// The wheel frame and contact point of one wheel (body frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelFrame {
    /// Wheel centre, m.
    pub centre: Vector3<f64>,
    /// Contact point, m.
    pub contact: Vector3<f64>,
    /// Ground tangent in the wheel's plane (forward).
    pub tangent: Vector3<f64>,
    /// Ground normal (up, into the wheel).
    pub normal: Vector3<f64>,
    /// Axle direction (left), `normal x tangent`.
    pub axle: Vector3<f64>,
}

/// `M`, `R` and what they were built from.
#[derive(Debug, Clone, PartialEq)]
pub struct QuasiStaticModel {
    /// The model matrix, 15 x n.
    pub m: DMatrix<f64>,
    /// The right-hand side, 15.
    pub r: DVector<f64>,
    /// The variant (column layout).
    pub variant: Variant,
    /// Each wheel's frame.
    pub frames: [WheelFrame; N_WHEELS],
    /// Gravity in the body frame, m/s².
    pub gravity_in_body: Vector3<f64>,
    /// The weight `m g`, N.
    pub weight_n: f64,
}

/// Rotation about +y by `a` (the sign of the joint sensors: positive lowers +x points).
/// Gravity in the body frame for Z-Y-X roll and pitch (independent of yaw).
pub fn gravity_in_body(roll: f64, pitch: f64) -> Vector3<f64> {
    // R = Rz(yaw) Ry(pitch) Rx(roll); g_b = R^T (0, 0, -g).
    let (sr, cr) = roll.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    Vector3::new(sp, -cp * sr, -cp * cr) * GRAVITY
}

/// The bogie carrier hinge of bogie wheel `i` (1..=4) at beam angle `beta`, and its pivot.
fn carrier_hinge(g: &RoverGeometry, i: usize, beta: f64) -> (Vector3<f64>, Vector3<f64>) {
    let (side, sign) = match i {
        1 => (0, 1.0),
        3 => (0, -1.0),
        2 => (1, 1.0),
        _ => (1, -1.0),
    };
    let p = g.bogie_pivots[side];
    let arm = Vector3::new(sign * g.bogie_half_length_m, 0.0, 0.0);
    (p + rot_y(arm, beta), p)
}

/// The rigid motion of the fork's coupler per unit fork angle at `q`: the velocity of a coupler
/// point `x` is `a' + gamma' e_y x (x - a)`. Returns `(a, a', gamma')`.
fn coupler_rate(
    g: &RoverGeometry,
    q: f64,
) -> Result<(Vector3<f64>, Vector3<f64>, f64), TractionError> {
    let h = 1e-6;
    let w0 = g.wheel_positions[0];
    let b0 = w0 + Vector3::new(0.05, 0.0, 0.0);
    let at = |q: f64| -> Result<(Vector3<f64>, f64), TractionError> {
        let a = front_wheel_centre(&g.fork, &w0, q);
        let b = front_wheel_centre(&g.fork, &b0, q);
        match (a, b) {
            (Some(a), Some(b)) => Ok((a, -(b.z - a.z).atan2(b.x - a.x))),
            _ => Err(TractionError::Invalid {
                name: "state.fork".into(),
                expected: format!("a fork angle within the four-bar's travel, got {q} rad"),
            }),
        }
    };
    let (a, _) = at(q)?;
    let (ap, gp) = at(q + h)?;
    let (am, gm) = at(q - h)?;
    Ok((a, (ap - am) / (2.0 * h), (gp - gm) / (2.0 * h)))
}

/// Builds `M` and `R` (Eq. 1) for `geometry`, `masses` and `state`.
pub fn quasi_static_model(
    geometry: &RoverGeometry,
    masses: &PartMasses,
    state: &TractionState,
    variant: Variant,
) -> Result<QuasiStaticModel, TractionError> {
    geometry.validate()?;
    masses.validate()?;
    model_for_valid_rover(geometry, masses, state, variant)
}

/// [`quasi_static_model`] for a geometry and masses already validated (the optimiser's, checked
/// once when it was built, not every control cycle); the state is checked.
pub(crate) fn model_for_valid_rover(
    geometry: &RoverGeometry,
    masses: &PartMasses,
    state: &TractionState,
    variant: Variant,
) -> Result<QuasiStaticModel, TractionError> {
    state.validate()?;
    let g = geometry;
    let r = g.wheel_radius_m;
    let n = variant.n_unknowns();
    let gb = gravity_in_body(state.roll, state.pitch);
    let (fork_a, fork_da, fork_dgamma) = coupler_rate(g, state.fork)?;

    // Wheel centres at the current joint angles.
    let mut centres = g.wheel_positions;
    for (i, c) in centres.iter_mut().enumerate().take(5).skip(1) {
        let beta = state.bogie[if i == 1 || i == 3 { 0 } else { 1 }];
        let (h, _) = carrier_hinge(g, i, beta);
        let (h0, _) = carrier_hinge(g, i, 0.0);
        *c = g.wheel_positions[i] + (h - h0);
    }
    centres[0] = fork_a;

    let mut frames = [WheelFrame {
        centre: Vector3::zeros(),
        contact: Vector3::zeros(),
        tangent: Vector3::x(),
        normal: Vector3::z(),
        axle: Vector3::y(),
    }; N_WHEELS];
    for i in 0..N_WHEELS {
        let psi = match i {
            0 => state.steering[0],
            5 => state.steering[1],
            _ => 0.0,
        };
        let heading = Vector3::new(psi.cos(), psi.sin(), 0.0);
        let (sa, ca) = state.contact_angle[i].sin_cos();
        let tangent = heading * ca + Vector3::z() * sa;
        let normal = -heading * sa + Vector3::z() * ca;
        let axle = normal.cross(&tangent);
        frames[i] = WheelFrame {
            centre: centres[i],
            contact: centres[i] - normal * r,
            tangent,
            normal,
            axle,
        };
    }

    // The centre of mass moves with the carriers and the fork.
    let mut com_shift = (fork_a - g.wheel_positions[0]) * masses.fork_kg;
    for (i, c) in centres.iter().enumerate().take(5).skip(1) {
        com_shift += (c - g.wheel_positions[i]) * masses.carrier_kg;
    }
    let com = masses.centre_of_mass + com_shift / masses.total_kg;
    let weight = masses.total_kg * gb;

    let mut m = DMatrix::zeros(N_EQUATIONS, n);
    let mut rhs = DVector::zeros(N_EQUATIONS);
    // Columns of the force components of wheel i with their directions.
    let components = |i: usize| {
        let f = &frames[i];
        let mut out = vec![
            (variant.traction_col(i), f.tangent),
            (variant.normal_col(i), f.normal),
        ];
        if let Some(c) = variant.lateral_col(i) {
            out.push((c, f.axle));
        }
        out
    };
    for i in 0..N_WHEELS {
        // Rows 0..6: tau_i = r T_i.
        m[(i, variant.torque_col(i))] = 1.0;
        m[(i, variant.traction_col(i))] = -r;
        for (col, dir) in components(i) {
            // Rows 6..12: forces and moments about O of the whole rover.
            let moment = frames[i].contact.cross(&dir);
            for k in 0..3 {
                m[(6 + k, col)] += dir[k];
                m[(9 + k, col)] += moment[k];
            }
        }
    }
    let moment_g = com.cross(&weight);
    for k in 0..3 {
        rhs[6 + k] = -weight[k];
        rhs[9 + k] = -moment_g[k];
    }
    // Rows 12, 13: each bogie's rotation.
    for (row, wheels) in [(12, [1, 3]), (13, [2, 4])] {
        for i in wheels {
            let beta = state.bogie[row - 12];
            let (h, p) = carrier_hinge(g, i, beta);
            let v = Vector3::y().cross(&(h - p));
            for (col, dir) in components(i) {
                m[(row, col)] += dir.dot(&v);
            }
            rhs[row] -= masses.carrier_kg * gb.dot(&v);
        }
    }
    // Row 14: the fork's one degree of freedom.
    let rate = |x: &Vector3<f64>| fork_da + Vector3::y().cross(&(x - fork_a)) * fork_dgamma;
    let dc = rate(&frames[0].contact);
    for (col, dir) in components(0) {
        m[(14, col)] += dir.dot(&dc);
    }
    rhs[14] = -masses.fork_kg * gb.dot(&fork_da) - state.fork_spring_torque_nm;

    Ok(QuasiStaticModel {
        m,
        r: rhs,
        variant,
        frames,
        gravity_in_body: gb,
        weight_n: masses.total_kg * GRAVITY,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rover::tests::shrimp;

    fn masses() -> PartMasses {
        let g = shrimp();
        PartMasses {
            carrier_kg: 0.45,
            fork_kg: 0.5,
            ..PartMasses::from_geometry(&g)
        }
    }

    #[test]
    fn shapes_and_wheel_rows() {
        let g = shrimp();
        for variant in [Variant::Paper, Variant::Full3d] {
            let model =
                quasi_static_model(&g, &masses(), &TractionState::default(), variant).unwrap();
            assert_eq!(model.m.shape(), (15, variant.n_unknowns()));
            assert_eq!(model.r.len(), 15);
            assert!(model.m.iter().all(|v| v.is_finite()));
            // Flat and level: the weight is carried along +z, no torque is needed at rest.
            assert!((model.r[8] - g.mass_kg * GRAVITY).abs() < 1e-9);
        }
    }

    #[test]
    fn gravity_in_body_matches_the_rotation() {
        let (roll, pitch) = (0.2, -0.3);
        let q = crate::geometry::quat_from_euler_zyx(roll, pitch, 0.7);
        let expected = q.inverse() * Vector3::new(0.0, 0.0, -GRAVITY);
        assert!((gravity_in_body(roll, pitch) - expected).norm() < 1e-12);
    }

    #[test]
    fn a_level_static_solution_satisfies_the_model() {
        // On flat ground, vertical forces alone: the moment rows fix the load distribution up to
        // the null space; check that one physical distribution satisfies every row.
        let g = shrimp();
        let ms = PartMasses {
            carrier_kg: 0.0,
            fork_kg: 0.0,
            ..PartMasses::from_geometry(&g)
        };
        let model = quasi_static_model(&g, &ms, &TractionState::default(), Variant::Paper).unwrap();
        // Bogie rows force equal normal forces on each bogie's two wheels; the fork row (no spring,
        // no traction) forces N_front = 0 unless the spring holds it: put the load on the bogies and
        // the rear wheel so that moments about O balance.
        let w = g.mass_kg * GRAVITY;
        let xg = g.centre_of_mass.x;
        let xr = g.wheel_positions[5].x;
        let xb = 0.5 * (g.wheel_positions[1].x + g.wheel_positions[3].x);
        // n_rear * xr + n_bogies * xb = w * xg, n_rear + n_bogies = w.
        let n_rear = w * (xg - xb) / (xr - xb);
        let n_b = (w - n_rear) / 4.0;
        let mut u = DVector::zeros(20);
        for i in 1..5 {
            u[Variant::Paper.normal_col(i)] = n_b;
        }
        u[Variant::Paper.normal_col(5)] = n_rear;
        let res = &model.m * &u - &model.r;
        assert!(res.amax() < 1e-9 * w, "residual {res}");
    }

    #[test]
    fn bad_states_are_refused_by_name() {
        let g = shrimp();
        let s = TractionState {
            pitch: f64::NAN,
            ..Default::default()
        };
        assert!(quasi_static_model(&g, &masses(), &s, Variant::Paper).is_err());
        let mut s = TractionState::default();
        s.contact_angle[2] = 2.0;
        let e = quasi_static_model(&g, &masses(), &s, Variant::Paper).unwrap_err();
        assert!(e.to_string().contains("front_right"), "{e}");
        let mut ms = masses();
        ms.total_kg = -1.0;
        let e = quasi_static_model(&g, &ms, &TractionState::default(), Variant::Paper).unwrap_err();
        assert!(e.to_string().contains("total_kg"));
        let s = TractionState {
            fork: 2.0,
            ..Default::default()
        };
        assert!(quasi_static_model(&g, &masses(), &s, Variant::Paper).is_err());
        assert!(Variant::parse("planar").is_err());
    }
}
