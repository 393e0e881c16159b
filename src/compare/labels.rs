//! Where each point's name goes in a panel of the Pareto plot: beside its point, at the first
//! of eight places around it that stays inside the panel and covers neither a name already
//! placed nor any point; nowhere when none is free. Variants often land on the same or nearly
//! the same spot (one nonzero term, the same error), and names written at one fixed offset
//! then printed over one another; a name left out is still in the figure's legend.

/// A rectangle of pixels, `x0..x1` × `y0..y1` (y down, as the backends count).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Rect {
    pub x0: i32,
    pub y0: i32,
    pub x1: i32,
    pub y1: i32,
}

impl Rect {
    /// The `w × h` rectangle with its top-left corner at `(x, y)`.
    fn at((x, y): (i32, i32), (w, h): (i32, i32)) -> Self {
        Self {
            x0: x,
            y0: y,
            x1: x + w,
            y1: y + h,
        }
    }

    fn overlaps(&self, o: &Self) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    fn within(&self, o: &Self) -> bool {
        o.x0 <= self.x0 && self.x1 <= o.x1 && o.y0 <= self.y0 && self.y1 <= o.y1
    }
}

/// Pixels between a point's marker and its name.
const GAP: i32 = 2;

/// For names of `sizes[i]` (width, height) beside `points[i]` (marker centres, pixels), with
/// markers of `radius` pixels, inside `area`: each name's top-left corner as an offset from
/// its point, or `None` where no place is free. Points earlier in the list choose first (the
/// paper's baseline is the first variant), and a point's first choice is to the right of it,
/// centred, where a reader looks first.
pub(super) fn place_labels(
    points: &[(i32, i32)],
    sizes: &[(u32, u32)],
    radius: i32,
    area: Rect,
) -> Vec<Option<(i32, i32)>> {
    let markers: Vec<Rect> = points
        .iter()
        .map(|&(x, y)| Rect {
            x0: x - radius,
            y0: y - radius,
            x1: x + radius + 1,
            y1: y + radius + 1,
        })
        .collect();
    let mut placed: Vec<Rect> = Vec::with_capacity(points.len());
    points
        .iter()
        .zip(sizes)
        .map(|(&(x, y), &(w, h))| {
            let size = (to_pixels(w), to_pixels(h));
            let offset = candidates(size, radius + GAP)
                .into_iter()
                .find(|&(dx, dy)| {
                    let rect = Rect::at((x + dx, y + dy), size);
                    rect.within(&area)
                        && !placed.iter().any(|p| p.overlaps(&rect))
                        && !markers.iter().any(|m| m.overlaps(&rect))
                })?;
            placed.push(Rect::at((x + offset.0, y + offset.1), size));
            Some(offset)
        })
        .collect()
}

fn to_pixels(v: u32) -> i32 {
    i32::try_from(v).unwrap_or(i32::MAX / 4)
}

/// The eight top-left offsets of a `w × h` name `d` pixels clear of its point: right, right
/// above, right below, left, left above, left below, above, below.
fn candidates((w, h): (i32, i32), d: i32) -> [(i32, i32); 8] {
    let (mid, above, below) = (-h / 2, -h - d / 2, d / 2);
    [
        (d, mid),
        (d, above),
        (d, below),
        (-d - w, mid),
        (-d - w, above),
        (-d - w, below),
        (-w / 2, -d - h),
        (-w / 2, d),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const AREA: Rect = Rect {
        x0: 0,
        y0: 0,
        x1: 400,
        y1: 300,
    };

    /// The rectangles of the names placed.
    fn boxes(points: &[(i32, i32)], sizes: &[(u32, u32)], radius: i32) -> Vec<Rect> {
        let offsets = place_labels(points, sizes, radius, AREA);
        assert_eq!(offsets.len(), points.len());
        points
            .iter()
            .zip(sizes)
            .zip(offsets)
            .filter_map(|((&(x, y), &(w, h)), o)| {
                o.map(|(dx, dy)| Rect::at((x + dx, y + dy), (w as i32, h as i32)))
            })
            .collect()
    }

    /// No two names overlap, none leaves the area and none covers a marker.
    fn assert_clear(points: &[(i32, i32)], placed: &[Rect], radius: i32) {
        for (i, a) in placed.iter().enumerate() {
            assert!(a.within(&AREA), "{a:?} leaves the area");
            for b in &placed[i + 1..] {
                assert!(!a.overlaps(b), "{a:?} overlaps {b:?}");
            }
            for &(x, y) in points {
                let marker = Rect {
                    x0: x - radius,
                    y0: y - radius,
                    x1: x + radius + 1,
                    y1: y + radius + 1,
                };
                assert!(!a.overlaps(&marker), "{a:?} covers the point at ({x}, {y})");
            }
        }
    }

    #[test]
    fn a_lone_point_is_named_to_its_right_centred() {
        let offsets = place_labels(&[(100, 100)], &[(50, 12)], 5, AREA);
        assert_eq!(offsets, [Some((7, -6))]);
    }

    #[test]
    fn a_name_that_would_leave_the_area_goes_to_the_left() {
        let offsets = place_labels(&[(380, 100)], &[(50, 12)], 5, AREA);
        assert_eq!(offsets, [Some((-57, -6))]);
    }

    #[test]
    fn points_on_one_spot_each_get_a_name_of_their_own_while_room_lasts() {
        let points = [(200, 150); 3];
        let sizes = [(60, 12); 3];
        let placed = boxes(&points, &sizes, 5);
        assert_eq!(placed.len(), 3);
        assert_clear(&points, &placed, 5);
    }

    #[test]
    fn crowds_leave_names_out_rather_than_print_them_over_each_other() {
        let points = [(200, 150); 40];
        let sizes = [(80, 12); 40];
        let placed = boxes(&points, &sizes, 5);
        assert!((4..40).contains(&placed.len()), "{} placed", placed.len());
        assert_clear(&points, &placed, 5);
    }

    #[test]
    fn random_scatters_never_give_overlapping_names() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..300 {
            let n = rng.random_range(1..15);
            let points: Vec<(i32, i32)> = (0..n)
                .map(|_| (rng.random_range(0..400), rng.random_range(0..300)))
                .collect();
            let sizes: Vec<(u32, u32)> = (0..n)
                .map(|_| (rng.random_range(20..120), rng.random_range(8..16)))
                .collect();
            let placed = boxes(&points, &sizes, 5);
            assert_clear(&points, &placed, 5);
        }
    }
}
