//! What a log says before the filter starts: a static alignment from a still start (gyro biases,
//! roll and pitch), the start heading from a GNSS course over ground, and the offset between the
//! IMU's clock and the fixes' clock.
//!
//! All three assume a ground rover: it starts at rest, and it drives forwards along its body x axis
//! (the course over ground is then its heading, to the sideslip).

use super::state::euler_rate_matrix;
use crate::geometry::wrap_angle;
use nalgebra::Vector3;

/// A static alignment: the still prefix of a log and what it tells.
#[derive(Debug, Clone, PartialEq)]
pub struct Alignment {
    /// The still prefix: its first and last sample times (s) and its number of samples.
    pub t_start: f64,
    pub t_end: f64,
    pub samples: usize,
    /// The gyro mean over the prefix (body frame, rad/s): the turn-on bias.
    pub gyro_bias: Vector3<f64>,
    /// The gyro's and the accelerometer's standard deviations over the prefix (body frame).
    pub gyro_std: Vector3<f64>,
    pub accel_std: Vector3<f64>,
    /// Roll and pitch of the body from the mean specific force (rad), and that mean's norm (m/s²).
    pub roll: f64,
    pub pitch: f64,
    pub gravity: f64,
}

/// Mean and per-axis variance of `v[a..b]`.
fn window_stats(v: &[Vector3<f64>], a: usize, b: usize) -> (Vector3<f64>, Vector3<f64>) {
    let n = (b - a) as f64;
    let mean = v[a..b].iter().sum::<Vector3<f64>>() / n;
    let var = v[a..b]
        .iter()
        .map(|x| (x - mean).component_mul(&(x - mean)))
        .sum::<Vector3<f64>>()
        / (n - 1.0).max(1.0);
    (mean, var)
}

/// The still prefix of an IMU stream (body frame) and its alignment, or `None` if the log does not
/// start still for at least `min_s`.
///
/// The prefix grows window by window (`window_s` each) while every window's mean gyro rate and
/// mean specific force agree with the prefix's so far: `sum (m_w - m_p)² / (s_w²/n_w + s_p²/n_p)`
/// below the chi-square `probability` point with 3 degrees of freedom, for each sensor, with the
/// variances measured in the windows themselves. A test of the means, with the noise taken from
/// the data, holds where the vibration changes (a MAV's propellers spinning up on the ground: 0.01
/// to 0.1 rad/s within its still start), which a test against fixed sigmas does not; at rest the
/// means are the biases and gravity, and any rotation or acceleration moves them. It ends at the
/// first window that disagrees or at `max_s`. A gyro mean above `max_bias` (rad/s) is a turn, not a
/// bias: no alignment (a steady turn slower than that is indistinguishable from a bias).
#[allow(clippy::too_many_arguments)]
pub fn static_alignment(
    t: &[f64],
    gyro: &[Vector3<f64>],
    accel: &[Vector3<f64>],
    window_s: f64,
    min_s: f64,
    max_s: f64,
    max_bias: f64,
    probability: f64,
) -> Option<Alignment> {
    let n = t.len().min(gyro.len()).min(accel.len());
    if n < 4 {
        return None;
    }
    let threshold = super::monitor::chi2_quantile(probability, 3);
    let disagree = |a: (Vector3<f64>, Vector3<f64>, f64), b: (Vector3<f64>, Vector3<f64>, f64)| {
        let d = a.0 - b.0;
        let s = a.1 / a.2 + b.1 / b.2;
        (0..3).map(|i| d[i] * d[i] / s[i].max(1e-30)).sum::<f64>() > threshold
    };
    let mut end = 0usize; // the prefix is [0, end)
    let mut start = 0usize;
    while start < n {
        let mut stop = start;
        while stop < n && t[stop] - t[start] < window_s {
            stop += 1;
        }
        if stop - start < 2 || t[stop - 1] - t[0] > max_s {
            break;
        }
        if end > 0 {
            let (wg, vg) = window_stats(gyro, start, stop);
            let (wa, va) = window_stats(accel, start, stop);
            let (pg, pvg) = window_stats(gyro, 0, end);
            let (pa, pva) = window_stats(accel, 0, end);
            let (nw, np) = ((stop - start) as f64, end as f64);
            if disagree((wg, vg, nw), (pg, pvg, np)) || disagree((wa, va, nw), (pa, pva, np)) {
                break;
            }
        }
        end = stop;
        start = stop;
    }
    if end < 2 || t[end - 1] - t[0] < min_s {
        return None;
    }
    let (g, gv) = window_stats(gyro, 0, end);
    let (a, av) = window_stats(accel, 0, end);
    if g.norm() > max_bias {
        return None;
    }
    Some(Alignment {
        t_start: t[0],
        t_end: t[end - 1],
        samples: end,
        gyro_bias: g,
        gyro_std: gv.map(f64::sqrt),
        accel_std: av.map(f64::sqrt),
        roll: a.y.atan2(a.z),
        pitch: (-a.x).atan2(a.y.hypot(a.z)),
        gravity: a.norm(),
    })
}

