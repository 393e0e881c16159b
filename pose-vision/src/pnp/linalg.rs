//! Small dense kernels the closed-form starts share: ordering, bounded eigen-decompositions,
//! Hartley normalisation, the reduced DLT, nearest rotations and the translation for a given
//! rotation.
//!
//! Every decomposition goes through nalgebra's `try_*` form with an iteration bound: on NaN or
//! infinite entries the unbounded forms never meet their convergence test and loop forever, which
//! a fuzzer feeding the batch reader would find.

use nalgebra::{
    DMatrix, Matrix3, Matrix4, Rotation3, SMatrix, SVector, SymmetricEigen, Vector2, Vector3,
};

use super::PnpError;

/// Iteration bound of the small eigen- and singular-value decompositions. Finite 3×3 and 4×4
/// matrices converge in a few dozen sweeps; the bound only matters for non-finite input.
const MAX_DECOMPOSITION_ITERS: usize = 500;

/// Second-smallest over largest eigenvalue of the reduced DLT matrix below which its null space
/// is not one-dimensional (the pose is not determined).
const NULL_SPACE_REL: f64 = 1e-14;

/// Indices that sort `values` (length N ≤ 4 here) ascending; insertion sort, because the
/// general-purpose sort costs more than the eigen-decomposition at these sizes.
pub(super) fn ascending_order<const N: usize>(values: &[f64]) -> [usize; N] {
    let mut order: [usize; N] = std::array::from_fn(|i| i);
    for i in 1..N {
        let mut j = i;
        while j > 0 && values[order[j]] < values[order[j - 1]] {
            order.swap(j, j - 1);
            j -= 1;
        }
    }
    order
}

/// Eigenvalues and eigenvectors (columns) of a small symmetric matrix, `None` if the
/// decomposition does not converge (non-finite entries). nalgebra's eigen-decomposition cannot be
/// called on a matrix of generic const size, so the two sizes the DLTs use (3, 4) go through the
/// concrete stack-allocated types (no heap allocation) and any other through dynamic storage.
pub(super) fn symmetric_eigen<const K: usize>(
    c: &SMatrix<f64, K, K>,
) -> Option<(SVector<f64, K>, SMatrix<f64, K, K>)> {
    if !c.iter().all(|v| v.is_finite()) {
        return None;
    }
    let (eps, iters) = (f64::EPSILON, MAX_DECOMPOSITION_ITERS);
    let (values, vectors): (Vec<f64>, Vec<f64>) = match K {
        3 => {
            let e = SymmetricEigen::try_new(Matrix3::from_column_slice(c.as_slice()), eps, iters)?;
            return Some((
                SVector::from_column_slice(e.eigenvalues.as_slice()),
                SMatrix::from_column_slice(e.eigenvectors.as_slice()),
            ));
        }
        4 => {
            let e = SymmetricEigen::try_new(Matrix4::from_column_slice(c.as_slice()), eps, iters)?;
            return Some((
                SVector::from_column_slice(e.eigenvalues.as_slice()),
                SMatrix::from_column_slice(e.eigenvectors.as_slice()),
            ));
        }
        _ => {
            let e = SymmetricEigen::try_new(
                DMatrix::from_column_slice(K, K, c.as_slice()),
                eps,
                iters,
            )?;
            (
                e.eigenvalues.as_slice().to_vec(),
                e.eigenvectors.as_slice().to_vec(),
            )
        }
    };
    Some((
        SVector::from_column_slice(&values),
        SMatrix::from_column_slice(&vectors),
    ))
}

/// Centre and scale that move `points` to the origin with mean distance `√M` (Hartley).
/// The callers' spread checks guarantee a positive mean distance.
fn hartley<const M: usize>(
    points: impl Iterator<Item = SVector<f64, M>> + Clone,
) -> (SVector<f64, M>, f64) {
    let (sum, count) = points
        .clone()
        .fold((SVector::<f64, M>::zeros(), 0.0), |(s, c), p| {
            (s + p, c + 1.0)
        });
    let centre = sum / count;
    let mean_dist = points.map(|p| (p - centre).norm()).sum::<f64>() / count;
    (centre, (M as f64).sqrt() / mean_dist)
}

