//! The stiffness matrix in faer's compressed-column form with a pattern
//! fixed once (every bond and every candidate contact, active or not), so
//! the ordering and symbolic factorisation are computed once and each
//! active set costs only a numeric factorisation: sparse Cholesky while the
//! matrix is symmetric (every contact open or sticking), sparse LU once a
//! slipping contact makes it unsymmetric.

use super::StaticsError;
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, Lu, SymbolicLlt, SymbolicLu};
use faer::sparse::{Argsort, Pair, SparseColMat, SymbolicSparseColMat};
use faer::{MatMut, Side};
use nalgebra::Matrix6;

/// A square sparse matrix assembled from 6 x 6 blocks into a fixed pattern.
pub struct BlockMatrix {
    n: usize,
    symbolic: SymbolicSparseColMat<usize>,
    argsort: Argsort<usize>,
    /// One value per pattern slot (slots of a repeated position are summed).
    values: Vec<f64>,
    llt: Option<SymbolicLlt<usize>>,
    lu: Option<SymbolicLu<usize>>,
}

/// A factorisation ready to solve.
pub enum Factor {
    /// Sparse Cholesky (symmetric positive definite).
    Llt(Llt<usize, f64>),
    /// Sparse LU with partial pivoting (unsymmetric).
    Lu(Box<Lu<usize, f64>>),
}

impl Factor {
    /// Overwrite `rhs` with the solution.
    pub fn solve_in_place(&self, rhs: &mut [f64]) {
        let n = rhs.len();
        let m = MatMut::from_column_major_slice_mut(rhs, n, 1);
        match self {
            Factor::Llt(f) => f.solve_in_place(m),
            Factor::Lu(f) => f.solve_in_place(m),
        }
    }
}

fn solver_error(what: &str, e: impl std::fmt::Debug) -> StaticsError {
    StaticsError::Solver(format!("{what}: {e:?}"))
}

impl BlockMatrix {
    /// The pattern of `blocks`: the first degree of freedom of the block's
    /// row and column (each block covers 6 x 6). Block k owns the slots
    /// `36 k .. 36 k + 36`, row-major.
    pub fn new(n: usize, blocks: &[(usize, usize)]) -> Result<Self, StaticsError> {
        let mut idx = Vec::with_capacity(36 * blocks.len());
        for &(r, c) in blocks {
            for i in 0..6 {
                for j in 0..6 {
                    idx.push(Pair::new(r + i, c + j));
                }
            }
        }
        let (symbolic, argsort) = SymbolicSparseColMat::try_new_from_indices(n, n, &idx)
            .map_err(|e| solver_error("sparsity pattern", e))?;
        Ok(Self {
            n,
            symbolic,
            argsort,
            values: vec![0.0; idx.len()],
            llt: None,
            lu: None,
        })
    }

    /// Unknowns.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Stored entries (after summing repeated positions).
    pub fn nnz(&self) -> usize {
        self.symbolic.compute_nnz()
    }

    /// Set every slot to zero.
    pub fn clear(&mut self) {
        self.values.fill(0.0);
    }

    /// Write block `k`.
    #[inline]
    pub fn set_block(&mut self, k: usize, m: &Matrix6<f64>) {
        let v = &mut self.values[36 * k..36 * k + 36];
        for i in 0..6 {
            for j in 0..6 {
                v[6 * i + j] = m[(i, j)];
            }
        }
    }

    /// Factorise the assembled matrix: Cholesky when `symmetric`, else LU.
    /// A Cholesky that meets a non-positive pivot reports a mechanism.
    pub fn factor(&mut self, symmetric: bool) -> Result<Factor, StaticsError> {
        let mat = SparseColMat::<usize, f64>::new_from_argsort(
            self.symbolic.clone(),
            &self.argsort,
            &self.values,
        )
        .map_err(|e| solver_error("matrix values", e))?;
        if symmetric {
            if self.llt.is_none() {
                self.llt = Some(
                    SymbolicLlt::try_new(self.symbolic.as_ref(), Side::Lower)
                        .map_err(|e| solver_error("symbolic Cholesky", e))?,
                );
            }
            let sym = self.llt.clone().expect("set above");
            Llt::try_new_with_symbolic(sym, mat.as_ref(), Side::Lower)
                .map(Factor::Llt)
                .map_err(|_| StaticsError::Mechanism)
        } else {
            if self.lu.is_none() {
                self.lu = Some(
                    SymbolicLu::try_new(self.symbolic.as_ref())
                        .map_err(|e| solver_error("symbolic LU", e))?,
                );
            }
            let sym = self.lu.clone().expect("set above");
            Lu::try_new_with_symbolic(sym, mat.as_ref())
                .map(|f| Factor::Lu(Box::new(f)))
                .map_err(|_| StaticsError::Mechanism)
        }
    }
}
