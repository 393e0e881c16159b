//! Deterministic images without markers, for a detector's "no false detections" tests:
//! noise, blurred noise, natural-looking texture, stripes, checkerboards, gradients and blank
//! frames. The same kind, size and seed give the same image bit for bit.
//!
//! ```
//! use pose_vision::render::{clutter_image, clutter_kinds};
//! // 1000 varied images, 160 × 120: every kind in turn, parameters drawn from the seed.
//! for (i, kind) in clutter_kinds(1000, 7).iter().enumerate().take(12) {
//!     let image = clutter_image(kind, 160, 120, i as u64).unwrap();
//!     assert_eq!((image.width(), image.height()), (160, 120));
//! }
//! ```

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::effects::{blur, quantise};
use super::params::in_range;
use super::texture::{ValueNoise, splitmix};
use crate::error::{Result, VisionError};
use crate::image::{GrayImage, MAX_PIXELS};

/// What a clutter image shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Clutter {
    /// One level everywhere.
    Blank {
        /// The level.
        level: u8,
    },
    /// Independent levels, uniform over 0–255: the worst case for a thresholding detector.
    UniformNoise,
    /// Uniform noise blurred with a Gaussian of `sigma_px` (0.3 to 20), stretched back to
    /// about its original contrast: blobs of about that size.
    BlurredNoise {
        /// Standard deviation of the blur, px.
        sigma_px: f64,
    },
    /// Fractal value noise (4 octaves) over the whole range: a natural-looking texture.
    ValueNoise {
        /// Size of the largest features, px (1 to 10 000).
        scale_px: f64,
    },
    /// Black and white stripes, antialiased.
    Stripes {
        /// Width of a black and a white stripe together, px (2 to 10 000).
        period_px: f64,
        /// Direction across the stripes, degrees (−360 to 360).
        angle_deg: f64,
    },
    /// A black and white checkerboard, axis-aligned, offset by the seed.
    Checkerboard {
        /// Side of a square, px (1 to 10 000).
        cell_px: f64,
    },
    /// A linear ramp from black to white across the image.
    Gradient {
        /// Direction in which it brightens, degrees (−360 to 360).
        angle_deg: f64,
    },
}

/// A `width × height` image of `kind`; `seed` chooses the noise, the texture and the offset
/// of the patterns.
///
/// # Errors
/// [`VisionError::InvalidParameter`] for a zero side, more than [`MAX_PIXELS`] pixels, or a
/// parameter of `kind` out of its range (named as `kind.sigma_px` and so on).
pub fn clutter_image(kind: &Clutter, width: usize, height: usize, seed: u64) -> Result<GrayImage> {
    if width == 0 || height == 0 || width.checked_mul(height).is_none_or(|n| n > MAX_PIXELS) {
        return Err(VisionError::invalid(
            "size",
            format!("{width} × {height}"),
            format!("both sides ≥ 1 and at most {MAX_PIXELS} pixels"),
        ));
    }
    check(kind)?;
    // The seed's own offset of the patterns, so that seeds differ for them too.
    let shift = |k: u64| (splitmix(seed ^ k) >> 11) as f64 / (1u64 << 53) as f64;
    let (du, dv) = (shift(1), shift(2));
    let at = |f: &dyn Fn(f64, f64) -> f64| {
        let mut levels = Vec::with_capacity(width * height);
        for y in 0..height {
            levels.extend((0..width).map(|x| f(x as f64, y as f64)));
        }
        levels
    };
    let levels = match *kind {
        Clutter::Blank { level } => vec![f64::from(level); width * height],
        Clutter::UniformNoise => uniform_noise(width * height, seed),
        Clutter::BlurredNoise { sigma_px } => {
            let mut levels = uniform_noise(width * height, seed);
            blur(&mut levels, width, sigma_px);
            // Blurring n independent values averages about 4πσ² of them: their spread
            // shrinks by √(4πσ²), which the stretch undoes.
            let gain = (4.0 * std::f64::consts::PI * sigma_px * sigma_px)
                .sqrt()
                .max(1.0);
            levels.iter().map(|v| 127.5 + (v - 127.5) * gain).collect()
        }
        Clutter::ValueNoise { scale_px } => {
            let noise = ValueNoise::new(seed, scale_px);
            at(&|x, y| 127.5 + 127.5 * noise.signed(x, y))
        }
        Clutter::Stripes {
            period_px,
            angle_deg,
        } => {
            let (sin, cos) = angle_deg.to_radians().sin_cos();
            at(&|x, y| {
                let phase = (x * cos + y * sin) / period_px + du;
                255.0 * square_wave(phase, 1.0 / period_px)
            })
        }
        Clutter::Checkerboard { cell_px } => at(&|x, y| {
            let (a, b) = (x / cell_px + du, y / cell_px + dv);
            let (sa, sb) = (
                2.0 * square_wave(a / 2.0, 0.5 / cell_px) - 1.0,
                2.0 * square_wave(b / 2.0, 0.5 / cell_px) - 1.0,
            );
            127.5 + 127.5 * sa * sb
        }),
        Clutter::Gradient { angle_deg } => {
            let (sin, cos) = angle_deg.to_radians().sin_cos();
            let (cx, cy) = ((width as f64 - 1.0) / 2.0, (height as f64 - 1.0) / 2.0);
            let reach = (cos.abs() * cx + sin.abs() * cy).max(1e-9);
            at(&|x, y| 127.5 + 127.5 * ((x - cx) * cos + (y - cy) * sin) / reach)
        }
    };
    GrayImage::from_pixels(width, height, quantise(&levels))
}

