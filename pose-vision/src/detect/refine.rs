//! Sub-pixel corners: a line fitted to each side of the marker's black square by sub-pixel
//! edge points, adjacent lines intersected.
//!
//! Each edge point comes from an intensity profile across the side, sampled by bilinear
//! interpolation from inside the black frame to the white margin outside it. With the dark and
//! bright levels taken from the profile's ends, the edge sits where the normalised profile `F`
//! has as much area before as "missing" after it: `e = o_end − ∫ F`. For an edge integrated
//! over the pixel area (a camera's or the renderer's pixels) or blurred symmetrically this is
//! exact, where the pixel with the steepest gradient or the 50 % crossing are biased by up to
//! a quarter pixel; and it uses every sample, so noise averages out.
//!
//! Passes: the first starts half a pixel outside the contour's corners (the contour runs
//! through the centres of the outermost dark pixels, half a pixel inside the true edge), each
//! next one from the last one's result, at least two, until a pass moves no corner by
//! [`SETTLED_PX`] or more (at most [`MAX_PASSES`]). Two are enough for nearly every marker;
//! more for one whose contour cut a sharp corner, where the polygon fit's corner can be 10 px
//! inside the true one and the first pass's profiles near it miss the edge.

use nalgebra::Vector2;

use super::bilinear;
use crate::image::GrayImage;

/// Smallest contrast, in gray levels, between the profile's ends for it to count.
const MIN_CONTRAST: f64 = 20.0;

/// Pixels between profile samples across a side.
const PROFILE_STEP: f64 = 0.5;

/// Pixels a profile keeps from the adjacent sides: a bilinear sample reads the pixels within
/// one pixel of it, and each pixel sees half a pixel around its centre.
const CLEARANCE: f64 = 1.5;

/// A pass after the second that moves no corner by this many pixels or more is the last.
const SETTLED_PX: f64 = 0.25;

/// The most passes: a corner 10 px off at a sharp angle settles in four or five.
const MAX_PASSES: usize = 6;

/// Profiles wanted on a side however short it is (the spacing shrinks to fit them, down to
/// [`PROFILE_STEP`]).
const MIN_PROFILES: usize = 5;

/// The corners (clockwise on screen, each side black inside and white outside) refined, or
/// `None` when the first pass fails: a side shows no usable edge or its line would pass more
/// than half a cell and a pixel from the side's corners. When a later pass fails, the corners
/// of the one before. The profiles are `spacing` pixels apart along each side (closer on
/// short sides, so that each has a few).
pub(crate) fn refine(
    image: &GrayImage,
    corners: &[Vector2<f64>; 4],
    spacing: f64,
    points: &mut Vec<Vector2<f64>>,
) -> Option<[Vector2<f64>; 4]> {
    let mut current = *corners;
    for pass in 0..MAX_PASSES {
        let offset = if pass == 0 { 0.5 } else { 0.0 };
        let failed = (pass > 0).then_some(current);
        let Some(lines) = side_lines(image, &current, offset, spacing, points) else {
            return failed;
        };
        let cell = (0..4)
            .map(|k| (current[(k + 1) % 4] - current[k]).norm())
            .fold(f64::INFINITY, f64::min)
            / 6.0;
        // Each side's line is bounded, not each corner: a corner between sides that meet at
        // a sharp angle (a marker seen at a slant) moves by a side's shift over the angle's
        // sine, and the contour's corner of such an angle is pixels inside the true one.
        let bound = 0.5 * cell + 1.0 + offset;
        let strayed = (0..4).any(|k| {
            distance(lines[k], current[k]) > bound
                || distance(lines[k], current[(k + 1) % 4]) > bound
        });
        let Some(next) = corners_of(&lines).filter(|_| !strayed) else {
            return failed;
        };
        let moved = (0..4)
            .map(|k| (next[k] - current[k]).norm())
            .fold(0.0, f64::max);
        current = next;
        if pass >= 1 && moved < SETTLED_PX {
            break;
        }
    }
    Some(current)
}

