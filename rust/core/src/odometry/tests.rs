//! The odometries against exact readings: a step, slopes, turns, the anchor and bad input.

use super::ground::{ANCHOR_WINDOW_LINKS, BOGIE_WHEELS};
use super::integrate::run;
use super::*;
use crate::rover::tests::shrimp;
use crate::rover::RoverGeometry;
use crate::Pose;
use nalgebra::{Matrix2, Matrix3};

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

/// 100 cycles of a stall: the four bogie wheels spin (the left ones faster) while the front and
/// rear wheels roll 1 mm per cycle; the body pitches by `pitch(k)` at cycle `k`, its bogie links
/// level.
fn spinning_stall(g: &RoverGeometry, pitch: impl Fn(f64) -> f64) -> Vec<Reading> {
    let r = g.wheel_radius_m;
    (0..100)
        .map(|k| {
            let k = k as f64;
            let p = pitch(k);
            let mut reading = reading(k * 0.02, 0.0, [-p; 2], p);
            reading.wheel_angle = [1e-3, 6e-3, 5e-3, 6e-3, 5e-3, 1e-3].map(|d| k * d / r);
            reading
        })
        .collect()
}

#[test]
fn spinning_bogie_wheels_are_read_through_the_front_and_rear_wheels() {
    // A stall on a slope: without the check the odometry reads 5-6 mm per cycle and a turn; with
    // it, the front and rear wheels' motion and no turn.
    let g = shrimp();
    let readings = spinning_stall(&g, |_| 0.0);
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
    let mut odo = Odometry::new(g.clone(), OdometrySettings::default(), Pose::identity()).unwrap();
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
                odo.ground.elevation[front] = 0.2;
                odo.ground.elevation[rear] = 0.2;
            }
            odo.ground.cov = [Matrix2::identity() * 1e-6; 2];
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
    let mut odo = Odometry::new(g.clone(), OdometrySettings::default(), Pose::identity()).unwrap();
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

#[test]
fn the_effective_track_divides_the_heading_change() {
    // The right wheels roll 10 % farther than the left ones on level ground: a turn, whose
    // heading change `track_scale` divides (both methods), while the distance stays.
    let g = shrimp();
    let r = g.wheel_radius_m;
    let readings: Vec<Reading> = (0..101)
        .map(|k| {
            let mut reading = reading(k as f64 * 0.02, 0.0, [0.0; 2], 0.0);
            let d = k as f64 * 1e-3 / r;
            reading.wheel_angle = [d * 1.05, d, d * 1.1, d, d * 1.1, d * 1.05];
            reading
        })
        .collect();
    for method in [Method::ThreeD, Method::Standard] {
        let run_with = |track_scale: f64| {
            let s = OdometrySettings {
                method,
                track_scale,
                ..Default::default()
            };
            let steps = run(&g, s, Pose::identity(), &readings).unwrap();
            let p = steps.last().unwrap().pose;
            (
                crate::geometry::euler_zyx_from_quat(&p.rotation).z,
                p.translation.vector.norm(),
            )
        };
        let ((yaw1, d1), (yaw2, d2)) = (run_with(1.0), run_with(2.0));
        assert!(
            yaw1 > 0.01,
            "{method:?}: the right wheels' extra rolling is a left turn: {yaw1}"
        );
        assert!(
            (yaw2 - 0.5 * yaw1).abs() < 1e-9 * yaw1.abs().max(1.0),
            "{method:?}: {yaw1} / {yaw2}"
        );
        assert!(
            (d1 - d2).abs() < 0.01 * d1,
            "{method:?}: the distance {d1} / {d2}"
        );
    }
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let s = OdometrySettings {
            track_scale: bad,
            ..Default::default()
        };
        assert!(s.validate().is_err(), "track_scale {bad} accepted");
    }
}

#[test]
fn a_step_the_slip_check_flags_keeps_the_rear_wheels_contact_angle() {
    // The stall of the test above, with the body pitching by a few milliradians as a stalled rover
    // does: every step is flagged, so the rear wheel's angle is never re-estimated from the scaled
    // motion, and stays at the level ground's 0.
    let g = shrimp();
    let readings = spinning_stall(&g, |k| 3e-3 * (0.7 * k).sin());
    let steps = run(&g, OdometrySettings::default(), Pose::identity(), &readings).unwrap();
    assert!(steps.iter().all(|s| !s.contact_updated[5]));
    let rear = steps.last().unwrap().contact_angle[5];
    assert!(rear.abs() < 1e-12, "rear wheel {rear}");
    // without the slip check the same readings do re-estimate it
    let s = OdometrySettings {
        bogie_slip_ratio: 0.0,
        ..Default::default()
    };
    let unchecked = run(&g, s, Pose::identity(), &readings).unwrap();
    assert!(unchecked.iter().any(|s| s.contact_updated[5]));
}
