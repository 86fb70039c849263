//! The transition `F` of a prediction, stored by its rows' nonzeros (the model's `F` is sparse:
//! a product by it costs `n * nnz(F)`).

// Rows and columns are indexed as the algebra does.
#![allow(clippy::needless_range_loop)]

use super::N;
use nalgebra::DMatrix;

/// The most nonzeros a row of a transition holds (the model's rows hold at most 10).
const MAX_NNZ: usize = 16;

/// A transition `F` by its rows' nonzeros: `F[i, j] = v` for each `(j, v)` of row `i`.
#[derive(Debug, Clone)]
pub struct Transition {
    rows: [[(u8, f64); MAX_NNZ]; N],
    len: [u8; N],
}

impl Transition {
    /// The identity.
    pub fn identity() -> Self {
        let mut t = Transition {
            rows: [[(0, 0.0); MAX_NNZ]; N],
            len: [1; N],
        };
        t.reset_identity();
        t
    }

    /// Back to the identity (in place).
    pub fn reset_identity(&mut self) {
        for i in 0..N {
            self.rows[i][0] = (i as u8, 1.0);
            self.len[i] = 1;
        }
    }

    /// Sets `F[i, j] = v` (an existing entry is overwritten).
    pub fn set(&mut self, i: usize, j: usize, v: f64) {
        let n = self.len[i] as usize;
        if let Some(e) = self.rows[i][..n].iter_mut().find(|e| e.0 as usize == j) {
            e.1 = v;
        } else {
            assert!(
                n < MAX_NNZ,
                "a transition row holds at most {MAX_NNZ} nonzeros"
            );
            self.rows[i][n] = (j as u8, v);
            self.len[i] += 1;
        }
    }

    /// Replaces row `i` by `entries`.
    pub fn set_row(&mut self, i: usize, entries: &[(usize, f64)]) {
        self.len[i] = 0;
        for &(j, v) in entries {
            self.set(i, j, v);
        }
    }

    /// `F[i, j]`.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.row(i)
            .iter()
            .find(|e| e.0 as usize == j)
            .map_or(0.0, |e| e.1)
    }

    /// Row `i`'s entries `(column, value)`.
    pub fn row(&self, i: usize) -> &[(u8, f64)] {
        &self.rows[i][..self.len[i] as usize]
    }

    /// `out = self * other` (row by row: each row a combination of `other`'s rows).
    pub fn then_into(&self, other: &Transition, out: &mut Transition) {
        for i in 0..N {
            out.len[i] = 0;
            for &(k, a) in self.row(i) {
                for &(j, b) in other.row(k as usize) {
                    let n = out.len[i] as usize;
                    if let Some(e) = out.rows[i][..n].iter_mut().find(|e| e.0 == j) {
                        e.1 += a * b;
                    } else {
                        assert!(
                            n < MAX_NNZ,
                            "a transition row holds at most {MAX_NNZ} nonzeros"
                        );
                        out.rows[i][n] = (j, a * b);
                        out.len[i] += 1;
                    }
                }
            }
        }
    }

    /// As a dense matrix.
    pub fn to_dense(&self) -> DMatrix<f64> {
        let mut f = DMatrix::zeros(N, N);
        for i in 0..N {
            for &(j, v) in self.row(i) {
                f[(i, j as usize)] = v;
            }
        }
        f
    }

    /// The nonzeros of a dense `F` (30x30, at most 16 a row).
    pub fn from_dense(f: &DMatrix<f64>) -> Self {
        let mut t = Transition::identity();
        for i in 0..N {
            t.len[i] = 0;
            for j in 0..N {
                if f[(i, j)] != 0.0 {
                    t.set(i, j, f[(i, j)]);
                }
            }
        }
        t
    }
}
