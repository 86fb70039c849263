//! The filter's dense kernels over columns padded to 32 entries: the Cholesky factor and the
//! inverse of a symmetric positive definite matrix, the prediction's sandwich `F P F^T + Q` with a
//! sparse `F`, and an update's `P H^T` and gain corrections; each an axpy over whole columns, which
//! vectorises, compiled twice (with AVX2 and FMA where the CPU has them, chosen at run time).

// The kernels index matrix entries by row and column as the algebra does.
#![allow(clippy::needless_range_loop)]

use super::transition::Transition;
use super::{Mat, N};
use nalgebra::DMatrix;

/// A column padded to 32 entries (four lanes of four), its last two always zero.
pub(super) const NP: usize = 32;
pub(super) type Col = [f64; NP];
pub(super) type Cols = [Col; N];

/// `y += a * x` over whole (padded) columns, four lanes at a time, which the compiler turns into
/// vector instructions; with `FMA` as fused multiply-adds (only where the CPU has them: in
/// software they are slow).
#[inline(always)]
fn axpy<const FMA: bool>(y: &mut Col, a: f64, x: &Col) {
    axpy_from::<FMA>(y, a, x, 0);
}

/// [`axpy`] from lane group `from` (entries `4 from ..`) on: where both columns are zero above it.
#[inline(always)]
fn axpy_from<const FMA: bool>(y: &mut Col, a: f64, x: &Col, from: usize) {
    // a local copy: the compiler then knows `x` and `y` apart and vectorises (it did not for the
    // forward substitution, where both live in the caller's frame)
    let x = *x;
    let lo = 4 * from.min(NP / 4);
    for (yc, xc) in y[lo..].chunks_exact_mut(4).zip(x[lo..].chunks_exact(4)) {
        for k in 0..4 {
            yc[k] = if FMA {
                a.mul_add(xc[k], yc[k])
            } else {
                yc[k] + a * xc[k]
            };
        }
    }
}

/// Cholesky factor `L` of a symmetric positive definite `a` (columns), in place, the upper triangle
/// set to zero. Right-looking: every step an axpy over whole columns (the part above the diagonal
/// takes garbage that is zeroed at the end; it is never read).
#[inline(always)]
fn cholesky_kernel<const FMA: bool>(c: &mut Cols) -> bool {
    for j in 0..N {
        let d = c[j][j];
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        let inv = 1.0 / d;
        for v in c[j].iter_mut() {
            *v *= inv;
        }
        c[j][j] = d;
        let (head, tail) = c.split_at_mut(j + 1);
        let col_j = &head[j];
        for (kk, col_k) in tail.iter_mut().enumerate() {
            let lkj = col_j[j + 1 + kk];
            if lkj != 0.0 {
                // only rows >= k of column k are read again (the lower triangle)
                axpy_from::<FMA>(col_k, -lkj, col_j, (j + 1 + kk) / 4);
            }
        }
    }
    for (j, col) in c.iter_mut().enumerate() {
        col[..j].fill(0.0);
    }
    true
}

/// `A^-1` of the symmetric positive definite `a` (columns), through its Cholesky factor: `W = L^-1`
/// by forward substitution, then `A^-1 = W^T W`; every inner loop an axpy over whole columns.
#[inline(always)]
fn spd_inverse_kernel<const FMA: bool>(a: &Cols, out: &mut Cols) -> bool {
    let mut l = *a;
    if !cholesky_kernel::<FMA>(&mut l) {
        return false;
    }
    // column j of W: L w = e_j; W^T kept too (its column k is row k of W)
    let mut wt = [[0.0; NP]; N];
    for j in 0..N {
        let mut col = [0.0; NP];
        col[j] = 1.0;
        for k in j..N {
            let wk = col[k] / l[k][k];
            if wk != 0.0 {
                axpy::<FMA>(&mut col, -wk, &l[k]);
            }
            col[k] = wk;
        }
        for k in j..N {
            wt[k][j] = col[k];
        }
    }
    // column j of A^-1 = sum over k >= j of W[k, j] * (row k of W)
    for j in 0..N {
        let mut acc = [0.0; NP];
        for k in j..N {
            let wkj = wt[k][j];
            if wkj != 0.0 {
                axpy::<FMA>(&mut acc, wkj, &wt[k]);
            }
        }
        out[j] = acc;
    }
    let mut sum = 0.0;
    for j in 0..N {
        for i in 0..j {
            let v = 0.5 * (out[j][i] + out[i][j]);
            out[j][i] = v;
            out[i][j] = v;
        }
        sum += out[j][j];
    }
    sum.is_finite()
}

fn to_cols(m: &Mat) -> Cols {
    let mut c = [[0.0; NP]; N];
    for (j, col) in c.iter_mut().enumerate() {
        col[..N].copy_from_slice(&m.as_slice()[j * N..j * N + N]);
    }
    c
}

pub(super) fn cols_to_dmatrix(c: &Cols) -> DMatrix<f64> {
    DMatrix::from_fn(N, N, |i, j| c[j][i])
}