/// `count` clutter kinds that go round the kinds (per 16: 2 uniform noise, 4 blurred noise,
/// 4 value noise, 2 stripes, 2 checkerboards, 1 gradient, 1 blank), their parameters drawn from ChaCha8 seeded with `seed`: blur 0.5–4 px, texture
/// scales 4–80 px, stripe periods 3–40 px, squares 3–60 px, any direction.
pub fn clutter_kinds(count: usize, seed: u64) -> Vec<Clutter> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|i| match i % 8 {
            0 => Clutter::UniformNoise,
            1 | 5 => Clutter::BlurredNoise {
                sigma_px: rng.random_range(0.5..4.0),
            },
            2 | 6 => Clutter::ValueNoise {
                scale_px: rng.random_range(4.0..80.0),
            },
            3 => Clutter::Stripes {
                period_px: rng.random_range(3.0..40.0),
                angle_deg: rng.random_range(0.0..180.0),
            },
            4 => Clutter::Checkerboard {
                cell_px: rng.random_range(3.0..60.0),
            },
            7 if i % 16 == 7 => Clutter::Gradient {
                angle_deg: rng.random_range(0.0..360.0),
            },
            _ => Clutter::Blank {
                level: rng.random(),
            },
        })
        .collect()
}

/// Checks the parameters of `kind`.
fn check(kind: &Clutter) -> Result<()> {
    match *kind {
        Clutter::Blank { .. } | Clutter::UniformNoise => Ok(()),
        Clutter::BlurredNoise { sigma_px } => in_range("kind.sigma_px", sigma_px, 0.3, 20.0, "px"),
        Clutter::ValueNoise { scale_px } => in_range("kind.scale_px", scale_px, 1.0, 1e4, "px"),
        Clutter::Stripes {
            period_px,
            angle_deg,
        } => {
            in_range("kind.period_px", period_px, 2.0, 1e4, "px")?;
            in_range("kind.angle_deg", angle_deg, -360.0, 360.0, "degrees")
        }
        Clutter::Checkerboard { cell_px } => in_range("kind.cell_px", cell_px, 1.0, 1e4, "px"),
        Clutter::Gradient { angle_deg } => {
            in_range("kind.angle_deg", angle_deg, -360.0, 360.0, "degrees")
        }
    }
}

/// Independent levels uniform over 0–255 (integers, as a sensor's), from ChaCha8.
fn uniform_noise(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| f64::from(rng.random::<u8>())).collect()
}

