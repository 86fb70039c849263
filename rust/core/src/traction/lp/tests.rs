//! The dense LP solver against a brute-force enumeration of the vertices and against clarabel.

use super::*;
use crate::traction::optimise::{clarabel_lp, ClarabelCache};

/// splitmix64: a small deterministic generator for the random LPs.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [-1, 1).
    fn uniform(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    fn below(&mut self, k: usize) -> usize {
        (self.next() % k as u64) as usize
    }
}

/// A random feasible LP: `rows` random rows through a random point with random slack (a quarter
/// of them tight: degenerate), and the box `|x_j| <= 3` so that it is bounded.
fn random_lp(rng: &mut Rng, n: usize, rows: usize, degenerate: bool) -> DenseLp {
    let m = rows + 2 * n;
    let mut lp = DenseLp::new(m, n);
    let x0: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
    for i in 0..rows {
        let row: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
        let ax: f64 = row.iter().zip(&x0).map(|(a, x)| a * x).sum();
        let slack = if degenerate && i % 4 == 0 {
            0.0
        } else {
            0.5 * (rng.uniform() + 1.0)
        };
        lp.row_mut(i).copy_from_slice(&row);
        lp.b_mut()[i] = ax + slack;
    }
    for j in 0..n {
        lp.row_mut(rows + 2 * j)[j] = 1.0;
        lp.row_mut(rows + 2 * j + 1)[j] = -1.0;
        lp.b_mut()[rows + 2 * j] = 3.0;
        lp.b_mut()[rows + 2 * j + 1] = 3.0;
    }
    for c in lp.c_mut() {
        *c = rng.uniform();
    }
    lp
}

/// The least cost over every vertex (every nonsingular choice of `n` rows whose point is
/// feasible), or None if none is.
fn brute_force(lp: &DenseLp) -> Option<f64> {
    let (m, n) = (lp.rows(), lp.cols());
    let mut best: Option<f64> = None;
    let mut idx: Vec<usize> = (0..n).collect();
    loop {
        let a = nalgebra::DMatrix::from_fn(n, n, |r, c| lp.row(idx[r])[c]);
        let b = nalgebra::DVector::from_iterator(n, idx.iter().map(|i| lp.b()[*i]));
        if let Some(x) = a.clone().lu().solve(&b) {
            if a.determinant().abs() > 1e-9 && lp.violation(x.as_slice()) <= 1e-9 {
                let cost: f64 = lp.c().iter().zip(x.iter()).map(|(c, x)| c * x).sum();
                best = Some(best.map_or(cost, |b| b.min(cost)));
            }
        }
        // Next combination.
        let mut k = n;
        loop {
            if k == 0 {
                return best;
            }
            k -= 1;
            if idx[k] < m - n + k {
                idx[k] += 1;
                for j in k + 1..n {
                    idx[j] = idx[j - 1] + 1;
                }
                break;
            }
            if k == 0 {
                return best;
            }
        }
    }
}

fn assert_optimal(solver: &LpSolver, lp: &DenseLp, expected: f64, what: &str) {
    let scale = 1.0 + expected.abs();
    assert!(
        (solver.objective() - expected).abs() <= 1e-9 * scale,
        "{what}: {} vs {expected}",
        solver.objective()
    );
    assert!(
        lp.violation(solver.solution()) <= 1e-8,
        "{what}: infeasible"
    );
}

#[test]
fn random_lps_match_the_vertex_enumeration() {
    let mut rng = Rng(1);
    for case in 0..300 {
        let n = 1 + rng.below(4);
        let rows = n + rng.below(6);
        let lp = random_lp(&mut rng, n, rows, case % 3 == 0);
        let expected = brute_force(&lp).expect("feasible by construction");
        let mut solver = LpSolver::default();
        assert_eq!(solver.solve(&lp), LpStatus::Optimal, "case {case}");
        assert_optimal(&solver, &lp, expected, &format!("case {case}"));
    }
}

