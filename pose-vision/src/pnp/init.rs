//! Closed-form initial pose: DLT for non-planar points, homography for planar ones.

use nalgebra::{
    DMatrix, Matrix3, Matrix3x4, Matrix4, Rotation3, SMatrix, SVector, SymmetricEigen, Vector2,
    Vector3, Vector4,
};

use super::{PnpError, check_input};
use crate::camera::Camera;
use crate::pose::Pose;

/// Points whose spread is below this fraction of their distance from the origin (plus one unit)
/// are treated as coincident.
const COINCIDENT_REL: f64 = 1e-9;

/// `σ2/σ1` below this: the points lie on a line.
const COLLINEAR_REL: f64 = 1e-6;

/// Second-smallest over largest eigenvalue of the reduced DLT matrix below which its null space
/// is not one-dimensional (the pose is not determined).
const NULL_SPACE_REL: f64 = 1e-14;

/// The closed-form pose with the default planarity threshold (see the module docs).
///
/// # Errors
/// [`PnpError`] for too few, mismatched, non-finite or degenerate points, points behind the
/// camera, or a singular system.
pub fn initial_pose(
    camera: &Camera,
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
) -> Result<Pose, PnpError> {
    initial_pose_with(
        camera,
        object,
        image,
        super::PnpParams::default().planarity_threshold,
    )
}

/// The closed-form pose; planar when `σ3/σ2 < planarity_threshold`.
pub(super) fn initial_pose_with(
    camera: &Camera,
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
    planarity_threshold: f64,
) -> Result<Pose, PnpError> {
    check_input(object, image)?;
    let n = object.len();
    if n < 4 {
        return Err(PnpError::TooFewPoints {
            method: "PnP",
            needed: 4,
            got: n,
        });
    }
    let shape = PointShape::analyse(object)?;
    let planar = shape.sigma[2] < planarity_threshold * shape.sigma[1];
    if !planar && n < 6 {
        return Err(PnpError::TooFewPoints {
            method: "the DLT for non-planar points",
            needed: 6,
            got: n,
        });
    }
    // Without distortion, undistortion is the identity (exactly: Newton's first residual is 0).
    let normalised = if camera.distortion().iter().all(|&k| k == 0.0) {
        image
            .iter()
            .map(|uv| camera.pixel_to_normalized(uv))
            .collect::<Vec<_>>()
    } else {
        image
            .iter()
            .enumerate()
            .map(|(index, uv)| {
                camera
                    .undistort_pixel(uv)
                    .map_err(|source| PnpError::Undistort { index, source })
            })
            .collect::<Result<Vec<_>, _>>()?
    };
    check_image_spread(&normalised)?;
    let pose = if planar {
        homography_pose(object, &normalised, &shape)?
    } else {
        dlt_pose(object, &normalised)?
    };
    let behind = object
        .iter()
        .filter(|p| pose.transform_point(p).z <= 0.0)
        .count();
    if behind > 0 {
        return Err(PnpError::BehindCamera { behind, total: n });
    }
    Ok(pose)
}

/// Centroid, principal axes and singular values of the centred object points.
struct PointShape {
    centroid: Vector3<f64>,
    /// Rows: principal directions, largest spread first, forming a proper rotation.
    axes: Matrix3<f64>,
    /// Singular values of the centred N×3 coordinate matrix, descending.
    sigma: [f64; 3],
}

