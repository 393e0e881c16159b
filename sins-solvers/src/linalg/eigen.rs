//! The fallback for problems known only by their normal equations: a symmetric-eigen
//! pseudo-inverse of the equilibrated Gram matrix on the support.

use faer::{Mat, Side};
use sins_core::{CoreError, Result};

/// Eigenvalues below this share of the largest are dropped. The computed Gram matrix carries
/// rounding errors of order ε·‖A‖, so an eigenvalue of 10⁻¹² relative still has about four
/// correct digits; below that, a direction is too uncertain to invert and the minimum-norm
/// solution leaves it out.
const EIGEN_CUTOFF: f64 = 1e-12;

/// `z = A⁺·c` for the symmetric matrix `a` by its eigendecomposition, dropping eigenvalues
/// below [`EIGEN_CUTOFF`] times the largest. Returns `z` and `λ_min / λ_max` (clamped at 0).
///
/// # Errors
/// [`CoreError::Numerical`] when the eigendecomposition does not converge.
pub(super) fn pseudo_solve(a: Mat<f64>, c: &[f64]) -> Result<(Vec<f64>, f64)> {
    let k = c.len();
    let evd = a.self_adjoint_eigen(Side::Lower).map_err(|e| {
        CoreError::Numerical(format!("the symmetric eigen decomposition failed: {e:?}"))
    })?;
    let (u, s) = (evd.U(), evd.S().column_vector());
    let s_max = (0..k).map(|i| s[i].abs()).fold(0.0, f64::max);
    let mut z = vec![0.0; k];
    for i in 0..k {
        if s[i].is_nan() || s[i] <= EIGEN_CUTOFF * s_max {
            continue;
        }
        let proj: f64 = (0..k).map(|r| u[(r, i)] * c[r]).sum::<f64>() / s[i];
        for (r, zr) in z.iter_mut().enumerate() {
            *zr += proj * u[(r, i)];
        }
    }
    let s_min = (0..k).map(|i| s[i]).fold(f64::INFINITY, f64::min).max(0.0);
    let rcond = if s_max > 0.0 { s_min / s_max } else { 0.0 };
    Ok((z, rcond))
}