#[test]
fn larger_random_lps_match_clarabel() {
    let mut rng = Rng(2);
    let mut cache = ClarabelCache::default();
    for case in 0..60 {
        let n = 6 + rng.below(16);
        let rows = 2 * n + rng.below(20);
        let lp = random_lp(&mut rng, n, rows, case % 2 == 0);
        let mut solver = LpSolver::default();
        assert_eq!(solver.solve(&lp), LpStatus::Optimal, "case {case}");
        let x = clarabel_lp(&lp, &mut cache).unwrap_or_else(|_| panic!("clarabel, case {case}"));
        let reference: f64 = lp.c().iter().zip(&x).map(|(c, x)| c * x).sum();
        // clarabel's own accuracy is about 1e-9 relative.
        assert!(
            (solver.objective() - reference).abs() <= 1e-7 * (1.0 + reference.abs()),
            "case {case}: {} vs {reference}",
            solver.objective()
        );
        assert!(solver.objective() <= reference + 1e-9 * (1.0 + reference.abs()));
    }
}

#[test]
fn infeasible_lps_are_reported() {
    // x >= 1 and x <= -1 (in a 3D problem with a box).
    let mut rng = Rng(3);
    for case in 0..50 {
        let n = 1 + rng.below(5);
        let mut lp = random_lp(&mut rng, n, n + 2, false);
        let m = lp.rows();
        let extra = DenseLp::new(m + 2, n);
        let mut big = extra;
        for i in 0..m {
            big.row_mut(i).copy_from_slice(lp.row(i));
            big.b_mut()[i] = lp.b()[i];
        }
        let dir: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
        big.row_mut(m).copy_from_slice(&dir);
        big.b_mut()[m] = -1.0;
        for (v, d) in big.row_mut(m + 1).iter_mut().zip(&dir) {
            *v = -d;
        }
        big.b_mut()[m + 1] = -1.0;
        big.c_mut().copy_from_slice(lp.c());
        lp = big;
        let mut solver = LpSolver::default();
        assert_eq!(solver.solve(&lp), LpStatus::Infeasible, "case {case}");
        assert!(brute_force(&lp).is_none());
    }
    // A zero row with a negative bound.
    let mut lp = DenseLp::new(1, 2);
    lp.b_mut()[0] = -1.0;
    assert_eq!(LpSolver::default().solve(&lp), LpStatus::Infeasible);
}

#[test]
fn unbounded_lps_are_reported() {
    let mut rng = Rng(4);
    for case in 0..50 {
        let n = 2 + rng.below(4);
        // A cone x_j >= 0 plus random rows whose normals have all entries <= 0 (they only cut
        // near the origin); the cost decreases along +1.
        let rows = n + 3;
        let mut lp = DenseLp::new(rows, n);
        for j in 0..n {
            lp.row_mut(j)[j] = -1.0;
        }
        for i in n..rows {
            for v in lp.row_mut(i) {
                *v = -(rng.uniform() + 1.0) * 0.5;
            }
            lp.b_mut()[i] = -0.1;
        }
        for c in lp.c_mut() {
            *c = -(rng.uniform() + 1.5);
        }
        let mut solver = LpSolver::default();
        assert_eq!(solver.solve(&lp), LpStatus::Unbounded, "case {case}");
    }
    // No rows at all.
    let mut lp = DenseLp::new(0, 2);
    lp.c_mut()[1] = 1.0;
    assert_eq!(LpSolver::default().solve(&lp), LpStatus::Unbounded);
}

