//! Is the filter consistent? Windowed chi-square tests of its innovations (NIS, per sensor) and,
//! where the truth is known, of its errors (NEES).
//!
//! Over a window of `window_s` seconds, a consistent filter's summed NIS of one sensor is
//! chi-square distributed with the summed measurement dimensions as its degrees of freedom (the
//! innovations of a consistent filter are white). A window whose sum falls outside the two-sided
//! `probability` interval (0.99: the 0.5 % and 99.5 % points) is flagged: above it, the filter is
//! overconfident or the sensor is off; below it, the filter is pessimistic. Consecutive flagged
//! windows of one sensor merge into one interval.
//!
//! Two refinements keep the test honest on real logs:
//! - innovations closer than `1 / max_rate_hz` to the last one taken are skipped: at 125 Hz an
//!   IMU's innovations are correlated by its vibration and by the states that follow it, and a sum
//!   of thousands of them tests nothing but that correlation (a chi-square of 3750 degrees of
//!   freedom has its 99 % interval within 6 % of its mean);
//! - the IMU's halves and the motion constraints are tested for overconfidence only (no lower
//!   bound): their noise is a vibration variance measured in a window or a design margin (the
//!   non-holonomic constraint's sigma covers skid and bumps), which a consistent filter's
//!   innovations stay below; only their upper side says the filter is wrong.

use super::report::{Diagnostic, Sensor};

/// One tested window.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    pub sensor: Option<Sensor>,
    pub t_start: f64,
    pub t_end: f64,
    /// The summed statistic and its degrees of freedom.
    pub statistic: f64,
    pub dof: usize,
    /// The interval a consistent filter's statistic falls in with the chosen probability.
    pub lower: f64,
    pub upper: f64,
}

impl Window {
    pub fn flagged(&self) -> bool {
        self.statistic < self.lower || self.statistic > self.upper
    }
}

/// The standard normal quantile (Acklam's rational approximation, relative error < 1.2e-9).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383_577_518_672_69e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let p = p.clamp(1e-300, 1.0 - 1e-16);
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// The regularised lower incomplete gamma function `P(a, x)` (series below `a + 1`, Lentz's
/// continued fraction above; Numerical Recipes' `gammp`).
fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let ln_front = -x + a * x.ln() - ln_gamma(a);
    if x < a + 1.0 {
        let (mut term, mut sum, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..10_000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        (sum * ln_front.exp()).clamp(0.0, 1.0)
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (1.0 - ln_front.exp() * h).clamp(0.0, 1.0)
    }
}