/// A square wave of period 1 in `phase`, 1 on the first half of each period, 0 on the second,
/// its edges ramped over `width` (a pixel's extent in phase) so that they are antialiased.
fn square_wave(phase: f64, width: f64) -> f64 {
    let f = phase - phase.floor();
    // Signed distance in phase to the nearer edge (at 0, ½ or 1): + on the first half.
    let inside = if f < 0.5 {
        f.min(0.5 - f)
    } else {
        -(f - 0.5).min(1.0 - f)
    };
    (0.5 + inside / width).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_is_deterministic_and_seeds_differ() {
        for kind in clutter_kinds(16, 3) {
            let a = clutter_image(&kind, 64, 48, 11).unwrap();
            assert_eq!(a, clutter_image(&kind, 64, 48, 11).unwrap(), "{kind:?}");
            let b = clutter_image(&kind, 64, 48, 12).unwrap();
            if !matches!(kind, Clutter::Blank { .. } | Clutter::Gradient { .. }) {
                assert_ne!(a, b, "{kind:?}");
            }
        }
    }

    #[test]
    fn the_kinds_look_as_described() {
        let stats = |img: &GrayImage| {
            let p = img.pixels();
            let mean = p.iter().map(|&v| f64::from(v)).sum::<f64>() / p.len() as f64;
            let var = p
                .iter()
                .map(|&v| (f64::from(v) - mean).powi(2))
                .sum::<f64>()
                / p.len() as f64;
            (mean, var.sqrt())
        };
        let img = |k: Clutter| clutter_image(&k, 200, 150, 5).unwrap();
        let (m, s) = stats(&img(Clutter::UniformNoise));
        assert!((m - 127.5).abs() < 2.0 && (s - 73.9).abs() < 2.0, "{m} {s}");
        let (m, s) = stats(&img(Clutter::BlurredNoise { sigma_px: 2.0 }));
        assert!((m - 127.5).abs() < 10.0 && s > 35.0, "{m} {s}");
        let (_, s) = stats(&img(Clutter::ValueNoise { scale_px: 20.0 }));
        assert!(s > 40.0, "{s}");
        let stripes = img(Clutter::Stripes {
            period_px: 10.0,
            angle_deg: 0.0,
        });
        // Vertical stripes: every row the same, half dark half bright.
        assert!((0..150).all(|y| stripes.get(17, y) == stripes.get(17, 0)));
        let dark = stripes.pixels().iter().filter(|&&v| v < 128).count();
        assert!((dark as f64 / 30_000.0 - 0.5).abs() < 0.06, "{dark}");
        let board = img(Clutter::Checkerboard { cell_px: 10.0 });
        assert!(board.pixels().contains(&0) && board.pixels().contains(&255));
        let ramp = img(Clutter::Gradient { angle_deg: 0.0 });
        assert_eq!((ramp.get(0, 7), ramp.get(199, 7)), (Some(0), Some(255)));
        assert_eq!(img(Clutter::Blank { level: 9 }).pixels()[1234], 9);
    }

    #[test]
    fn bad_kinds_and_sizes_are_named() {
        let e = clutter_image(&Clutter::UniformNoise, 0, 10, 1).unwrap_err();
        assert!(e.to_string().contains("size"), "{e}");
        let e = clutter_image(&Clutter::UniformNoise, 1 << 14, 1 << 14, 1).unwrap_err();
        assert!(e.to_string().contains("size"), "{e}");
        let e = clutter_image(&Clutter::BlurredNoise { sigma_px: f64::NAN }, 8, 8, 1).unwrap_err();
        assert!(e.to_string().contains("kind.sigma_px"), "{e}");
        let bad = Clutter::Stripes {
            period_px: 1.0,
            angle_deg: 0.0,
        };
        let e = clutter_image(&bad, 8, 8, 1).unwrap_err();
        assert!(e.to_string().contains("kind.period_px"), "{e}");
    }
}
