//! The wheels' ground contacts as a physics engine reports them (the simulator's truth), summed per
//! wheel: the normal force, the contact point and normal, and how far apart a wheel's contact
//! normals are (a wheel at a step's foot touches the ground and the face at once).
//!
//! One pass over the K contacts (the simulator's control cycle called this every 20 ms of
//! simulated time; in numpy it was a fifth of the cycle's Python time).

use super::N_WHEELS;

/// Per wheel, over its contacts.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactSummary {
    /// Sum of the normal forces, N.
    pub force: [f64; N_WHEELS],
    /// The normal-force-weighted mean contact point; the plain mean where the wheel carries no
    /// force; zero without a contact.
    pub point: [[f64; 3]; N_WHEELS],
    /// The normal-force-weighted mean normal (the plain mean without force), unit length; zero
    /// without a contact or where the normals cancel.
    pub normal: [[f64; 3]; N_WHEELS],
    /// Number of contacts.
    pub count: [usize; N_WHEELS],
    /// The largest angle between two of the wheel's contact normals, rad (0 with one contact).
    pub spread: [f64; N_WHEELS],
}

/// Why the contacts cannot be summed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ContactError {
    #[error("{what}: expected {expected} rows (one per contact), got {got}")]
    Length {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("wheel[{index}]: expected a wheel index below {N_WHEELS}, got {got}")]
    Wheel { index: usize, got: usize },
    #[error("{what}[{index}]: expected finite values")]
    NonFinite { what: &'static str, index: usize },
}

/// A force below this (N) is no load: the point and normal are the contacts' plain means.
pub const LOADED_N: f64 = 1e-6;

fn add(a: &mut [f64; 3], b: &[f64; 3], w: f64) {
    for k in 0..3 {
        a[k] += w * b[k];
    }
}

/// Sums `K` contacts per wheel: `wheel[k]` the wheel of contact `k`, `point[k]` its position and
/// `normal[k]` its unit normal from the ground to the wheel (world frame), `normal_force[k]` its
/// normal force (N, >= 0).
pub fn contact_summary(
    wheel: &[usize],
    point: &[[f64; 3]],
    normal: &[[f64; 3]],
    normal_force: &[f64],
) -> Result<ContactSummary, ContactError> {
    let k = wheel.len();
    for (what, got) in [
        ("point", point.len()),
        ("normal", normal.len()),
        ("normal_force", normal_force.len()),
    ] {
        if got != k {
            return Err(ContactError::Length {
                what,
                expected: k,
                got,
            });
        }
    }
    let mut force = [0.0; N_WHEELS];
    let mut weighted_point = [[0.0; 3]; N_WHEELS];
    let mut weighted_normal = [[0.0; 3]; N_WHEELS];
    let mut plain_point = [[0.0; 3]; N_WHEELS];
    let mut plain_normal = [[0.0; 3]; N_WHEELS];
    let mut count = [0usize; N_WHEELS];
    let mut lowest_cos = [1.0f64; N_WHEELS];
    for i in 0..k {
        let w = wheel[i];
        if w >= N_WHEELS {
            return Err(ContactError::Wheel { index: i, got: w });
        }
        if !point[i].iter().all(|v| v.is_finite()) {
            return Err(ContactError::NonFinite {
                what: "point",
                index: i,
            });
        }
        if !normal[i].iter().all(|v| v.is_finite()) {
            return Err(ContactError::NonFinite {
                what: "normal",
                index: i,
            });
        }
        let f = normal_force[i];
        if !f.is_finite() {
            return Err(ContactError::NonFinite {
                what: "normal_force",
                index: i,
            });
        }
        force[w] += f;
        add(&mut weighted_point[w], &point[i], f);
        add(&mut weighted_normal[w], &normal[i], f);
        add(&mut plain_point[w], &point[i], 1.0);
        add(&mut plain_normal[w], &normal[i], 1.0);
        count[w] += 1;
        // the widest pair of this wheel's normals so far
        for j in 0..i {
            if wheel[j] == w {
                let c: f64 = (0..3).map(|a| normal[i][a] * normal[j][a]).sum();
                lowest_cos[w] = lowest_cos[w].min(c);
            }
        }
    }
    let mut out = ContactSummary {
        force,
        point: [[0.0; 3]; N_WHEELS],
        normal: [[0.0; 3]; N_WHEELS],
        count,
        spread: [0.0; N_WHEELS],
    };
    for w in 0..N_WHEELS {
        if count[w] == 0 {
            continue;
        }
        let loaded = force[w] > LOADED_N;
        let (p, n, s) = if loaded {
            (weighted_point[w], weighted_normal[w], 1.0 / force[w])
        } else {
            (plain_point[w], plain_normal[w], 1.0 / count[w] as f64)
        };
        out.point[w] = [p[0] * s, p[1] * s, p[2] * s];
        let norm = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if norm > 0.0 {
            out.normal[w] = [n[0] / norm, n[1] / norm, n[2] / norm];
        }
        if count[w] > 1 {
            out.spread[w] = lowest_cos[w].clamp(-1.0, 1.0).acos();
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wheel_on_two_surfaces_is_weighted_by_force_and_reports_their_angle() {
        // wheel 2 on the ground (30 N, normal up) and on a face (10 N, normal backwards)
        let s = contact_summary(
            &[2, 2, 5],
            &[[1.0, 0.0, 0.0], [1.1, 0.0, 0.05], [0.0, 0.0, 0.0]],
            &[[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
            &[30.0, 10.0, 0.0],
        )
        .unwrap();
        assert_eq!(s.count, [0, 0, 2, 0, 0, 1]);
        assert_eq!(s.force[2], 40.0);
        assert!((s.point[2][0] - 1.025).abs() < 1e-12 && (s.point[2][2] - 0.0125).abs() < 1e-12);
        let n = s.normal[2];
        assert!(
            (n[0] + 10.0 / 1000f64.sqrt()).abs() < 1e-12
                && (n[2] - 30.0 / 1000f64.sqrt()).abs() < 1e-12
        );
        assert!((s.spread[2] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // an unloaded contact: plain means, no spread with one contact
        assert_eq!(s.normal[5], [0.0, 0.0, 1.0]);
        assert_eq!(s.spread[5], 0.0);
        assert_eq!(s.point[0], [0.0; 3]);
    }

    #[test]
    fn bad_contacts_are_named() {
        let e = contact_summary(&[6], &[[0.0; 3]], &[[0.0, 0.0, 1.0]], &[1.0]).unwrap_err();
        assert!(matches!(e, ContactError::Wheel { index: 0, got: 6 }));
        let e =
            contact_summary(&[0], &[[f64::NAN, 0.0, 0.0]], &[[0.0, 0.0, 1.0]], &[1.0]).unwrap_err();
        assert!(e.to_string().starts_with("point[0]"));
        let e = contact_summary(&[0, 1], &[[0.0; 3]], &[[0.0; 3]; 2], &[1.0; 2]).unwrap_err();
        assert!(matches!(e, ContactError::Length { what: "point", .. }));
    }
}