/// One pass: the four sides' lines from profiles centred `offset` pixels outside `c`.
fn side_lines(
    image: &GrayImage,
    c: &[Vector2<f64>; 4],
    offset: f64,
    spacing: f64,
    points: &mut Vec<Vector2<f64>>,
) -> Option<[Line; 4]> {
    let mut lines = [(Vector2::zeros(), Vector2::zeros()); 4];
    for (k, line) in lines.iter_mut().enumerate() {
        // A cell across side k is a sixth of the shorter adjacent side (foreshortening makes
        // it differ from a sixth of side k itself).
        let across = (c[k] - c[(k + 3) % 4])
            .norm()
            .min((c[(k + 2) % 4] - c[(k + 1) % 4]).norm());
        let side = Side {
            before: c[(k + 3) % 4],
            a: c[k],
            b: c[(k + 1) % 4],
            after: c[(k + 2) % 4],
        };
        *line = side_line(image, &side, across / 6.0, offset, spacing, points)?;
    }
    Some(lines)
}

/// The corners where adjacent lines meet, `None` when two are (nearly) parallel.
fn corners_of(lines: &[Line; 4]) -> Option<[Vector2<f64>; 4]> {
    let mut out = [Vector2::zeros(); 4];
    for (k, corner) in out.iter_mut().enumerate() {
        *corner = intersect(lines[(k + 3) % 4], lines[k])?;
    }
    Some(out)
}

/// A line: a point on it and its unit direction.
type Line = (Vector2<f64>, Vector2<f64>);

/// Side `a → b` of a quadrilateral, with the corners before `a` and after `b`.
struct Side {
    before: Vector2<f64>,
    a: Vector2<f64>,
    b: Vector2<f64>,
    after: Vector2<f64>,
}

/// The line through the edge points of `side`, whose cells are `cell` pixels across it.
fn side_line(
    image: &GrayImage,
    side: &Side,
    cell: f64,
    offset: f64,
    spacing: f64,
    points: &mut Vec<Vector2<f64>>,
) -> Option<Line> {
    let (a, b) = (side.a, side.b);
    let length = (b - a).norm();
    if !(length.is_finite() && length > 0.0) {
        return None;
    }
    let d = (b - a) / length;
    // Outward for corners clockwise on screen (y down).
    let n = Vector2::new(d.y, -d.x);
    // Half a cell each way stays within the black frame and the white margin.
    let reach = (0.5 * cell).clamp(1.5, 4.0);
    let steps = (2.0 * reach / PROFILE_STEP).round() as usize;
    // The profiles' inner halves keep clear of the adjacent sides.
    let depth = reach - offset;
    let start = clearance(d, -n, outward_normal(side.before, a), depth);
    let end = length - clearance(-d, -n, outward_normal(b, side.after), depth);
    // (A side of zero length before or after gives NaN: no profile either.)
    if start.is_nan() || end.is_nan() || end < start {
        return None;
    }
    let spacing = spacing
        .min((end - start) / (MIN_PROFILES - 1) as f64)
        .max(PROFILE_STEP);
    points.clear();
    let mut s = start;
    while s <= end {
        let base = a + d * s + n * (offset - reach);
        // Near the image's edge a profile ends where the image does, if a pixel of margin
        // beyond the expected edge is left (a marker a few pixels from the border is still
        // refined); with less it is left out.
        let readable = readable_along(image, base, n);
        let steps = if readable >= 2.0 * reach {
            steps
        } else if readable - reach >= 1.0 {
            (readable / PROFILE_STEP) as usize
        } else {
            0
        };
        if steps > 0
            && let Some(e) = edge_in_profile(image, base, n, steps)
        {
            points.push(base + n * e);
        }
        s += spacing;
    }
    let line = fit_line(points)?;
    // Once more without the points off the line (an occluder, a neighbouring edge), if enough
    // remain.
    points.retain(|p| distance(line, *p) < 0.5);
    Some(fit_line(points).unwrap_or(line))
}

