//! The decimated mode's second look at small markers: the regions of the small candidates
//! that the shrunk contours gave but that could not be read, and that no marker found covers,
//! are traced again at full resolution, as the default mode traces them.
//!
//! A small marker's cells are a pixel or two, and a shrunk contour's corners, a block off, can
//! put its reading off, or the shrunk image can blend its black frame with its white margin so
//! that its own border is lost (the border of its white margin is then the candidate). A few
//! such candidates per frame cost a crop of a few thousand pixels each, against the whole
//! frame's 307 200 at 640 × 480.
//!
//! A crop is the region grown by a few pixels, its threshold computed from the full image's
//! pixels around it (module `threshold`), so that its thresholds are the full image's; only its
//! borders are cut at its edges. Only candidates with their corners in its *exact zone* — the
//! crop less two pixels on each side that is not the image's edge — are kept: a crop finds
//! what the default mode finds there, and nothing its cut edges make.

use nalgebra::Vector2;

use super::quad::Candidate;
use super::region::Region;

/// A candidate with a side shorter than this many full-image pixels is small: up to about
/// 31 px, the shrunk contour missed 5 % of the markers.
const SMALL_SIDE_PX: f64 = 32.0;

/// Whether a candidate (its corners in the full image) is small.
pub(crate) fn is_small(c: &[Vector2<f64>; 4]) -> bool {
    (0..4).any(|k| (c[k] - c[(k + 1) % 4]).norm_squared() < SMALL_SIDE_PX * SMALL_SIDE_PX)
}

/// Pixels beyond the exact zone on each side of a crop, and of the zone beyond the region: the
/// region's box comes from the shrunk image, so a marker may reach a block past it, and its
/// border's neighbours must be traced too.
const SLACK: usize = 2;

/// The pixels of a candidate's corners' bounding box, a pixel more each side (the corners of a
/// shrunk contour are a block off).
pub(crate) fn around(c: &[Vector2<f64>; 4]) -> Region {
    let (mut lo, mut hi) = (c[0], c[0]);
    for p in &c[1..] {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    // Candidates' corners are inside the image (the border gate), so not negative.
    let at_least_0 = |v: f64| v.max(0.0) as usize;
    Region {
        x0: at_least_0(lo.x - 1.0),
        y0: at_least_0(lo.y - 1.0),
        x1: at_least_0(hi.x + 2.0),
        y1: at_least_0(hi.y + 2.0),
    }
}

/// The crops to trace for `regions`: those whose centre is inside none of `found` (each
/// marker's corners, clockwise on screen), grown by `2 · SLACK` pixels and clipped to the
/// `width × height` image, overlapping ones merged (so no pixel is traced twice), in a
/// deterministic order.
pub(crate) fn crops(
    regions: &[Region],
    found: &[[Vector2<f64>; 4]],
    width: usize,
    height: usize,
) -> Vec<Region> {
    let mut crops: Vec<Region> = regions
        .iter()
        .filter(|r| !found.iter().any(|q| inside(q, r.centre())))
        .map(|r| r.grown(2 * SLACK, width, height))
        .collect();
    // Merge until no two overlap: each union may overlap a crop kept before it.
    let mut merged = true;
    while merged {
        merged = false;
        let mut out: Vec<Region> = Vec::with_capacity(crops.len());
        for c in crops {
            match out.iter_mut().find(|o| o.overlaps(&c)) {
                Some(o) => {
                    *o = o.union(&c);
                    merged = true;
                }
                None => out.push(c),
            }
        }
        crops = out;
    }
    crops
}

/// Whether `p` is inside the convex quadrilateral `q` (corners clockwise on screen).
pub(crate) fn inside(q: &[Vector2<f64>; 4], p: Vector2<f64>) -> bool {
    (0..4).all(|k| {
        let (a, b) = (q[k], q[(k + 1) % 4]);
        let (u, v) = (b - a, p - a);
        u.x * v.y - u.y * v.x >= 0.0
    })
}

/// The candidates of `traced` (full-image coordinates) whose corners are all in `crop`'s exact
/// zone, appended to `out`.
pub(crate) fn keep_exact(
    traced: &[Candidate],
    crop: &Region,
    width: usize,
    height: usize,
    out: &mut Vec<Candidate>,
) {
    // A side on the image's edge is exact: the crop's borders end where the image's do.
    let inner = |lo: usize, hi: usize, size: usize| {
        let from = if lo == 0 {
            f64::MIN
        } else {
            (lo + SLACK) as f64
        };
        let to = if hi == size {
            f64::MAX
        } else {
            (hi - 1 - SLACK) as f64
        };
        from..=to
    };
    let (xs, ys) = (
        inner(crop.x0, crop.x1, width),
        inner(crop.y0, crop.y1, height),
    );
    out.extend(
        traced
            .iter()
            .filter(|c| {
                c.corners
                    .iter()
                    .all(|p| xs.contains(&p.x) && ys.contains(&p.y))
            })
            .cloned(),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn region(x0: usize, y0: usize, x1: usize, y1: usize) -> Region {
        Region { x0, y0, x1, y1 }
    }

    #[test]
    fn covered_regions_are_dropped_and_overlapping_crops_merged() {
        let v = |x: f64, y: f64| Vector2::new(x, y);
        let marker = [v(0.0, 0.0), v(30.0, 0.0), v(30.0, 30.0), v(0.0, 30.0)];
        let regions = [
            region(10, 10, 20, 20),   // inside the marker: dropped
            region(50, 50, 60, 60),   // grown by 4: 46..64
            region(62, 50, 70, 60),   // 58..74: overlaps the previous one
            region(90, 90, 100, 100), // clipped at the 100 × 100 image's edge
        ];
        let crops = crops(&regions, &[marker], 100, 100);
        assert_eq!(crops, [region(46, 46, 74, 64), region(86, 86, 100, 100)]);
    }

    #[test]
    fn only_candidates_in_the_exact_zone_are_kept_in_image_coordinates() {
        let v = |x: f64, y: f64| Vector2::new(x, y);
        let square = |x: f64, y: f64, s: f64| Candidate {
            corners: [v(x, y), v(x + s, y), v(x + s, y + s), v(x, y + s)],
            perimeter: 4.0 * s as f32,
        };
        // A 40 × 40 crop at (10, 0) of a 100 × 100 image: the exact zone is x 12..=47, and
        // any y from the top (the image's edge) to 37.
        let crop = region(10, 0, 50, 40);
        let traced = [
            square(12.0, 0.0, 35.0),
            square(11.0, 10.0, 10.0),
            square(20.0, 20.0, 18.0),
        ];
        let mut kept = Vec::new();
        keep_exact(&traced, &crop, 100, 100, &mut kept);
        assert_eq!(kept, [square(12.0, 0.0, 35.0)]);
    }

    #[test]
    fn a_point_is_inside_a_clockwise_quadrilateral() {
        let v = |x: f64, y: f64| Vector2::new(x, y);
        let q = [v(0.0, 0.0), v(10.0, 2.0), v(8.0, 9.0), v(1.0, 8.0)];
        assert!(inside(&q, v(5.0, 5.0)));
        assert!(!inside(&q, v(9.5, 8.5)));
        assert!(!inside(&q, v(-1.0, 4.0)));
    }
}
