//! Starts from three points at a time (P3P), for the non-planar sets too small for the DLT.
//!
//! Three object points and their rays fix the pose up to four solutions: the distances along
//! the rays satisfy the three laws of cosines of the triangle, which Grunert's elimination
//! (1841, in the form reviewed by Haralick, Lee, Ottenberg & Nölle 1994) turns into a quartic
//! in the ratio of two distances. Each real root gives the three points in the camera frame,
//! and the rotation that carries the object triangle onto them.
//!
//! With 4 or 5 points every triple is solved; each candidate is scored by its reprojection
//! error over all the points (its translation refitted to all of them), and the best distinct
//! ones become starts. The extra points decide between the quartic's solutions, so the true
//! pose is the best candidate whenever the image is exact, and near the best under noise. The
//! best-fit plane's starts, taken from a plane the points are not on, missed the truth's
//! minimum in about one case of a hundred; these starts in none of 2 000 (`tests/few_points.rs`).

use nalgebra::{Matrix3, Rotation3, Vector2, Vector3};

use super::linalg::translation_given_rotation;
use super::roots::real_roots;
use crate::pose::angular_distance;

/// How many of the best-scoring rotations become starts: the refinement tries each, so a
/// second guards against noise reordering the two best without doubling the work for nothing.
const STARTS: usize = 2;

/// Candidates whose rotations differ by less than this angle (radians) are one start.
const SAME_ROTATION: f64 = 1e-6;

/// A triangle whose height over its longest side is below this fraction of that side is
/// treated as a line: its quartic degenerates.
const THIN_TRIANGLE: f64 = 1e-6;

/// The rotations to start from for `object` seen along the normalised image points `image`
/// (undistorted, `(x, y)` of the ray `(x, y, 1)`), best first, at most [`STARTS`].
pub(super) fn p3p_rotations(
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
) -> Vec<Rotation3<f64>> {
    let rays: Vec<Vector3<f64>> = image
        .iter()
        .map(|x| Vector3::new(x.x, x.y, 1.0).normalize())
        .collect();
    let n = object.len();
    let mut scored: Vec<(f64, Rotation3<f64>)> = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                let triangle = [object[i], object[j], object[k]];
                for rotation in three_point_rotations(triangle, [rays[i], rays[j], rays[k]]) {
                    let score = reprojection_sq(&rotation, object, image);
                    if score.is_finite() {
                        scored.push((score, rotation));
                    }
                }
            }
        }
    }
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut best: Vec<Rotation3<f64>> = Vec::with_capacity(STARTS);
    for (_, rotation) in scored {
        if best.len() == STARTS {
            break;
        }
        if best
            .iter()
            .all(|b| angular_distance(b, &rotation) > SAME_ROTATION)
        {
            best.push(rotation);
        }
    }
    best
}

/// The rotations (up to four) of the poses that put the three object points on the three unit
/// rays, in front of the camera; none for a triangle too thin to solve.
fn three_point_rotations(
    object: [Vector3<f64>; 3],
    rays: [Vector3<f64>; 3],
) -> Vec<Rotation3<f64>> {
    let [p1, p2, p3] = object;
    // Sides opposite each point: a = |p2 p3|, b = |p1 p3|, c = |p1 p2|.
    let (a2, b2, c2) = (
        (p2 - p3).norm_squared(),
        (p1 - p3).norm_squared(),
        (p1 - p2).norm_squared(),
    );
    let longest2 = a2.max(b2).max(c2);
    let doubled_area = (p2 - p1).cross(&(p3 - p1)).norm();
    // Also refuses a NaN area.
    if doubled_area.is_nan() || doubled_area <= THIN_TRIANGLE * longest2 {
        return Vec::new();
    }
    let cos_alpha = rays[1].dot(&rays[2]);
    let cos_beta = rays[0].dot(&rays[2]);
    let cos_gamma = rays[0].dot(&rays[1]);
    let quartic = grunert_quartic(a2, b2, c2, cos_alpha, cos_beta, cos_gamma);
    let p = (a2 - c2) / b2;
    real_roots(&quartic)
        .into_iter()
        .filter_map(|v| {
            // v = s3/s1 and u = s2/s1, the distances along the rays relative to the first.
            let denominator = 2.0 * (cos_gamma - v * cos_alpha);
            let u = ((p - 1.0) * v * v - 2.0 * p * cos_beta * v + 1.0 + p) / denominator;
            let s1_sq = b2 / (1.0 + v * v - 2.0 * v * cos_beta);
            if !(v > 0.0 && u > 0.0 && s1_sq > 0.0 && u.is_finite() && s1_sq.is_finite()) {
                return None;
            }
            let s1 = s1_sq.sqrt();
            let cosines = [cos_alpha, cos_beta, cos_gamma];
            let s = polished_distances(Vector3::new(s1, u * s1, v * s1), [a2, b2, c2], cosines);
            let camera = [rays[0] * s.x, rays[1] * s.y, rays[2] * s.z];
            aligning_rotation(&object, &camera)
        })
        .collect()
}

