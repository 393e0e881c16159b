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
//! A crop is the region grown by the largest threshold window's radius and a few pixels, so
//! that inside its *exact zone* — the crop less that radius and two pixels on each side that is
//! not the image's edge — the thresholds, and so the borders and candidates, are the full
//! image's. Only candidates with their corners in the exact zone are kept: a crop finds what
//! the default mode finds there, and nothing its cut edges make.

use nalgebra::Vector2;

use super::quad::Candidate;
use crate::image::GrayImage;

/// A candidate with a side shorter than this many full-image pixels is small: up to about
/// 31 px, the shrunk contour missed 5 % of the markers.
const SMALL_SIDE_PX: f64 = 32.0;

/// Whether a candidate (its corners in the full image) is small.
pub(crate) fn is_small(c: &[Vector2<f64>; 4]) -> bool {
    (0..4).any(|k| (c[k] - c[(k + 1) % 4]).norm_squared() < SMALL_SIDE_PX * SMALL_SIDE_PX)
}

/// Pixels beyond the exact zone on each side of a crop: the region's box comes from the shrunk
/// image, so a marker may reach a block past it, and its border's neighbours must be exact too.
const SLACK: usize = 2;

/// A rectangle of full-image pixels, `x0..x1` × `y0..y1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Region {
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
}

impl Region {
    /// The pixels of a candidate's corners' bounding box, a pixel more each side (the corners
    /// of a shrunk contour are a block off).
    pub(crate) fn around(c: &[Vector2<f64>; 4]) -> Self {
        let (mut lo, mut hi) = (c[0], c[0]);
        for p in &c[1..] {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        // Candidates' corners are inside the image (the border gate), so not negative.
        let at_least_0 = |v: f64| v.max(0.0) as usize;
        Self {
            x0: at_least_0(lo.x - 1.0),
            y0: at_least_0(lo.y - 1.0),
            x1: at_least_0(hi.x + 2.0),
            y1: at_least_0(hi.y + 2.0),
        }
    }

    /// The region's centre, pixel-centre coordinates.
    fn centre(&self) -> Vector2<f64> {
        Vector2::new(
            0.5 * (self.x0 + self.x1) as f64 - 0.5,
            0.5 * (self.y0 + self.y1) as f64 - 0.5,
        )
    }

    fn overlaps(&self, o: &Self) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    fn union(&self, o: &Self) -> Self {
        Self {
            x0: self.x0.min(o.x0),
            y0: self.y0.min(o.y0),
            x1: self.x1.max(o.x1),
            y1: self.y1.max(o.y1),
        }
    }

    fn width(&self) -> usize {
        self.x1 - self.x0
    }

    fn height(&self) -> usize {
        self.y1 - self.y0
    }
}

/// The crops to trace for `regions`: those whose centre is inside none of `found` (each
/// marker's corners, clockwise on screen), grown by `radius + SLACK` pixels and clipped to the
/// `width × height` image, overlapping ones merged (so no pixel is traced twice), in a
/// deterministic order.
pub(crate) fn crops(
    regions: &[Region],
    found: &[[Vector2<f64>; 4]],
    radius: usize,
    width: usize,
    height: usize,
) -> Vec<Region> {
    let grow = radius + 2 * SLACK;
    let mut crops: Vec<Region> = regions
        .iter()
        .filter(|r| !found.iter().any(|q| inside(q, r.centre())))
        .map(|r| Region {
            x0: r.x0.saturating_sub(grow),
            y0: r.y0.saturating_sub(grow),
            x1: (r.x1 + grow).min(width),
            y1: (r.y1 + grow).min(height),
        })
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

/// `crop`'s pixels of `image` into `out`.
pub(crate) fn copy(image: &GrayImage, crop: &Region, out: &mut GrayImage) {
    let w = image.width();
    let px = image.pixels();
    let dst = out.reshape(crop.width(), crop.height());
    for (y, row) in dst.chunks_exact_mut(crop.width().max(1)).enumerate() {
        let start = (crop.y0 + y) * w + crop.x0;
        row.copy_from_slice(&px[start..start + crop.width()]);
    }
}

/// The crop's candidates (traced in the crop's own coordinates) moved into the full image's,
/// appended to `out`, those with a corner outside the crop's exact zone left out.
pub(crate) fn keep_exact(
    traced: &[Candidate],
    crop: &Region,
    radius: usize,
    width: usize,
    height: usize,
    out: &mut Vec<Candidate>,
) {
    let cut = (radius + SLACK) as f64;
    // A side on the image's edge is exact: the crop's thresholds replicate the same pixels.
    let lo_x = if crop.x0 == 0 { f64::MIN } else { cut };
    let lo_y = if crop.y0 == 0 { f64::MIN } else { cut };
    let hi_x = if crop.x1 == width {
        f64::MAX
    } else {
        crop.width() as f64 - 1.0 - cut
    };
    let hi_y = if crop.y1 == height {
        f64::MAX
    } else {
        crop.height() as f64 - 1.0 - cut
    };
    let offset = Vector2::new(crop.x0 as f64, crop.y0 as f64);
    for c in traced {
        let exact = c
            .corners
            .iter()
            .all(|p| (lo_x..=hi_x).contains(&p.x) && (lo_y..=hi_y).contains(&p.y));
        if exact {
            out.push(Candidate {
                corners: c.corners.map(|p| p + offset),
                perimeter: c.perimeter,
            });
        }
    }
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
            region(50, 50, 60, 60),   // grown by 3 + 4: 43..67
            region(64, 50, 70, 60),   // 57..77: overlaps the previous one
            region(90, 90, 100, 100), // clipped at the 100 × 100 image's edge
        ];
        let crops = crops(&regions, &[marker], 3, 100, 100);
        assert_eq!(crops, [region(43, 43, 77, 67), region(83, 83, 100, 100)]);
    }

    #[test]
    fn only_candidates_in_the_exact_zone_are_kept_in_image_coordinates() {
        let v = |x: f64, y: f64| Vector2::new(x, y);
        let square = |x: f64, y: f64, s: f64| Candidate {
            corners: [v(x, y), v(x + s, y), v(x + s, y + s), v(x, y + s)],
            perimeter: 4 * s as usize,
        };
        // A 40 × 40 crop at (10, 0) of a 100 × 100 image; radius 3: the exact zone is
        // x 5..=34 inside the crop, and any y from the top (the image's edge) to 34.
        let crop = region(10, 0, 50, 40);
        let traced = [
            square(5.0, 0.0, 10.0),
            square(4.0, 10.0, 10.0),
            square(20.0, 20.0, 15.0),
        ];
        let mut kept = Vec::new();
        keep_exact(&traced, &crop, 3, 100, 100, &mut kept);
        assert_eq!(kept, [square(15.0, 0.0, 10.0)]);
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