impl PointShape {
    fn analyse(object: &[Vector3<f64>]) -> Result<Self, PnpError> {
        let n = object.len() as f64;
        let centroid = object.iter().sum::<Vector3<f64>>() / n;
        let scatter = object.iter().fold(Matrix3::zeros(), |m, p| {
            let d = p - centroid;
            m + d * d.transpose()
        });
        let eig = SymmetricEigen::new(scatter);
        let mut order: [usize; 3] = ascending_order(eig.eigenvalues.as_slice());
        order.reverse();
        let sigma = order.map(|i| eig.eigenvalues[i].max(0.0).sqrt());
        let scale = object.iter().fold(0.0_f64, |m, p| m.max(p.amax())) + 1.0;
        if sigma[0] <= COINCIDENT_REL * scale {
            return Err(PnpError::Degenerate(
                "all object points coincide".to_owned(),
            ));
        }
        if sigma[1] <= COLLINEAR_REL * sigma[0] {
            return Err(PnpError::Degenerate(
                "the object points are collinear; a line does not fix the rotation about it"
                    .to_owned(),
            ));
        }
        let mut axes = Matrix3::zeros();
        for (row, &i) in order.iter().enumerate() {
            axes.set_row(row, &eig.eigenvectors.column(i).transpose());
        }
        if axes.determinant() < 0.0 {
            axes.row_mut(2).neg_mut();
        }
        Ok(Self {
            centroid,
            axes,
            sigma,
        })
    }
}