/// How many Newton steps polish the distances.
const POLISH_STEPS: usize = 3;

/// The distances `s` along the rays refined by Newton's method on the three laws of cosines
/// (`sⱼ² + sₖ² − 2·sⱼ·sₖ·cos θᵢ = dᵢ²` for the side `dᵢ` opposite point i): the quartic's
/// coefficients mix quantities of very different sizes, and near the configurations where two
/// of its roots meet its root comes out with only a few correct digits. A step is kept only
/// when it lowers the residual, so a singular Jacobian there leaves the distances as found.
fn polished_distances(mut s: Vector3<f64>, sides2: [f64; 3], cosines: [f64; 3]) -> Vector3<f64> {
    let residual = |s: &Vector3<f64>| {
        Vector3::from_fn(|i, _| {
            let (j, k) = ((i + 1) % 3, (i + 2) % 3);
            s[j] * s[j] + s[k] * s[k] - 2.0 * s[j] * s[k] * cosines[i] - sides2[i]
        })
    };
    let mut r = residual(&s);
    for _ in 0..POLISH_STEPS {
        let jacobian = Matrix3::from_fn(|i, m| {
            let (j, k) = ((i + 1) % 3, (i + 2) % 3);
            if m == j {
                2.0 * (s[j] - s[k] * cosines[i])
            } else if m == k {
                2.0 * (s[k] - s[j] * cosines[i])
            } else {
                0.0
            }
        });
        let Some(step) = jacobian.lu().solve(&r) else {
            break;
        };
        let next = s - step;
        let r_next = residual(&next);
        if r_next.norm().is_nan() || r_next.norm() >= r.norm() {
            break;
        }
        (s, r) = (next, r_next);
    }
    s
}

/// Grunert's quartic in `v = s3/s1`, coefficients lowest first, from the squared sides and the
/// cosines of the angles between the rays (α between rays 2 and 3, β between 1 and 3, γ between
/// 1 and 2). A test checks that the true ratio is a root.
fn grunert_quartic(a2: f64, b2: f64, c2: f64, ca: f64, cb: f64, cg: f64) -> [f64; 5] {
    let p = (a2 - c2) / b2;
    let q = (a2 + c2) / b2;
    let (ca2, cb2, cg2) = (ca * ca, cb * cb, cg * cg);
    [
        (1.0 + p).powi(2) - 4.0 * a2 / b2 * cg2,
        4.0 * (-p * (1.0 + p) * cb + 2.0 * a2 / b2 * cg2 * cb - (1.0 - q) * ca * cg),
        2.0 * (p * p - 1.0 + 2.0 * p * p * cb2 + 2.0 * (b2 - c2) / b2 * ca2
            - 4.0 * q * ca * cb * cg
            + 2.0 * (b2 - a2) / b2 * cg2),
        4.0 * (p * (1.0 - p) * cb - (1.0 - q) * ca * cg + 2.0 * c2 / b2 * ca2 * cb),
        (p - 1.0).powi(2) - 4.0 * c2 / b2 * ca2,
    ]
}

/// The rotation carrying the triangle `object` onto the congruent triangle `camera`: the
/// orthonormal frames of their first two sides, mapped onto each other.
fn aligning_rotation(
    object: &[Vector3<f64>; 3],
    camera: &[Vector3<f64>; 3],
) -> Option<Rotation3<f64>> {
    let frame = |t: &[Vector3<f64>; 3]| -> Option<Matrix3<f64>> {
        let e1 = (t[1] - t[0]).try_normalize(0.0)?;
        let e3 = e1.cross(&(t[2] - t[0])).try_normalize(0.0)?;
        Some(Matrix3::from_columns(&[e1, e3.cross(&e1), e3]))
    };
    let m = frame(camera)? * frame(object)?.transpose();
    m.iter()
        .all(|v| v.is_finite())
        .then(|| Rotation3::from_matrix_unchecked(m))
}