/// How far from `p` along the unit vector `n` bilinear samples can be read: up to the last
/// pixel centres with a right and a lower neighbour.
fn readable_along(image: &GrayImage, p: Vector2<f64>, n: Vector2<f64>) -> f64 {
    let within = |v: f64, dv: f64, size: usize| {
        let last = size as f64 - 1.0 - 1e-9;
        if dv > 1e-12 {
            (last - v) / dv
        } else if dv < -1e-12 {
            v / -dv
        } else {
            f64::INFINITY
        }
    };
    within(p.x, n.x, image.width()).min(within(p.y, n.y, image.height()))
}

/// How far from a corner, along a side leaving it in direction `along`, a profile must lie for
/// its inner half (up to `depth` pixels in direction `inward`) to keep [`CLEARANCE`] pixels
/// inside the corner's other side, whose unit outward normal is `normal`. Infinite for sides
/// that meet at a nearly flat or reflex angle.
fn clearance(along: Vector2<f64>, inward: Vector2<f64>, normal: Vector2<f64>, depth: f64) -> f64 {
    // A point `s` along and `t` inward lies `s·sin θ − t·(inward · normal)` inside the other
    // side, θ the angle between the sides.
    let sin = -along.dot(&normal);
    if sin < 0.1 {
        return f64::INFINITY;
    }
    (CLEARANCE + depth * inward.dot(&normal).max(0.0)) / sin
}

/// The outward unit normal of side `p → q` of a quadrilateral clockwise on screen.
fn outward_normal(p: Vector2<f64>, q: Vector2<f64>) -> Vector2<f64> {
    let d = (q - p).normalize();
    Vector2::new(d.y, -d.x)
}

/// The edge's distance from `base` along `n` by the area rule, or `None` for a profile
/// without contrast or outside the image.
fn edge_in_profile(
    image: &GrayImage,
    base: Vector2<f64>,
    n: Vector2<f64>,
    steps: usize,
) -> Option<f64> {
    let mut profile = [0.0f64; 20];
    let profile = profile.get_mut(..=steps)?;
    bilinear::profile(image, base, n, PROFILE_STEP, profile)?;
    let dark = 0.5 * (profile[0] + profile[1]);
    let bright = 0.5 * (profile[steps] + profile[steps - 1]);
    edge_by_area(profile, dark, bright, PROFILE_STEP)
}

/// The area rule on `profile` (samples `step` pixels apart, dark to bright, with plateau levels
/// `dark` and `bright`): the edge's distance from the first sample, where the normalised
/// profile has as much area before it as missing after it; `None` below [`MIN_CONTRAST`].
pub(super) fn edge_by_area(profile: &[f64], dark: f64, bright: f64, step: f64) -> Option<f64> {
    let steps = profile.len().checked_sub(1).filter(|&n| n > 0)?;
    let contrast = bright - dark;
    if contrast < MIN_CONTRAST {
        return None;
    }
    let f = |v: f64| ((v - dark) / contrast).clamp(0.0, 1.0);
    let inner: f64 = profile[1..steps].iter().map(|&v| f(v)).sum();
    let area = step * (0.5 * (f(profile[0]) + f(profile[steps])) + inner);
    Some(steps as f64 * step - area)
}

/// The total-least-squares line through `points`: centroid and principal direction; `None`
/// for fewer than three points.
fn fit_line(points: &[Vector2<f64>]) -> Option<Line> {
    if points.len() < 3 {
        return None;
    }
    let m = points.iter().sum::<Vector2<f64>>() / points.len() as f64;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in points {
        let q = p - m;
        (sxx, sxy, syy) = (sxx + q.x * q.x, sxy + q.x * q.y, syy + q.y * q.y);
    }
    // The principal axis of the 2 × 2 scatter matrix.
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    Some((m, Vector2::new(angle.cos(), angle.sin())))
}

/// The distance of `q` from a line.
fn distance((p, d): Line, q: Vector2<f64>) -> f64 {
    let r = q - p;
    (r.x * d.y - r.y * d.x).abs()
}