/// Indices that sort `values` (length N ≤ 4 here) ascending; insertion sort, because the
/// general-purpose sort costs more than the eigen-decomposition at these sizes.
fn ascending_order<const N: usize>(values: &[f64]) -> [usize; N] {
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

/// Rejects image points that coincide or lie on a line (a plane seen edge-on).
fn check_image_spread(points: &[Vector2<f64>]) -> Result<(), PnpError> {
    let n = points.len() as f64;
    let mean = points.iter().sum::<Vector2<f64>>() / n;
    let scatter = points.iter().fold(nalgebra::Matrix2::zeros(), |m, p| {
        let d = p - mean;
        m + d * d.transpose()
    });
    let eig = scatter.symmetric_eigenvalues();
    let (lo, hi) = (eig.min(), eig.max());
    if hi <= 0.0 || lo.max(0.0).sqrt() <= COLLINEAR_REL * hi.sqrt() {
        return Err(PnpError::Degenerate(
            "the image points are collinear or coincident (the target is seen edge-on)".to_owned(),
        ));
    }
    Ok(())
}

/// Centre and scale that move `points` to the origin with mean distance `√M` (Hartley).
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
    // The spread checks above guarantee mean_dist > 0.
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
    let (eigenvalues, eigenvectors) = symmetric_eigen(&c);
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

/// Eigenvalues and eigenvectors (columns) of a small symmetric matrix. nalgebra's
/// eigen-decomposition cannot be called on a matrix of generic const size, so the two sizes the
/// DLTs use (3, 4) go through the concrete stack-allocated types (no heap allocation) and any
/// other through dynamic storage.
fn symmetric_eigen<const K: usize>(
    c: &SMatrix<f64, K, K>,
) -> (SVector<f64, K>, SMatrix<f64, K, K>) {
    let (values, vectors): (Vec<f64>, Vec<f64>) = match K {
        3 => {
            let e = SymmetricEigen::new(Matrix3::from_column_slice(c.as_slice()));
            return (
                SVector::from_column_slice(e.eigenvalues.as_slice()),
                SMatrix::from_column_slice(e.eigenvectors.as_slice()),
            );
        }
        4 => {
            let e = SymmetricEigen::new(Matrix4::from_column_slice(c.as_slice()));
            return (
                SVector::from_column_slice(e.eigenvalues.as_slice()),
                SMatrix::from_column_slice(e.eigenvectors.as_slice()),
            );
        }
        _ => {
            let e = SymmetricEigen::new(DMatrix::from_column_slice(K, K, c.as_slice()));
            (
                e.eigenvalues.as_slice().to_vec(),
                e.eigenvectors.as_slice().to_vec(),
            )
        }
    };
    (
        SVector::from_column_slice(&values),
        SMatrix::from_column_slice(&vectors),
    )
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

/// The nearest rotation to `m` (SVD, det +1) and the mean singular value of `m`.
fn nearest_rotation(
    m: &Matrix3<f64>,
    what: &'static str,
) -> Result<(Rotation3<f64>, f64), PnpError> {
    let svd = m.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(PnpError::Singular(what));
    };
    let mut d = Matrix3::identity();
    if (u * v_t).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let scale = svd.singular_values.mean();
    if !(scale.is_finite() && scale > 0.0) {
        return Err(PnpError::Singular(what));
    }
    Ok((Rotation3::from_matrix_unchecked(u * d * v_t), scale))
}

/// 12-parameter DLT of `x ~ P·[X; 1]` with Hartley normalisation, `P = s·[R | t]`.
fn dlt_pose(object: &[Vector3<f64>], image: &[Vector2<f64>]) -> Result<Pose, PnpError> {
    let (oc, os) = hartley(object.iter().copied());
    let (ic, is) = hartley(image.iter().copied());
    let pairs = object.iter().zip(image).map(|(xo, xi)| {
        let x = (xo - oc) * os;
        (Vector4::new(x.x, x.y, x.z, 1.0), (xi - ic) * is)
    });
    let p_norm: Matrix3x4<f64> = dlt_rows(pairs, "the DLT")?;
    // Undo the object normalisation X̃ = os·(X − oc) on the right: [A | b] → [os·A | b − os·A·oc].
    let a = p_norm.fixed_columns::<3>(0) * os;
    let b = p_norm.column(3) - a * oc;
    let mut p = Matrix3x4::zeros();
    p.fixed_columns_mut::<3>(0).copy_from(&a);
    p.set_column(3, &b);
    let mut p = unnormalise_image(&p, &ic, is);
    // P is defined up to sign; det(M) > 0 selects s > 0, hence points in front of the camera.
    if p.fixed_columns::<3>(0).determinant() < 0.0 {
        p = -p;
    }
    let (rotation, s) = nearest_rotation(&p.fixed_columns::<3>(0).into_owned(), "the DLT")?;
    Ok(Pose::new(rotation, p.column(3) / s))
}

/// Homography from the plane's own 2-D frame to normalised image coordinates, decomposed into
/// `R`, `t`.
fn homography_pose(
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
    shape: &PointShape,
) -> Result<Pose, PnpError> {
    // In-plane coordinates q = first two rows of axes·(p − centroid).
    let plane: Vec<Vector2<f64>> = object
        .iter()
        .map(|p| (shape.axes * (p - shape.centroid)).xy())
        .collect();
    let (qc, qs) = hartley(plane.iter().copied());
    let (ic, is) = hartley(image.iter().copied());
    let pairs = plane.iter().zip(image).map(|(q, xi)| {
        let q = (q - qc) * qs;
        (Vector3::new(q.x, q.y, 1.0), (xi - ic) * is)
    });
    let h_norm: Matrix3<f64> = dlt_rows(pairs, "the homography")?;
    // Undo q̃ = qs·(q − qc) on the right.
    let a = h_norm.fixed_columns::<2>(0) * qs;
    let b = h_norm.column(2) - a * qc;
    let mut h = Matrix3::zeros();
    h.fixed_columns_mut::<2>(0).copy_from(&a);
    h.set_column(2, &b);
    let mut h = unnormalise_image(&h, &ic, is);
    // H = s·[r1 r2 t']; the plane's centroid (q = 0) maps to t', which must be in front.
    if h[(2, 2)] < 0.0 {
        h = -h;
    }
    let (h1, h2) = (h.column(0).into_owned(), h.column(1).into_owned());
    let s = (h1.norm() * h2.norm()).sqrt();
    if !(s.is_finite() && s > 0.0) {
        return Err(PnpError::Singular("the homography"));
    }
    let (r1, r2) = (h1 / s, h2 / s);
    let approx = Matrix3::from_columns(&[r1, r2, r1.cross(&r2)]);
    let (plane_rot, _) = nearest_rotation(&approx, "the homography")?;
    let t_plane = h.column(2) / s;
    // p_cam = R'·axes·(p − c) + t' = (R'·axes)·p + (t' − R'·axes·c).
    let rotation = plane_rot * Rotation3::from_matrix_unchecked(shape.axes);
    let translation = t_plane - rotation * shape.centroid;
    Ok(Pose::new(rotation, translation))
}