/// `‖r‖²` of the rotation with its least-squares translation, in normalised image units;
/// infinite when the fit fails or a point is not in front of the camera.
fn reprojection_sq(
    rotation: &Rotation3<f64>,
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
) -> f64 {
    let Ok(t) = translation_given_rotation(rotation, object, image) else {
        return f64::INFINITY;
    };
    object
        .iter()
        .zip(image)
        .map(|(p, x)| {
            let q = rotation * p + t;
            if q.z > 0.0 {
                (Vector2::new(q.x / q.z, q.y / q.z) - x).norm_squared()
            } else {
                f64::INFINITY
            }
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_rotation(rng: &mut ChaCha8Rng) -> Rotation3<f64> {
        let axis = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
        Rotation3::new(axis.normalize() * rng.random_range(0.0..std::f64::consts::PI))
    }

    /// A triangle of ~200 mm at 0.5–3 m, in front of the camera.
    fn random_case(rng: &mut ChaCha8Rng) -> ([Vector3<f64>; 3], Rotation3<f64>, Vector3<f64>) {
        let object = [(); 3].map(|_| Vector3::from_fn(|_, _| rng.random_range(-100.0..100.0)));
        let rotation = random_rotation(rng);
        let translation = Vector3::new(
            rng.random_range(-200.0..200.0),
            rng.random_range(-200.0..200.0),
            rng.random_range(500.0..3000.0),
        );
        (object, rotation, translation)
    }

    #[test]
    fn the_true_distance_ratio_is_a_root_of_the_quartic() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..1000 {
            let (object, rotation, translation) = random_case(&mut rng);
            let camera = object.map(|p| rotation * p + translation);
            let rays = camera.map(|q| q.normalize());
            let [p1, p2, p3] = object;
            let quartic = grunert_quartic(
                (p2 - p3).norm_squared(),
                (p1 - p3).norm_squared(),
                (p1 - p2).norm_squared(),
                rays[1].dot(&rays[2]),
                rays[0].dot(&rays[2]),
                rays[0].dot(&rays[1]),
            );
            let v = camera[2].norm() / camera[0].norm();
            let (value, scale) = quartic
                .iter()
                .enumerate()
                .fold((0.0, 0.0), |(f, m), (i, c)| {
                    let term = c * v.powi(i as i32);
                    (f + term, m + term.abs())
                });
            assert!(value.abs() <= 1e-9 * scale, "{value} against {scale}");
        }
    }

    /// Against the planted pose: one of the (up to four) solutions is it, to 1e-8 rad (the worst
    /// of these 2 000 is 3.4e-10 rad; before the Newton polish 1.2e-4 rad).
    #[test]
    fn one_solution_is_the_planted_rotation() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let mut worst = 0.0_f64;
        for _ in 0..2000 {
            let (object, rotation, translation) = random_case(&mut rng);
            let rays = object.map(|p| (rotation * p + translation).normalize());
            let solutions = three_point_rotations(object, rays);
            assert!(
                !solutions.is_empty() && solutions.len() <= 4,
                "{solutions:?}"
            );
            let nearest = solutions
                .iter()
                .map(|r| angular_distance(r, &rotation))
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(nearest);
        }
        assert!(worst < 1e-8, "worst {worst} rad");
    }

    #[test]
    fn a_fourth_point_picks_the_planted_rotation_first() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..500 {
            let (triangle, rotation, translation) = random_case(&mut rng);
            let mut object = triangle.to_vec();
            object.push(Vector3::from_fn(|_, _| rng.random_range(-100.0..100.0)));
            let image: Vec<Vector2<f64>> = object
                .iter()
                .map(|p| {
                    let q = rotation * p + translation;
                    Vector2::new(q.x / q.z, q.y / q.z)
                })
                .collect();
            let best = p3p_rotations(&object, &image);
            assert!(angular_distance(&best[0], &rotation) < 1e-6);
        }
    }

    #[test]
    fn a_collinear_triple_gives_no_solution() {
        let object = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 1.0, 1.0),
            Vector3::new(2.0, 2.0, 2.0),
        ];
        let rays = object.map(|p| (p + Vector3::new(0.0, 0.0, 10.0)).normalize());
        assert!(three_point_rotations(object, rays).is_empty());
    }
}