/// The heading integrated from the gyros (body frame, bias removed) at constant roll and pitch, at
/// every IMU time, starting from 0 at `t[0]` (trapezoidal).
pub fn integrated_heading(
    t: &[f64],
    gyro: &[Vector3<f64>],
    bias: &Vector3<f64>,
    roll: f64,
    pitch: f64,
) -> Vec<f64> {
    let e = euler_rate_matrix(&Vector3::new(roll, pitch, 0.0));
    let rate = |k: usize| (e * (gyro[k] - bias)).z;
    let mut out = Vec::with_capacity(t.len());
    let mut psi = 0.0;
    for k in 0..t.len() {
        if k > 0 {
            psi += 0.5 * (rate(k) + rate(k - 1)) * (t[k] - t[k - 1]);
        }
        out.push(psi);
    }
    out
}

/// The mean of the angles `psi` at times `ts` within `[a, b]` (circular), or `None`.
fn mean_heading(ts: &[f64], psi: &[f64], a: f64, b: f64) -> Option<f64> {
    let lo = ts.partition_point(|&t| t < a);
    let hi = ts.partition_point(|&t| t <= b);
    if hi <= lo {
        return None;
    }
    let (s, c) = psi[lo..hi]
        .iter()
        .fold((0.0, 0.0), |(s, c), p| (s + p.sin(), c + p.cos()));
    Some(s.atan2(c))
}

/// Chords between consecutive fixes along which the rover drove: `(t_a, t_b, course)` with the
/// course `atan2(d_north, d_east)` (rad, from east, counter-clockwise; the world is ENU), where the
/// chord is at least `min_length` m and its speed at least `min_speed` m/s.
pub fn course_chords(
    fix_t: &[f64],
    fix_p: &[[f64; 3]],
    min_speed: f64,
    min_length: f64,
) -> Vec<(f64, f64, f64)> {
    let mut out = Vec::new();
    for k in 1..fix_t.len().min(fix_p.len()) {
        let (de, dn) = (fix_p[k][0] - fix_p[k - 1][0], fix_p[k][1] - fix_p[k - 1][1]);
        let len = de.hypot(dn);
        let dt = fix_t[k] - fix_t[k - 1];
        if dt > 0.0 && len >= min_length && len / dt >= min_speed {
            out.push((fix_t[k - 1], fix_t[k], dn.atan2(de)));
        }
    }
    out
}

