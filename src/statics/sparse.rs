//! The stiffness matrix in faer's compressed-column form with a pattern
//! fixed once (every bond and every candidate contact, active or not), so
//! the ordering and symbolic factorisation are computed once and each
//! active set costs only a numeric factorisation: sparse Cholesky while the
//! matrix is symmetric (every contact open or sticking), sparse LU once a
//! slipping contact makes it unsymmetric.

use super::StaticsError;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::solvers::Solve;
use faer::matrix_free::bicgstab::{BicgParams, bicgstab, bicgstab_scratch};
use faer::matrix_free::{InitialGuessStatus, LinOp, Precond};
use faer::sparse::linalg::solvers::{Llt, Lu, SymbolicLlt, SymbolicLu};
use faer::sparse::{Argsort, Pair, SparseColMat, SymbolicSparseColMat};
use faer::{MatMut, Side};
use faer::{MatRef, Par};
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
        self.solve_mat(MatMut::from_column_major_slice_mut(rhs, n, 1));
    }

    fn solve_mat(&self, m: MatMut<'_, f64>) {
        match self {
            Factor::Llt(f) => f.solve_in_place(m),
            Factor::Lu(f) => f.solve_in_place(m),
        }
    }
}

/// A factorisation of a nearby matrix as the preconditioner of an
/// iterative solve (faer's BiCGSTAB).
struct FactorPrecond<'a> {
    factor: &'a Factor,
    n: usize,
}

impl std::fmt::Debug for FactorPrecond<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "FactorPrecond({})", self.n)
    }
}

impl LinOp<f64> for FactorPrecond<'_> {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.n
    }
    fn ncols(&self) -> usize {
        self.n
    }
    fn apply(&self, mut out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _par: Par, _s: &mut MemStack) {
        out.copy_from(rhs);
        self.factor.solve_mat(out);
    }
    fn conj_apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, s: &mut MemStack) {
        self.apply(out, rhs, par, s);
    }
}

impl Precond<f64> for FactorPrecond<'_> {
    fn apply_in_place_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }
    fn apply_in_place(&self, rhs: MatMut<'_, f64>, _par: Par, _s: &mut MemStack) {
        self.factor.solve_mat(rhs);
    }
    fn conj_apply_in_place(&self, rhs: MatMut<'_, f64>, _par: Par, _s: &mut MemStack) {
        self.factor.solve_mat(rhs);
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

    fn assembled(&self) -> Result<SparseColMat<usize, f64>, StaticsError> {
        SparseColMat::<usize, f64>::new_from_argsort(
            self.symbolic.clone(),
            &self.argsort,
            &self.values,
        )
        .map_err(|e| solver_error("matrix values", e))
    }

    /// Solve the assembled matrix for `rhs` (overwritten with the
    /// solution) by BiCGSTAB, preconditioned by `factor`, a factorisation
    /// of a nearby matrix (the same network with a few contacts in another
    /// state: the two differ by a low-rank term, so few iterations
    /// suffice). `None` when it does not reach `rel_tolerance` of |rhs|
    /// within `max_iterations` (refactorise then; `rhs` is left as it
    /// was); else the iterations.
    pub fn solve_preconditioned(
        &self,
        factor: &Factor,
        rhs: &mut [f64],
        rel_tolerance: f64,
        max_iterations: usize,
    ) -> Result<Option<usize>, StaticsError> {
        let mat = self.assembled()?;
        let n = self.n;
        let b = faer::Mat::<f64>::from_fn(n, 1, |i, _| rhs[i]);
        let mut x = faer::Mat::<f64>::zeros(n, 1);
        let pre = FactorPrecond { factor, n };
        let ident = faer::matrix_free::IdentityPrecond { dim: n };
        let params = BicgParams {
            // x = 0 given explicitly: faer 0.24.4's `Zero` leaves the first
            // residual uninitialised (it reads r without setting r = b)
            initial_guess: InitialGuessStatus::MaybeNonZero,
            rel_tolerance,
            max_iters: max_iterations,
            ..Default::default()
        };
        let mut buf = MemBuffer::new(bicgstab_scratch(&ident, &pre, &mat, 1, Par::Seq));
        let result = bicgstab(
            x.as_mut(),
            &ident,
            &pre,
            &mat,
            b.as_ref(),
            params,
            |_| {},
            Par::Seq,
            MemStack::new(&mut buf),
        );
        match result {
            Ok(info) if x.col(0).iter().all(|v| v.is_finite()) => {
                for (r, v) in rhs.iter_mut().zip(x.col(0).iter()) {
                    *r = *v;
                }
                Ok(Some(info.iter_count))
            }
            _ => Ok(None),
        }
    }

    /// Factorise the assembled matrix: Cholesky when `symmetric`, else LU.
    /// A Cholesky that meets a non-positive pivot reports a mechanism.
    pub fn factor(&mut self, symmetric: bool) -> Result<Factor, StaticsError> {
        let mat = self.assembled()?;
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
