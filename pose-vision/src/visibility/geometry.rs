//! The two geometric predicates of the claim: does a line of sight pass through the body, and how
//! many distinct non-parallel planes do a set of marker normals span.

use nalgebra::Vector3;

/// Rays are tested against the body box shrunk by this much (mm), so that a ray leaving a
/// marker that lies on the surface is not counted as hitting the body it starts on.
pub const SURFACE_EPS_MM: f64 = 1e-6;

/// Whether the segment `a → b` passes through the interior of the box `|p_i| < half_i − ε`
/// ([`SURFACE_EPS_MM`]); slab method.
pub fn segment_hits_box(a: &Vector3<f64>, b: &Vector3<f64>, half: &Vector3<f64>) -> bool {
    let d = b - a;
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for i in 0..3 {
        let h = half[i] - SURFACE_EPS_MM;
        if d[i] == 0.0 {
            if a[i].abs() >= h {
                return false;
            }
            continue;
        }
        let (ta, tb) = ((-h - a[i]) / d[i], (h - a[i]) / d[i]);
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
        if t0 >= t1 {
            return false;
        }
    }
    true
}

/// Number of distinct non-parallel planes among unit normals: greedy clustering of the normals'
/// lines (a normal and its opposite are one plane's) with tolerance `tol` (radians).
pub fn distinct_planes<'a>(normals: impl IntoIterator<Item = &'a Vector3<f64>>, tol: f64) -> usize {
    let cos_tol = tol.cos();
    let mut reps: Vec<&Vector3<f64>> = Vec::new();
    for n in normals {
        if reps.iter().all(|r| r.dot(n).abs() < cos_tol) {
            reps.push(n);
        }
    }
    reps.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_box_test() {
        let h = Vector3::new(1.0, 1.0, 1.0);
        let hits = |a: [f64; 3], b: [f64; 3]| segment_hits_box(&a.into(), &b.into(), &h);
        assert!(hits([-2.0, 0.0, 0.0], [2.0, 0.0, 0.0]));
        assert!(!hits([-2.0, 1.5, 0.0], [2.0, 1.5, 0.0]));
        // Stops short of the box.
        assert!(!hits([-3.0, 0.0, 0.0], [-1.5, 0.0, 0.0]));
        // Leaving the surface outwards, or grazing along it, does not count.
        assert!(!hits([1.0, 0.0, 0.0], [5.0, 3.0, 0.0]));
        assert!(!hits([0.0, 0.0, 1.0], [5.0, 0.0, 1.0]));
        // Starting on the surface and going through the body does.
        assert!(hits([0.0, 0.0, 1.0], [5.0, 0.0, -1.0]));
    }

    #[test]
    fn distinct_planes_counts_lines_not_directions() {
        let n = [
            Vector3::z(),
            -Vector3::z(),
            Vector3::x(),
            Vector3::new(0.01, 0.0, 1.0).normalize(),
        ];
        assert_eq!(distinct_planes(&n, 5f64.to_radians()), 2);
        assert_eq!(distinct_planes(&n[..2], 5f64.to_radians()), 1);
        // 60° apart (the paper's facets against their face) is two planes.
        let facet = Vector3::new(60f64.to_radians().sin(), 0.0, 60f64.to_radians().cos());
        assert_eq!(
            distinct_planes(&[Vector3::z(), facet], 5f64.to_radians()),
            2
        );
    }
}
