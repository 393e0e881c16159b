//! Seeded fractal value noise: a smooth, natural-looking random texture that depends only on
//! its seed, scale and the point asked for (no state, no allocation), so a backdrop can be
//! sampled ray by ray and two runs with one seed give the same image bit for bit.

/// Octaves summed: features from the scale down to an eighth of it.
const OCTAVES: u32 = 4;

/// Fractal value noise over the image plane (pixel coordinates).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ValueNoise {
    seed: u64,
    /// Size of the largest features, px (the lattice spacing of the first octave).
    scale_px: f64,
}

impl ValueNoise {
    /// Noise of `seed` whose largest features are `scale_px` wide (must be > 0, finite).
    pub fn new(seed: u64, scale_px: f64) -> Self {
        Self { seed, scale_px }
    }

    /// The noise at `(x, y)`, in `[0, 1]`: each octave's lattice values interpolated with the
    /// smoothstep, octaves of halving size weighted by halving amplitude.
    pub fn at(&self, x: f64, y: f64) -> f64 {
        let (mut sum, mut total, mut amp, mut freq) = (0.0, 0.0, 1.0, 1.0 / self.scale_px);
        for octave in 0..OCTAVES {
            sum += amp * self.lattice(octave, x * freq, y * freq);
            total += amp;
            amp *= 0.5;
            freq *= 2.0;
        }
        sum / total
    }

    /// The noise stretched to `[−1, 1]`: the octave sum clusters around ½ (its standard
    /// deviation is about 0.12), so it is scaled by 4 about ½ and clipped, giving a standard
    /// deviation near 0.5 with a few per cent of points at ±1.
    pub fn signed(&self, x: f64, y: f64) -> f64 {
        (4.0 * (self.at(x, y) - 0.5)).clamp(-1.0, 1.0)
    }

    /// One octave at lattice coordinates `(x, y)`.
    fn lattice(&self, octave: u32, x: f64, y: f64) -> f64 {
        let (x0, y0) = (x.floor(), y.floor());
        let (sx, sy) = (smoothstep(x - x0), smoothstep(y - y0));
        // Lattice indices wrap in i64: far beyond any image, so no two visible cells share one.
        let (i, j) = (x0 as i64, y0 as i64);
        let v = |di: i64, dj: i64| self.value(octave, i.wrapping_add(di), j.wrapping_add(dj));
        let top = v(0, 0) + (v(1, 0) - v(0, 0)) * sx;
        let bottom = v(0, 1) + (v(1, 1) - v(0, 1)) * sx;
        top + (bottom - top) * sy
    }

    /// The lattice value of cell `(i, j)` of `octave`, uniform in `[0, 1)`.
    fn value(&self, octave: u32, i: i64, j: i64) -> f64 {
        let mut h = splitmix(self.seed ^ u64::from(octave).wrapping_mul(0xA076_1D64_78BD_642F));
        h = splitmix(h ^ i as u64);
        h = splitmix(h ^ (j as u64).rotate_left(32));
        (h >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `3t² − 2t³`: zero slope at the lattice points, so the texture has no creases there.
fn smoothstep(t: f64) -> f64 {
    t * t * (3.0 - 2.0 * t)
}

/// SplitMix64's finaliser: a fast bijective mix whose output bits all depend on every input bit.
pub(crate) fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_seeded_bounded_and_smooth() {
        let a = ValueNoise::new(7, 16.0);
        let b = ValueNoise::new(8, 16.0);
        let mut differs = false;
        for k in 0..500 {
            let (x, y) = (k as f64 * 1.37, k as f64 * 0.91);
            let v = a.at(x, y);
            assert!((0.0..=1.0).contains(&v));
            assert_eq!(v, ValueNoise::new(7, 16.0).at(x, y));
            differs |= v != b.at(x, y);
            // A step of 0.01 px changes the value by far less than a gray level's worth.
            assert!((a.at(x + 0.01, y) - v).abs() < 0.01);
            assert!((-1.0..=1.0).contains(&a.signed(x, y)));
        }
        assert!(differs);
    }

    #[test]
    fn signed_noise_spreads_over_the_range() {
        let n = ValueNoise::new(3, 8.0);
        let values: Vec<f64> = (0..200 * 200)
            .map(|k| n.signed((k % 200) as f64, (k / 200) as f64))
            .collect();
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / values.len() as f64;
        assert!(mean.abs() < 0.1, "mean {mean}");
        assert!((0.3..0.7).contains(&var.sqrt()), "std {}", var.sqrt());
    }
}