/// The start heading from the first course over ground: `(yaw at t[0], its standard deviation)`
/// in rad. `psi` is [`integrated_heading`] at the IMU times `t`; the chord's course is the mean
/// heading over the chord, so the yaw at `t[0]` is the course minus the mean integrated heading
/// over it. The standard deviation adds the course's own (`sqrt 2 fix_sigma / length`), the turn
/// within the chord (`|turn| / sqrt 12`) and a 1° allowance for sideslip and mounting.
pub fn heading_from_course(
    t: &[f64],
    psi: &[f64],
    chords: &[(f64, f64, f64)],
    fix_sigma: f64,
    fix_t: &[f64],
    fix_p: &[[f64; 3]],
) -> Option<(f64, f64)> {
    for &(a, b, course) in chords {
        if a < t[0] {
            continue;
        }
        let Some(mean) = mean_heading(t, psi, a, b) else {
            continue;
        };
        let ia = fix_t.iter().position(|&x| x == a)?;
        let length = (fix_p[ia + 1][0] - fix_p[ia][0]).hypot(fix_p[ia + 1][1] - fix_p[ia][1]);
        let at = |x: f64| {
            let k = t.partition_point(|&s| s < x).min(t.len() - 1);
            psi[k]
        };
        let turn = at(b) - at(a);
        let sigma = ((2f64.sqrt() * fix_sigma / length).powi(2)
            + turn * turn / 12.0
            + 1f64.to_radians().powi(2))
        .sqrt();
        return Some((wrap_angle(course - mean), sigma));
    }
    None
}