pub(super) fn symmetrise(c: &mut Cols) {
    for j in 0..N {
        for i in 0..j {
            let v = 0.5 * (c[j][i] + c[i][j]);
            c[j][i] = v;
            c[i][j] = v;
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn spd_inverse_avx2(a: &Cols, out: &mut Cols) -> bool {
    spd_inverse_kernel::<true>(a, out)
}

fn has_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// `out = a^-1` for a symmetric positive definite `a`; false if it is not (or not finite).
pub(super) fn spd_inverse_cols(a: &Cols, out: &mut Cols) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        if has_fma() {
            // SAFETY: the CPU has the features the function is compiled for (checked just above).
            return unsafe { spd_inverse_avx2(a, out) };
        }
    }
    spd_inverse_kernel::<false>(a, out)
}

/// `A^-1` of a symmetric positive definite `A` (through its Cholesky factor), symmetric; `None` if
/// `A` is not positive definite or not finite.
pub fn spd_inverse(a: &Mat) -> Option<Mat> {
    let cols = to_cols(a);
    let mut out = [[0.0; NP]; N];
    spd_inverse_cols(&cols, &mut out).then(|| Mat::from_fn(|i, j| out[j][i]))
}

/// `P- = F P F^T` (+ the diagonal `q`), by two passes of axpys over whole columns: `B = P F^T`
/// column by column (`B[:, i] = sum_j F[i, j] P[:, j]`), then `P- = F B`, whose column `k` is
/// `sum_j F[k, j] B^T[:, j]`.
#[inline(always)]
fn sandwich_kernel<const FMA: bool>(f: &Transition, p: &Cols, q: &[f64; N], out: &mut Cols) {
    let mut b = [[0.0; NP]; N];
    for (i, bi) in b.iter_mut().enumerate() {
        for &(j, v) in f.row(i) {
            axpy::<FMA>(bi, v, &p[j as usize]);
        }
    }
    let mut bt = [[0.0; NP]; N];
    for (j, bj) in b.iter().enumerate() {
        for i in 0..N {
            bt[i][j] = bj[i];
        }
    }
    for (k, ok) in out.iter_mut().enumerate() {
        let mut acc = [0.0; NP];
        for &(j, v) in f.row(k) {
            axpy::<FMA>(&mut acc, v, &bt[j as usize]);
        }
        acc[k] += q[k];
        *ok = acc;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn sandwich_avx2(f: &Transition, p: &Cols, q: &[f64; N], out: &mut Cols) {
    sandwich_kernel::<true>(f, p, q, out)
}

pub(super) fn sandwich(f: &Transition, p: &Cols, q: &[f64; N], out: &mut Cols) {
    #[cfg(target_arch = "x86_64")]
    {
        if has_fma() {
            // SAFETY: the CPU has the features the function is compiled for (checked just above).
            return unsafe { sandwich_avx2(f, p, q, out) };
        }
    }
    sandwich_kernel::<false>(f, p, q, out)
}

/// The most components of a measurement the rover filter takes.
pub(super) const MAX_M: usize = 8;

/// `P H^T` for an `m`-row `H` that touches columns `cols` (`hc[ci][k] = H[k, cols[ci]]`): column k
/// is `sum_ci H[k, cols[ci]] P[:, cols[ci]]`.
#[inline(always)]
fn project_kernel<const FMA: bool>(
    p: &Cols,
    cols: &[usize],
    hc: &[[f64; MAX_M]; N],
    m: usize,
    out: &mut [Col; MAX_M],
) {
    for (k, o) in out.iter_mut().enumerate().take(m) {
        for (ci, &c) in cols.iter().enumerate() {
            let v = hc[ci][k];
            if v != 0.0 {
                axpy::<FMA>(o, v, &p[c]);
            }
        }
    }
}

/// The gain and its corrections: `K = (P H^T) S^-1`, `dx = K nu`, `P -= K (P H^T)^T`.
#[inline(always)]
fn gain_update_kernel<const FMA: bool>(
    pht: &[Col; MAX_M],
    s_inv: &[[f64; MAX_M]; MAX_M],
    m: usize,
    nu: &[f64],
    p: &mut Cols,
    dx: &mut Col,
) {
    let mut k_cols = [[0.0; NP]; MAX_M];
    for (k, kc) in k_cols.iter_mut().enumerate().take(m) {
        for (b, pb) in pht.iter().enumerate().take(m) {
            axpy::<FMA>(kc, s_inv[b][k], pb);
        }
    }
    for (k, kc) in k_cols.iter().enumerate().take(m) {
        axpy::<FMA>(dx, nu[k], kc);
    }
    for (j, pj) in p.iter_mut().enumerate() {
        for (k, kc) in k_cols.iter().enumerate().take(m) {
            axpy::<FMA>(pj, -pht[k][j], kc);
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn project_avx2(
    p: &Cols,
    cols: &[usize],
    hc: &[[f64; MAX_M]; N],
    m: usize,
    out: &mut [Col; MAX_M],
) {
    project_kernel::<true>(p, cols, hc, m, out)
}

pub(super) fn project(
    p: &Cols,
    cols: &[usize],
    hc: &[[f64; MAX_M]; N],
    m: usize,
    out: &mut [Col; MAX_M],
) {
    #[cfg(target_arch = "x86_64")]
    {
        if has_fma() {
            // SAFETY: the CPU has the features the function is compiled for (checked just above).
            return unsafe { project_avx2(p, cols, hc, m, out) };
        }
    }
    project_kernel::<false>(p, cols, hc, m, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn gain_update_avx2(
    pht: &[Col; MAX_M],
    s_inv: &[[f64; MAX_M]; MAX_M],
    m: usize,
    nu: &[f64],
    p: &mut Cols,
    dx: &mut Col,
) {
    gain_update_kernel::<true>(pht, s_inv, m, nu, p, dx)
}

pub(super) fn gain_update(
    pht: &[Col; MAX_M],
    s_inv: &[[f64; MAX_M]; MAX_M],
    m: usize,
    nu: &[f64],
    p: &mut Cols,
    dx: &mut Col,
) {
    #[cfg(target_arch = "x86_64")]
    {
        if has_fma() {
            // SAFETY: the CPU has the features the function is compiled for (checked just above).
            return unsafe { gain_update_avx2(pht, s_inv, m, nu, p, dx) };
        }
    }
    gain_update_kernel::<false>(pht, s_inv, m, nu, p, dx)
}