/// The intersection of two lines, `None` when (nearly) parallel.
fn intersect((p1, d1): Line, (p2, d2): Line) -> Option<Vector2<f64>> {
    let cross = d1.x * d2.y - d1.y * d2.x;
    if cross.abs() < 1e-6 {
        return None;
    }
    let r = p2 - p1;
    let t = (r.x * d2.y - r.y * d2.x) / cross;
    Some(p1 + d1 * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A black quadrilateral (clockwise corners, pixel-centre coordinates) on white, 8 × 8
    /// samples per pixel.
    fn filled(q: &[Vector2<f64>; 4], width: usize, height: usize) -> GrayImage {
        let inside = |p: Vector2<f64>| {
            (0..4).all(|k| {
                let (a, b) = (q[k], q[(k + 1) % 4]);
                (b - a).perp(&(p - a)) >= 0.0
            })
        };
        GrayImage::from_fn(width, height, |x, y| {
            let white = (0..64)
                .filter(|s| {
                    let offset = Vector2::new(f64::from(s % 8), f64::from(s / 8)) / 8.0;
                    !inside(Vector2::new(x as f64 - 0.4375, y as f64 - 0.4375) + offset)
                })
                .count();
            (20 + white * 200 / 64) as u8
        })
    }

    #[test]
    fn a_corner_cut_short_at_a_sharp_angle_is_found_again() {
        // Corner 0's sides meet at 34°; the polygon fit of a noisy contour can put it 10 px
        // back along one side or past the tip, which turns the other side's line by degrees.
        let v = |x: f64, y: f64| Vector2::new(x, y);
        let truth = [
            v(30.3, 160.2),
            v(200.1, 60.4),
            v(215.2, 120.3),
            v(200.4, 170.1),
        ];
        let image = filled(&truth, 240, 200);
        let mut points = Vec::new();
        for towards in [truth[3], truth[1]] {
            // Back along a side, or beyond the tip (a contour merged with a dark background).
            // 12 px beyond is past the first pass's bound: refused, not refined wrongly.
            for shift in [-12.0, -6.0, 6.0, 12.0] {
                let mut start = truth;
                start[0] += shift * (towards - truth[0]).normalize();
                let Some(refined) = refine(&image, &start, 1.0, &mut points) else {
                    assert_eq!(shift, 12.0);
                    continue;
                };
                // Two passes leave 0.027 px from 12 px back toward corner 3; more, 0.010.
                for (r, t) in refined.iter().zip(&truth) {
                    assert!((r - t).norm() < 0.02, "{shift} px: {r:?} against {t:?}");
                }
            }
        }
        // Corners already right take the two passes and stay.
        let again = refine(&image, &truth, 1.0, &mut points).expect("refined");
        for (r, t) in again.iter().zip(&truth) {
            assert!((r - t).norm() < 0.05, "{r:?} against {t:?}");
        }
    }

    /// A square whose left side is 3 px from the image's edge: the profiles across that side
    /// end at the edge, and every corner is refined (they used to be left as the contour's).
    #[test]
    fn a_side_near_the_image_edge_is_refined() {
        let v = |x: f64, y: f64| Vector2::new(x, y);
        for left in [2.6, 3.1, 4.3] {
            let truth = [
                v(left, 20.4),
                v(left + 50.0, 20.9),
                v(left + 49.5, 70.2),
                v(left - 0.3, 69.8),
            ];
            let image = filled(&truth, 90, 90);
            // The contour's corners: about half a pixel inside.
            let centre = truth.iter().sum::<Vector2<f64>>() / 4.0;
            let start = truth.map(|t| t + 0.7 * (centre - t).normalize());
            let refined = refine(&image, &start, 1.0, &mut Vec::new()).expect("refined");
            for (r, t) in refined.iter().zip(&truth) {
                assert!((r - t).norm() < 0.05, "left {left}: {r:?} against {t:?}");
            }
        }
    }
}