#[test]
fn degenerate_lps_with_many_ties_are_solved() {
    let mut rng = Rng(5);
    for case in 0..100 {
        // Many rows through the same vertex x*, the cost a positive combination of some of them:
        // x* is optimal and highly degenerate. Duplicated rows add exact ties.
        let n = 2 + rng.below(4);
        let rows = 3 * n + rng.below(10);
        let mut lp = DenseLp::new(rows + 2, n);
        let xs: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
        let mut c = vec![0.0; n];
        for i in 0..rows {
            let row: Vec<f64> = if i > 0 && i % 5 == 0 {
                lp.row(i - 1).to_vec()
            } else {
                (0..n).map(|_| rng.uniform()).collect()
            };
            let ax: f64 = row.iter().zip(&xs).map(|(a, x)| a * x).sum();
            if i < n + 2 {
                for (cj, a) in c.iter_mut().zip(&row) {
                    *cj -= 0.5 * a;
                }
            }
            lp.row_mut(i).copy_from_slice(&row);
            lp.b_mut()[i] = ax;
        }
        // Two far rows so that the cone is bounded in every case.
        for (k, s) in [1.0, -1.0].iter().enumerate() {
            for (a, cj) in lp.row_mut(rows + k).iter_mut().zip(&c) {
                *a = s * cj;
            }
        }
        lp.b_mut()[rows] = 10.0;
        lp.b_mut()[rows + 1] = 10.0;
        lp.c_mut().copy_from_slice(&c);
        let expected: f64 = c.iter().zip(&xs).map(|(c, x)| c * x).sum();
        let mut solver = LpSolver::default();
        assert_eq!(solver.solve(&lp), LpStatus::Optimal, "case {case}");
        assert_optimal(&solver, &lp, expected, &format!("degenerate case {case}"));
        // Bland's rule from the first degenerate pivot gives the same.
        let mut bland = LpSolver::new(LpSettings {
            bland_after: 1,
            ..Default::default()
        });
        assert_eq!(bland.solve(&lp), LpStatus::Optimal);
        assert_optimal(&bland, &lp, expected, &format!("Bland, case {case}"));
    }
}

#[test]
fn a_warm_start_gives_the_cold_optimum() {
    let mut rng = Rng(6);
    let mut warm = LpSolver::default();
    for case in 0..200 {
        let n = 2 + (case as usize / 10) % 3;
        let mut lp = random_lp(&mut Rng(1000 + case / 10), n, n + 4, (case / 10) % 2 == 0);
        // Blocks of 10 LPs: one LP perturbed a little (b, A or c), as from one control cycle to
        // the next.
        let m = lp.rows();
        let i = rng.below(m - 2 * n);
        match case % 3 {
            0 => lp.b_mut()[i] += 0.05 * rng.uniform(),
            1 => lp.row_mut(i)[rng.below(n)] += 0.05 * rng.uniform(),
            _ => lp.c_mut()[rng.below(n)] += 0.1 * rng.uniform(),
        }
        let s = warm.solve(&lp);
        let mut cold = LpSolver::default();
        assert_eq!(s, cold.solve(&lp), "case {case}");
        assert_eq!(s, LpStatus::Optimal, "case {case}");
        let expected = brute_force(&lp).expect("feasible");
        assert_optimal(&warm, &lp, expected, &format!("warm {case}"));
        assert_optimal(&cold, &lp, expected, &format!("cold {case}"));
    }
    let st = warm.stats;
    assert!(
        st.warm_primal + st.warm_dual > st.solves / 2,
        "few warm starts: {st:?}"
    );
}

#[test]
fn free_variables_without_a_vertex_and_rank_deficient_rows() {
    // min x0 s.t. -x0 <= 1: x1 appears in no row (no vertex), the optimum is still found.
    let mut lp = DenseLp::new(1, 2);
    lp.row_mut(0)[0] = -1.0;
    lp.b_mut()[0] = 1.0;
    lp.c_mut()[0] = 1.0;
    let mut solver = LpSolver::default();
    assert_eq!(solver.solve(&lp), LpStatus::Optimal);
    assert!((solver.objective() + 1.0).abs() < 1e-12);
    // ... and a cost along x1 makes it unbounded.
    lp.c_mut()[1] = 1e-3;
    assert_eq!(solver.solve(&lp), LpStatus::Unbounded);
    // Non-finite data is refused.
    lp.b_mut()[0] = f64::NAN;
    assert_eq!(solver.solve(&lp), LpStatus::Numerical);
}
