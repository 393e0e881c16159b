//! Synthetic images for the detector's tests: a marker pasted on a canvas, and 1008 images of
//! noise and texture in which nothing may be detected.

use pose_vision::GrayImage;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A `w × h` canvas of `background` with `marker` pasted at (x0, y0), clipped.
pub fn pasted(
    marker: &GrayImage,
    w: usize,
    h: usize,
    background: u8,
    x0: i64,
    y0: i64,
) -> GrayImage {
    GrayImage::from_fn(w, h, |x, y| {
        let (mx, my) = (x as i64 - x0, y as i64 - y0);
        if mx < 0 || my < 0 {
            return background;
        }
        marker.get(mx as usize, my as usize).unwrap_or(background)
    })
}

/// A box blur of radius `r`, `passes` times (close to a Gaussian for 3 passes).
fn blurred(image: &GrayImage, r: usize, passes: usize) -> GrayImage {
    let (w, h) = (image.width(), image.height());
    (0..passes).fold(image.clone(), |img, _| {
        let mean = |get: &dyn Fn(usize) -> u8, i: usize, n: usize| {
            let (lo, hi) = (i.saturating_sub(r), (i + r).min(n - 1));
            let sum: u32 = (lo..=hi).map(|k| u32::from(get(k))).sum();
            (sum / (hi - lo + 1) as u32) as u8
        };
        let across = GrayImage::from_fn(w, h, |x, y| mean(&|k| img.get(k, y).unwrap(), x, w));
        GrayImage::from_fn(w, h, |x, y| mean(&|k| across.get(x, k).unwrap(), y, h))
    })
}

/// 1000 images of 160 × 120 (uniform and blurred noise stretched to the full range, ramps,
/// checkerboards, stripes at any angle, blank) and 8 of 640 × 480 (noise, blurred noise),
/// from a fixed seed.
pub fn noise_and_texture_images() -> Vec<GrayImage> {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (w, h) = (160, 120);
    let mut images = Vec::new();
    for k in 0..1000 {
        let image = match k % 10 {
            0 | 1 => GrayImage::from_fn(w, h, |_, _| rng.random()),
            2..=5 => {
                let noise = GrayImage::from_fn(w, h, |_, _| rng.random());
                // Stretched back to the full range, so the threshold sees strong structure.
                let b = blurred(&noise, 1 + k % 7, 3);
                let (lo, hi) = b
                    .pixels()
                    .iter()
                    .fold((255u8, 0u8), |(l, u), &p| (l.min(p), u.max(p)));
                let span = f64::from(hi.saturating_sub(lo).max(1));
                GrayImage::from_fn(w, h, |x, y| {
                    ((f64::from(b.get(x, y).unwrap() - lo) / span) * 255.0) as u8
                })
            }
            6 => {
                let (gx, gy, c): (f64, f64, f64) = (
                    rng.random_range(-2.0..2.0),
                    rng.random_range(-2.0..2.0),
                    rng.random_range(0.0..255.0),
                );
                GrayImage::from_fn(w, h, |x, y| {
                    (c + gx * x as f64 + gy * y as f64).rem_euclid(256.0) as u8
                })
            }
            7 => {
                let period = rng.random_range(2..40);
                let (dx, dy) = (rng.random_range(0..period), rng.random_range(0..period));
                GrayImage::from_fn(w, h, |x, y| {
                    if ((x + dx) / period + (y + dy) / period) % 2 == 0 {
                        20
                    } else {
                        235
                    }
                })
            }
            8 => {
                let (period, angle) = (
                    rng.random_range(2.0..30.0),
                    rng.random_range(0.0..std::f64::consts::PI),
                );
                let (c, s) = (angle.cos(), angle.sin());
                GrayImage::from_fn(w, h, |x, y| {
                    if ((c * x as f64 + s * y as f64) / period).floor() as i64 % 2 == 0 {
                        10
                    } else {
                        245
                    }
                })
            }
            _ => GrayImage::filled(w, h, rng.random()),
        };
        images.push(image);
    }
    for k in 0..8 {
        let noise = GrayImage::from_fn(640, 480, |_, _| rng.random());
        images.push(if k % 2 == 0 {
            noise
        } else {
            blurred(&noise, k, 3)
        });
    }
    images
}