/// The DLT solution for the rows `[−X̃ᵀ, 0, x X̃ᵀ]`, `[0, −X̃ᵀ, y X̃ᵀ]` of a 3×K matrix with
/// rows `p1, p2, p3`: the minimiser of `‖A·[p1; p2; p3]‖` with `‖p3‖ = 1`, returned as
/// `[p1, p2, p3]` (rows).
///
/// `AᵀA = [S0, 0, −Sx; 0, S0, −Sy; −Sx, −Sy, Sr]` with `S0 = ΣXXᵀ`, `Sx = Σx XXᵀ`,
/// `Sy = Σy XXᵀ`, `Sr = Σ(x²+y²) XXᵀ`. For a given `p3` the optimal `p1 = S0⁻¹Sx·p3`,
/// `p2 = S0⁻¹Sy·p3`, which leaves the K×K problem `min p3ᵀ C p3`,
/// `C = Sr − Sx S0⁻¹ Sx − Sy S0⁻¹ Sy`: its smallest eigenvector. Normalising `p3` rather than
/// the whole 3K-vector is the same algebraic estimator up to the choice of norm (in Hartley's
/// coordinates the rows have similar size), and a K×K eigenproblem instead of a 3K×3K one is
/// what keeps the initialisation in the microsecond range.
fn dlt_rows<const K: usize>(
    pairs: impl Iterator<Item = (SVector<f64, K>, Vector2<f64>)>,
    what: &'static str,
) -> Result<SMatrix<f64, 3, K>, PnpError> {
    let zero = SMatrix::<f64, K, K>::zeros();
    let (mut s0, mut sx, mut sy, mut sr) = (zero, zero, zero, zero);
    for (xo, xi) in pairs {
        let outer = xo * xo.transpose();
        s0 += outer;
        sx += outer * xi.x;
        sy += outer * xi.y;
        sr += outer * xi.norm_squared();
    }
    let chol = s0.cholesky().ok_or(PnpError::Singular(what))?;
    let (ax, ay) = (chol.solve(&sx), chol.solve(&sy));
    let c = sr - sx * ax - sy * ay;
    // Symmetrise against rounding before the eigen-decomposition.
    let c = (c + c.transpose()) * 0.5;
    let (eigenvalues, eigenvectors) = symmetric_eigen(&c).ok_or(PnpError::Singular(what))?;
    let order: [usize; K] = ascending_order(eigenvalues.as_slice());
    let largest = eigenvalues[order[K - 1]];
    if !(largest.is_finite() && largest > 0.0) || eigenvalues[order[1]] <= NULL_SPACE_REL * largest
    {
        return Err(PnpError::Singular(what));
    }
    let p3: SVector<f64, K> = eigenvectors.column(order[0]).into_owned();
    let mut rows = SMatrix::<f64, 3, K>::zeros();
    rows.set_row(0, &(ax * p3).transpose());
    rows.set_row(1, &(ay * p3).transpose());
    rows.set_row(2, &p3.transpose());
    Ok(rows)
}

/// The DLT of `x ~ P·[X; 1]` for `M`-dimensional points `X` (3-D object points, or 2-D plane
/// coordinates for a homography), `K = M + 1`: both sides Hartley-normalised for the solve
/// ([`dlt_rows`]), the normalisations undone on the result.
pub(super) fn normalised_dlt<const M: usize, const K: usize>(
    points: &[SVector<f64, M>],
    image: &[Vector2<f64>],
    what: &'static str,
) -> Result<SMatrix<f64, 3, K>, PnpError> {
    const { assert!(K == M + 1, "K must be M + 1: the homogeneous points") };
    let (pc, ps) = hartley(points.iter().copied());
    let (ic, is) = hartley(image.iter().copied());
    let pairs = points.iter().zip(image).map(|(xo, xi)| {
        let x = (xo - pc) * ps;
        let homogeneous = SVector::<f64, K>::from_fn(|i, _| if i < M { x[i] } else { 1.0 });
        (homogeneous, (xi - ic) * is)
    });
    let p_norm: SMatrix<f64, 3, K> = dlt_rows(pairs, what)?;
    // Undo X̃ = ps·(X − pc) on the right: [A | b] → [ps·A | b − ps·A·pc].
    let a = p_norm.fixed_columns::<M>(0) * ps;
    let b = p_norm.column(M) - a * pc;
    let mut p = SMatrix::<f64, 3, K>::zeros();
    p.fixed_columns_mut::<M>(0).copy_from(&a);
    p.set_column(M, &b);
    Ok(unnormalise_image(&p, &ic, is))
}