/// The offset `d` (s) such that the fixes' time is the IMU's time plus `d`, from where the
/// integrated heading best follows the course over ground, searched over `[lo, hi]` in steps of
/// `step` and refined by a parabola through the best three; with the circular RMS (rad) of the
/// course minus heading at that offset. `None` with fewer than 3 chords.
pub fn clock_offset(
    t: &[f64],
    psi: &[f64],
    chords: &[(f64, f64, f64)],
    lo: f64,
    hi: f64,
    step: f64,
) -> Option<(f64, f64)> {
    let cost = |d: f64| -> Option<f64> {
        let diffs: Vec<f64> = chords
            .iter()
            .filter_map(|&(a, b, c)| mean_heading(t, psi, a - d, b - d).map(|m| c - m))
            .collect();
        if diffs.len() < 3 {
            return None;
        }
        let (s, c) = diffs
            .iter()
            .fold((0.0, 0.0), |(s, c), x| (s + x.sin(), c + x.cos()));
        let centre = s.atan2(c);
        let ms = diffs
            .iter()
            .map(|x| wrap_angle(x - centre).powi(2))
            .sum::<f64>()
            / diffs.len() as f64;
        Some(ms.sqrt())
    };
    if !(lo.is_finite() && hi.is_finite() && step > 0.0 && hi > lo) {
        return None;
    }
    let steps = ((hi - lo) / step).floor() as usize;
    let grid: Vec<(f64, f64)> = (0..=steps)
        .filter_map(|i| {
            let d = lo + i as f64 * step;
            cost(d).map(|c| (d, c))
        })
        .collect();
    let (k, &(d, c)) = grid
        .iter()
        .enumerate()
        .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1))?;
    if k == 0 || k + 1 == grid.len() {
        return Some((d, c));
    }
    let (c0, c2) = (grid[k - 1].1, grid[k + 1].1);
    let den = c0 - 2.0 * c + c2;
    let shift = if den > 0.0 {
        0.5 * (c0 - c2) / den
    } else {
        0.0
    };
    let best = d + shift.clamp(-1.0, 1.0) * step;
    Some((best, cost(best).unwrap_or(c)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0) * 3f64.sqrt()
    }

    type Log = (Vec<f64>, Vec<Vector3<f64>>, Vec<Vector3<f64>>, Vector3<f64>);

    /// 5 s at rest tilted by (0.02, -0.03), a gyro bias, then a turn at 0.2 rad/s: times, gyro,
    /// accelerometer and the bias.
    fn log() -> Log {
        let mut seed = 9;
        let bias = Vector3::new(2e-3, -1e-3, 5e-4);
        let (roll, pitch) = (0.02f64, -0.03f64);
        let g = Vector3::new(
            -9.81 * pitch.sin(),
            9.81 * pitch.cos() * roll.sin(),
            9.81 * pitch.cos() * roll.cos(),
        );
        let (mut t, mut gy, mut ac) = (Vec::new(), Vec::new(), Vec::new());
        for k in 0..1000 {
            let tk = k as f64 * 0.01;
            let rate = if tk >= 5.0 { 0.2 } else { 0.0 };
            let n3 = |s: &mut u64, sig: f64| Vector3::new(noise(s), noise(s), noise(s)) * sig;
            t.push(tk);
            gy.push(bias + Vector3::new(0.0, 0.0, rate) + n3(&mut seed, 0.003));
            ac.push(g + n3(&mut seed, 0.05));
        }
        (t, gy, ac, bias)
    }

    #[test]
    fn a_still_start_gives_the_biases_and_the_tilt() {
        let (t, gy, ac, bias) = log();
        let a = static_alignment(&t, &gy, &ac, 0.3, 1.0, 60.0, 0.1, 0.999).unwrap();
        assert!(a.t_end > 4.8 && a.t_end < 5.1, "prefix ends at {}", a.t_end);
        // 500 samples of 3e-3 rad/s noise: 1.3e-4 per axis
        assert!((a.gyro_bias - bias).norm() < 6e-4, "{:?}", a.gyro_bias);
        assert!((a.roll - 0.02).abs() < 2e-3 && (a.pitch + 0.03).abs() < 2e-3);
        // a log that starts turning faster than any gyro bias has no static alignment (a steady
        // turn slower than `max_bias` would be indistinguishable from a bias)
        assert!(static_alignment(
            &t[500..],
            &gy[500..],
            &ac[500..],
            0.3,
            1.0,
            60.0,
            0.1,
            0.999
        )
        .is_none());
    }

    #[test]
    fn the_course_gives_the_heading_and_the_clock_offset() {
        // a rover at 0.2 m/s whose turn rate varies (a constant turn would not show a time shift),
        // heading 0.7 rad at t = 0; fixes every 3 s on a clock 2.5 s ahead of the IMU's
        let (v, psi0, offset, dt) = (0.2f64, 0.7f64, 2.5f64, 0.01f64);
        let rate = |s: f64| 0.08 * (0.07 * s).sin();
        let t: Vec<f64> = (0..15000).map(|k| k as f64 * dt).collect();
        let gyro: Vec<Vector3<f64>> = t.iter().map(|&s| Vector3::new(0.0, 0.0, rate(s))).collect();
        // the true path, integrated finely from t = -5 s
        let (mut p, mut h, mut s) = (
            [0.0f64; 3],
            psi0 + 0.08 / 0.07 * (1.0 - (0.07f64 * -5.0).cos()),
            -5.0,
        );
        let mut path = Vec::new();
        while s < 150.0 {
            path.push((s, p));
            let hm = h + 0.5 * rate(s) * 1e-3;
            p[0] += v * hm.cos() * 1e-3;
            p[1] += v * hm.sin() * 1e-3;
            h += rate(s + 0.5e-3) * 1e-3;
            s += 1e-3;
        }
        let at = |x: f64| path[((x + 5.0) / 1e-3).round() as usize].1;
        let fix_t: Vec<f64> = (1..47).map(|k| k as f64 * 3.0).collect();
        let fix_p: Vec<[f64; 3]> = fix_t.iter().map(|&tf| at(tf - offset)).collect();
        let psi = integrated_heading(&t, &gyro, &Vector3::zeros(), 0.0, 0.0);
        let chords = course_chords(&fix_t, &fix_p, 0.05, 0.2);
        let (d, rms) = clock_offset(&t, &psi, &chords, -5.0, 5.0, 0.1).unwrap();
        assert!(
            (d - offset).abs() < 0.05 && rms < 0.01,
            "offset {d}, rms {rms}"
        );
        let shifted: Vec<f64> = fix_t.iter().map(|x| x - d).collect();
        let chords = course_chords(&shifted, &fix_p, 0.05, 0.2);
        let (yaw, sigma) = heading_from_course(&t, &psi, &chords, 0.01, &shifted, &fix_p).unwrap();
        assert!((yaw - psi0).abs() < 5e-3, "yaw {yaw}");
        assert!(sigma > 0.02 && sigma < 0.1, "sigma {sigma}");
    }
}
