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
//! Two passes: the first starts half a pixel outside the contour's corners (the contour runs
//! through the centres of the outermost dark pixels, half a pixel inside the true edge), the
//! second from the first's result.

use nalgebra::Vector2;

use super::bilinear;
use crate::image::GrayImage;

/// Smallest contrast, in gray levels, between the profile's ends for it to count.
const MIN_CONTRAST: f64 = 20.0;

/// Profile samples per pixel across a side.
const PROFILE_STEP: f64 = 0.5;

/// The corners (clockwise on screen, each side black inside and white outside) refined, or
/// `None` when the first pass fails: a side shows no usable edge or a corner would move by
/// more than half a cell and a pixel. When only the second pass fails, the first's corners.
/// The profiles are `spacing` pixels apart along each side.
pub(crate) fn refine(
    image: &GrayImage,
    corners: &[Vector2<f64>; 4],
    spacing: f64,
    points: &mut Vec<Vector2<f64>>,
) -> Option<[Vector2<f64>; 4]> {
    let mut current = *corners;
    for (pass, offset) in [0.5, 0.0].into_iter().enumerate() {
        let failed = (pass > 0).then_some(current);
        let Some(next) = refine_once(image, &current, offset, spacing, points) else {
            return failed;
        };
        let cell = (0..4)
            .map(|k| (current[(k + 1) % 4] - current[k]).norm())
            .fold(f64::INFINITY, f64::min)
            / 6.0;
        // A side shifted by δ moves a corner of angle θ by δ / sin θ: the bound is loose so
        // that markers seen at a slant keep their refinement.
        if (0..4).any(|k| (next[k] - current[k]).norm() > 0.5 * cell + 1.0 + offset) {
            return failed;
        }
        current = next;
    }
    Some(current)
}

/// One pass: the four sides' lines from profiles centred `offset` pixels outside `c`.
fn refine_once(
    image: &GrayImage,
    c: &[Vector2<f64>; 4],
    offset: f64,
    spacing: f64,
    points: &mut Vec<Vector2<f64>>,
) -> Option<[Vector2<f64>; 4]> {
    let mut lines = [(Vector2::zeros(), Vector2::zeros()); 4];
    for (k, line) in lines.iter_mut().enumerate() {
        // A cell across side k is a sixth of the shorter adjacent side (foreshortening makes
        // it differ from a sixth of side k itself).
        let across = (c[k] - c[(k + 3) % 4])
            .norm()
            .min((c[(k + 2) % 4] - c[(k + 1) % 4]).norm());
        let (a, b) = (c[k], c[(k + 1) % 4]);
        *line = side_line(image, a, b, across / 6.0, offset, spacing, points)?;
    }
    let mut out = [Vector2::zeros(); 4];
    for (k, corner) in out.iter_mut().enumerate() {
        *corner = intersect(lines[(k + 3) % 4], lines[k])?;
    }
    Some(out)
}

/// The line (a point and a unit direction) through the edge points of side `a → b`, whose
/// cells are `cell` pixels across it.
fn side_line(
    image: &GrayImage,
    a: Vector2<f64>,
    b: Vector2<f64>,
    cell: f64,
    offset: f64,
    spacing: f64,
    points: &mut Vec<Vector2<f64>>,
) -> Option<(Vector2<f64>, Vector2<f64>)> {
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
    // Far enough from the corners that the profile does not cross the adjacent side.
    let keep_off = reach + 1.5;
    points.clear();
    let mut s = keep_off;
    while s <= length - keep_off {
        let base = a + d * s + n * (offset - reach);
        if let Some(e) = edge_in_profile(image, base, n, steps) {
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
    let contrast = bright - dark;
    if contrast < MIN_CONTRAST {
        return None;
    }
    let f = |v: f64| ((v - dark) / contrast).clamp(0.0, 1.0);
    let inner: f64 = profile[1..steps].iter().map(|&v| f(v)).sum();
    let area = PROFILE_STEP * (0.5 * (f(profile[0]) + f(profile[steps])) + inner);
    Some(steps as f64 * PROFILE_STEP - area)
}

/// The total-least-squares line through `points`: centroid and principal direction; `None`
/// for fewer than three points.
fn fit_line(points: &[Vector2<f64>]) -> Option<(Vector2<f64>, Vector2<f64>)> {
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

fn distance((p, d): (Vector2<f64>, Vector2<f64>), q: Vector2<f64>) -> f64 {
    let r = q - p;
    (r.x * d.y - r.y * d.x).abs()
}

/// The intersection of two lines, `None` when (nearly) parallel.
fn intersect(
    (p1, d1): (Vector2<f64>, Vector2<f64>),
    (p2, d2): (Vector2<f64>, Vector2<f64>),
) -> Option<Vector2<f64>> {
    let cross = d1.x * d2.y - d1.y * d2.x;
    if cross.abs() < 1e-6 {
        return None;
    }
    let r = p2 - p1;
    let t = (r.x * d2.y - r.y * d2.x) / cross;
    Some(p1 + d1 * t)
}
