//! The image effects, applied to the rendered levels (`f64`, row-major) in the renderer's
//! order: gain and gradient, then blur, then noise, then quantisation to `u8`.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::params::Gradient;

/// `level · gain · (1 + strength · s) + offset` at every pixel, `s` the signed position along
/// the gradient's direction (see [`Gradient`]).
pub(crate) fn light(levels: &mut [f64], width: usize, gain: f64, offset: f64, gradient: &Gradient) {
    let height = levels.len() / width.max(1);
    let (dy, dx) = gradient.angle_deg.to_radians().sin_cos();
    let (cx, cy) = ((width as f64 - 1.0) / 2.0, (height as f64 - 1.0) / 2.0);
    // Half the image's extent along the direction: s = ±1 at the farthest pixel centres.
    let reach = dx.abs() * cx + dy.abs() * cy;
    let scale = if reach > 0.0 {
        gradient.strength / reach
    } else {
        0.0
    };
    for (k, v) in levels.iter_mut().enumerate() {
        let (x, y) = ((k % width) as f64 - cx, (k / width) as f64 - cy);
        *v = *v * gain * (1.0 + scale * (x * dx + y * dy)) + offset;
    }
}

/// Separable Gaussian blur of standard deviation `sigma` px (a kernel of radius ⌈3σ⌉ whose
/// weights sum to 1, so flat regions keep their level); pixels beyond the border repeat the
/// border pixel. `sigma = 0` leaves the image as it is.
pub(crate) fn blur(levels: &mut [f64], width: usize, sigma: f64) {
    if sigma <= 0.0 || levels.is_empty() {
        return;
    }
    let height = levels.len() / width;
    let radius = (3.0 * sigma).ceil() as usize;
    let mut kernel: Vec<f64> = (0..=2 * radius)
        .map(|k| (-((k as f64 - radius as f64).powi(2)) / (2.0 * sigma * sigma)).exp())
        .collect();
    let total: f64 = kernel.iter().sum();
    kernel.iter_mut().for_each(|w| *w /= total);
    // One pass along rows, one along columns, each reading a copy of its line.
    let mut line = Vec::new();
    for y in 0..height {
        line.clear();
        line.extend_from_slice(&levels[y * width..(y + 1) * width]);
        for (x, out) in levels[y * width..(y + 1) * width].iter_mut().enumerate() {
            *out = convolve(&line, x, &kernel, radius);
        }
    }
    for x in 0..width {
        line.clear();
        line.extend((0..height).map(|y| levels[y * width + x]));
        for y in 0..height {
            levels[y * width + x] = convolve(&line, y, &kernel, radius);
        }
    }
}

/// The kernel applied at `at` of `line`, indices clamped to the line.
fn convolve(line: &[f64], at: usize, kernel: &[f64], radius: usize) -> f64 {
    let last = line.len() - 1;
    kernel
        .iter()
        .enumerate()
        .map(|(k, w)| w * line[(at + k).saturating_sub(radius).min(last)])
        .sum()
}

/// Adds independent Gaussian noise of standard deviation `sigma` to every level, drawn in
/// row-major order from ChaCha8 seeded with `seed` (stream 1, so it never repeats the
/// numbers another user of the seed draws from stream 0).
pub(crate) fn add_noise(levels: &mut [f64], sigma: f64, seed: u64) {
    if sigma <= 0.0 {
        return;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(1);
    for v in levels.iter_mut() {
        let z: f64 = StandardNormal.sample(&mut rng);
        *v += sigma * z;
    }
}

/// Levels rounded to the nearest integer (halves up) and clamped to `0..=255`.
pub(crate) fn quantise(levels: &[f64]) -> Vec<u8> {
    levels
        .iter()
        .map(|v| v.round().clamp(0.0, 255.0) as u8)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blur_keeps_flat_regions_and_the_mean_of_a_bump() {
        let (w, h) = (41, 31);
        let mut levels = vec![100.0; w * h];
        levels[15 * w + 20] = 1100.0;
        blur(&mut levels, w, 2.0);
        let mean = levels.iter().sum::<f64>() / (w * h) as f64;
        assert!((mean - (100.0 + 1000.0 / (w * h) as f64)).abs() < 1e-9);
        assert!((levels[0] - 100.0).abs() < 1e-12);
        // The bump spreads as a Gaussian: its peak is 1000 / (2πσ²) above the floor.
        let peak = levels[15 * w + 20] - 100.0;
        assert!((peak / (1000.0 / (2.0 * std::f64::consts::PI * 4.0)) - 1.0).abs() < 0.02);
    }

    #[test]
    fn quantise_rounds_halves_up_and_clamps() {
        assert_eq!(
            quantise(&[-3.0, 0.49, 0.5, 254.5, 300.0]),
            [0, 0, 1, 255, 255]
        );
    }
}