/// `T⁻¹·m` for the image normalisation `x̃ = s·(x − c)`: undoes it on the left of a 3×C matrix.
fn unnormalise_image<const C: usize>(
    m: &SMatrix<f64, 3, C>,
    centre: &Vector2<f64>,
    scale: f64,
) -> SMatrix<f64, 3, C> {
    let mut out = *m;
    for j in 0..C {
        let w = m[(2, j)];
        out[(0, j)] = m[(0, j)] / scale + centre.x * w;
        out[(1, j)] = m[(1, j)] / scale + centre.y * w;
    }
    out
}

/// The nearest rotation to `m` (SVD, det +1).
pub(super) fn nearest_rotation(
    m: &Matrix3<f64>,
    what: &'static str,
) -> Result<Rotation3<f64>, PnpError> {
    if !m.iter().all(|v| v.is_finite()) {
        return Err(PnpError::Singular(what));
    }
    let svd = m
        .try_svd(true, true, f64::EPSILON, MAX_DECOMPOSITION_ITERS)
        .ok_or(PnpError::Singular(what))?;
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(PnpError::Singular(what));
    };
    let largest = svd.singular_values.max();
    if !(largest.is_finite() && largest > 0.0) {
        return Err(PnpError::Singular(what));
    }
    let mut d = Matrix3::identity();
    if (u * v_t).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    Ok(Rotation3::from_matrix_unchecked(u * d * v_t))
}

/// The translation that, with `rotation` fixed, minimises the algebraic error
/// `Σ‖xᵢ·zᵢ − (Xᵢ, Yᵢ)‖²` of `(Xᵢ, Yᵢ, zᵢ) = R·pᵢ + t` against the normalised image points
/// `xᵢ`: a 3×3 linear system.
///
/// Every closed-form start takes its translation from here rather than from its own algebra:
/// the rotation is what the starts differ in, and a DLT's scale (hence its depth) is corrupted
/// by the same noise that corrupts its rotation when the points are nearly coplanar, while this
/// fit uses every point at the rotation chosen.
pub(super) fn translation_given_rotation(
    rotation: &Rotation3<f64>,
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
) -> Result<Vector3<f64>, PnpError> {
    // Rows [1, 0, −x]·t = x·(Rp)_z − (Rp)_x and [0, 1, −y]·t = y·(Rp)_z − (Rp)_y.
    let (mut sx, mut sy, mut sr) = (0.0, 0.0, 0.0);
    let mut rhs = Vector3::zeros();
    for (p, x) in object.iter().zip(image) {
        let q = rotation * p;
        let (bx, by) = (x.x * q.z - q.x, x.y * q.z - q.y);
        sx += x.x;
        sy += x.y;
        sr += x.norm_squared();
        rhs += Vector3::new(bx, by, -(x.x * bx + x.y * by));
    }
    let n = object.len() as f64;
    let normal = Matrix3::new(n, 0.0, -sx, 0.0, n, -sy, -sx, -sy, sr);
    let t = normal
        .cholesky()
        .map(|c| c.solve(&rhs))
        .ok_or(PnpError::Singular("the translation fit"))?;
    if t.iter().all(|v| v.is_finite()) {
        Ok(t)
    } else {
        Err(PnpError::Singular("the translation fit"))
    }
}