/// `ln Gamma(x)` for `x > 0` (Lanczos, g = 7, 9 terms; relative error ~1e-15).
fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // reflection
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = G[0];
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    let t = x + 7.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The chi-square quantile with `k` degrees of freedom: the Wilson-Hilferty value refined by
/// bisection on the exact distribution function (to 1e-10 relative).
pub fn chi2_quantile(p: f64, k: usize) -> f64 {
    let k = k.max(1) as f64;
    let z = normal_quantile(p);
    let c = 2.0 / (9.0 * k);
    let guess = (k * (1.0 - c + z * c.sqrt()).powi(3)).max(1e-12);
    let cdf = |x: f64| gamma_p(0.5 * k, 0.5 * x);
    let (mut lo, mut hi) = (guess * 0.5, guess * 2.0 + 1.0);
    while cdf(lo) > p && lo > 1e-300 {
        lo *= 0.5;
    }
    while cdf(hi) < p {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if cdf(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-10 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// Windows of `window_s` over `(t, statistic, dof)` samples in time order: each window sums its
/// samples; windows without a sample are skipped.
pub fn windows(
    samples: &[(f64, f64, usize)],
    sensor: Option<Sensor>,
    window_s: f64,
    probability: f64,
) -> Vec<Window> {
    let mut out = Vec::new();
    let Some(first) = samples.first() else {
        return out;
    };
    let alpha = (1.0 - probability).clamp(1e-12, 1.0) / 2.0;
    let mut start = first.0;
    let mut sum = 0.0;
    let mut dof = 0usize;
    let mut last = first.0;
    let close = |start: f64, end: f64, sum: f64, dof: usize, out: &mut Vec<Window>| {
        if dof > 0 {
            out.push(Window {
                sensor,
                t_start: start,
                t_end: end,
                statistic: sum,
                dof,
                lower: chi2_quantile(alpha, dof),
                upper: chi2_quantile(1.0 - alpha, dof),
            });
        }
    };
    for &(t, s, d) in samples {
        if t >= start + window_s {
            close(start, last, sum, dof, &mut out);
            // the next window starts at a multiple of the window after the first sample
            start += ((t - start) / window_s).floor() * window_s;
            sum = 0.0;
            dof = 0;
        }
        sum += s;
        dof += d;
        last = t;
    }
    close(start, last, sum, dof, &mut out);
    out
}

/// Whether a sensor's NIS is tested on its upper side only (see the module doc).
pub fn one_sided(sensor: Sensor) -> bool {
    matches!(
        sensor,
        Sensor::Gyro
            | Sensor::Accel
            | Sensor::ZeroVelocity
            | Sensor::ZeroRate
            | Sensor::Nonholonomic
    )
}

/// Per-sensor NIS windows of a run's diagnostics (accepted updates only: a gated measurement did
/// not enter the estimate), each sensor thinned to at most `max_rate_hz` innovations a second.
pub fn nis_windows(
    diagnostics: &[Diagnostic],
    window_s: f64,
    probability: f64,
    max_rate_hz: f64,
) -> Vec<Window> {
    let spacing = 1.0 / max_rate_hz;
    let mut out = Vec::new();
    for sensor in Sensor::ALL {
        let mut last = f64::NEG_INFINITY;
        let mut samples: Vec<(f64, f64, usize)> = Vec::new();
        for d in diagnostics
            .iter()
            .filter(|d| d.sensor == sensor && d.accepted)
        {
            if d.t - last >= spacing - 1e-9 {
                samples.push((d.t, d.nis, usize::from(d.dim)));
                last = d.t;
            }
        }
        let mut w = windows(&samples, Some(sensor), window_s, probability);
        if one_sided(sensor) {
            for x in &mut w {
                x.lower = 0.0;
            }
        }
        out.extend(w);
    }
    out
}

/// Flagged windows merged into intervals `(sensor, start, end)`: consecutive flagged windows of
/// one sensor (no passing window of that sensor between them) are one interval.
pub fn flagged_intervals(windows: &[Window]) -> Vec<(Option<Sensor>, f64, f64)> {
    let mut out: Vec<(Option<Sensor>, f64, f64)> = Vec::new();
    let mut open: Option<(Option<Sensor>, f64, f64)> = None;
    for w in windows {
        let same = open.is_some_and(|o| o.0 == w.sensor);
        if w.flagged() {
            match open {
                Some(ref mut o) if same => o.2 = w.t_end,
                _ => {
                    if let Some(o) = open.take() {
                        out.push(o);
                    }
                    open = Some((w.sensor, w.t_start, w.t_end));
                }
            }
        } else if let Some(o) = open.take() {
            out.push(o);
        }
    }
    out.extend(open);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_match_tabulated_values() {
        assert!((normal_quantile(0.975) - 1.959964).abs() < 1e-6);
        assert!((normal_quantile(0.005) + 2.575829).abs() < 1e-6);
        // tabulated chi-square points (5 significant digits)
        for (p, k, x) in [
            (0.995, 10, 25.188),
            (0.995, 100, 140.17),
            (0.005, 10, 2.1559),
            (0.005, 1, 3.9270e-5),
            (0.999, 3, 16.266),
            (0.999, 6, 22.458),
        ] {
            let q = chi2_quantile(p, k);
            assert!(
                (q - x).abs() / x < 2e-4,
                "chi2({p}, {k}) = {q}, expected {x}"
            );
        }
    }

    #[test]
    fn consistent_innovations_pass_and_a_bias_is_flagged() {
        // NIS of 1 dof with mean 1 (consistent) for 100 s at 10 Hz, then 4x too large for 10 s
        let mut seed = 5u64;
        let mut samples = Vec::new();
        for k in 0..1100 {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0;
            let z = u * 3f64.sqrt();
            let t = k as f64 * 0.1;
            let scale = if t >= 100.0 { 4.0 } else { 1.0 };
            samples.push((t, scale * z * z, 1));
        }
        let w = windows(&samples, None, 5.0, 0.99);
        assert_eq!(w.len(), 22);
        let flagged = flagged_intervals(&w);
        assert_eq!(flagged.len(), 1, "{flagged:?}");
        assert!(flagged[0].1 >= 99.9 && flagged[0].2 > 109.0);
    }
}
