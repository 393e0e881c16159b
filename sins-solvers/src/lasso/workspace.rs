//! Scratch space of the inner solvers, allocated once per reduced problem and reused by every
//! target and every grid point: a LASSO solve on the paper's 27 free columns costs a few
//! microseconds, so per-target allocations and faer's setup for tiny matrices would dominate
//! it.

use crate::linalg::IncrementalCholesky;

/// Buffers sized for a reduced problem with `p` free coordinates.
#[derive(Debug, Clone)]
pub(crate) struct Workspace {
    /// The gradient `g = c − Qθ` of the point coordinate descent is at.
    pub(super) g: Vec<f64>,
    /// Coordinate descent's working set: the coordinates it sweeps.
    pub(super) working: Vec<usize>,
    /// Whether each coordinate is in the working set.
    pub(super) in_working: Vec<bool>,
    /// The active-set search's point, gradient and sign pattern.
    pub(super) x: Vec<f64>,
    pub(super) gx: Vec<f64>,
    pub(super) sigma: Vec<f64>,
    /// The Cholesky factor of the pattern's system (its members are the pattern's coordinates),
    /// then the right-hand side, solution and refinement residual, in the factor's order.
    pub(super) factor: IncrementalCholesky,
    pub(super) rhs: Vec<f64>,
    pub(super) z: Vec<f64>,
    pub(super) residual: Vec<f64>,
    /// A product of the pattern's columns of Q with a vector (every row of Q).
    pub(super) product: Vec<f64>,
    /// The line search's zero crossings (step, position in the factor).
    pub(super) crossings: Vec<(f64, usize)>,
    /// The polish's alternative start, the smooth part's minimiser.
    pub(super) start: Vec<f64>,
}

impl Workspace {
    /// Buffers for `p` free coordinates.
    pub(crate) fn new(p: usize) -> Self {
        Self {
            g: vec![0.0; p],
            working: Vec::with_capacity(p),
            in_working: vec![false; p],
            x: vec![0.0; p],
            gx: vec![0.0; p],
            sigma: vec![0.0; p],
            factor: IncrementalCholesky::new(p),
            rhs: vec![0.0; p],
            z: vec![0.0; p],
            residual: vec![0.0; p],
            product: vec![0.0; p],
            crossings: Vec::with_capacity(p),
            start: vec![0.0; p],
        }
    }
}
