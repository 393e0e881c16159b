//! Targets that read a typed case out of the bytes: fitting arbitrary numbers, and PnP on
//! arbitrary geometry.

use arbitrary::{Arbitrary, Unstructured};
use nalgebra::{Vector2, Vector3};
use ndarray::Array2;
use pose_vision::{Camera, PnpParams, Pose};
use sins_core::{Dataset, Solver, SparseModel};
use sins_solvers::{LassoMethod, LassoParams, OlsParams, StlsqParams};

use super::files::{check_pnp, polynomial};
use super::{all_finite, verdict};
use crate::{Target, Verdict};

/// Eight pseudo-random byte strings of 4 KiB, enough for the largest case to be read whole
/// (a case read from too few bytes degenerates to zeros).
fn byte_seeds(multiplier: u32) -> Vec<Vec<u8>> {
    (0..8u32)
        .map(|k| {
            (0..4096u32)
                .map(|i| (i.wrapping_add(k).wrapping_mul(multiplier) >> (8 + k)) as u8)
                .collect()
        })
        .collect()
}

/// A value from the places numeric code breaks: zero, tiny, huge, subnormal, near-equal
/// offsets (mm around 1000), and angles near ±180°.
fn edgy(u: &mut Unstructured<'_>) -> arbitrary::Result<f64> {
    // Half the values are ordinary (so that most cases get past the input checks and reach
    // the solvers), half are from the ends of the range.
    let base: f64 = match u.int_in_range(0..=11u8)? {
        0 => 0.0,
        1 | 2 => f64::from(u.int_in_range(-1000..=1000i32)?) / 10.0,
        3 | 4 => 1000.0 + f64::from(u.int_in_range(-5000..=5000i32)?) / 10.0,
        5 => 180.0 - f64::from(u.int_in_range(0..=200u16)?) / 10.0,
        6 | 7 => 10f64.powi(u.int_in_range(-310..=308i32)?),
        8 => f64::from_bits(u.arbitrary::<u64>()?),
        9 => f64::MIN_POSITIVE / f64::from(u.int_in_range(1..=1000u16)?),
        _ => u.arbitrary::<f64>()?,
    };
    Ok(if u.arbitrary::<bool>()? { -base } else { base })
}

/// Fitting and predicting on arbitrary data with an arbitrary solver and degree.
pub struct Fit;

impl Target for Fit {
    fn name(&self) -> &'static str {
        "fit"
    }

    fn seeds(&self) -> Vec<Vec<u8>> {
        byte_seeds(2654435761)
    }

    fn run(&self, input: &[u8]) -> Result<Verdict, String> {
        let mut u = Unstructured::new(input);
        let Ok(case) = FitCase::arbitrary(&mut u) else {
            return Ok(Verdict::Rejected);
        };
        let names = |p: &str, n: usize| (0..n).map(|i| format!("{p}{i}")).collect::<Vec<_>>();
        let (m, n, k) = (case.rows, case.inputs, case.targets);
        let x = Array2::from_shape_vec((m, n), case.values[..m * n].to_vec());
        let y = Array2::from_shape_vec((m, k), case.values[m * n..m * (n + k)].to_vec());
        let (Ok(x), Ok(y)) = (x, y) else {
            return Ok(Verdict::Rejected);
        };
        let Ok(data) = Dataset::new(x, y, names("x", n), names("y", k)) else {
            return Ok(Verdict::Rejected);
        };
        let Ok(solver) = case.solver() else {
            return Ok(Verdict::Rejected);
        };
        let fit = SparseModel::fit(&data, &polynomial(case.degree), solver.as_ref());
        if let Ok(model) = &fit {
            all_finite("fitted coefficients", model.coefficients().iter())?;
            if let Ok(p) = model.predict(data.inputs()) {
                all_finite("a prediction", p.iter())?;
            }
        }
        Ok(verdict(&fit))
    }
}

/// A fitting problem: a few rows of edge-case numbers and a solver configuration.
#[derive(Debug)]
struct FitCase {
    rows: usize,
    inputs: usize,
    targets: usize,
    degree: u32,
    values: Vec<f64>,
    solver: u8,
    level: f64,
    normalize: bool,
}

impl<'a> Arbitrary<'a> for FitCase {
    fn arbitrary(u: &mut Unstructured<'a>) -> arbitrary::Result<Self> {
        let rows = u.int_in_range(1..=60)?;
        let inputs = u.int_in_range(1..=4)?;
        let targets = u.int_in_range(1..=3)?;
        // One case in eight may hold NaN or infinity (which the data checks must refuse); the
        // others keep every value finite so that they reach the solvers.
        let wild = u.ratio(1, 8)?;
        let values = (0..rows * (inputs + targets))
            .map(|_| edgy(u).map(|v| if wild || v.is_finite() { v } else { 1e300 }))
            .collect::<arbitrary::Result<_>>()?;
        Ok(Self {
            rows,
            inputs,
            targets,
            degree: u.int_in_range(1..=3)?,
            values,
            solver: u.int_in_range(0..=4)?,
            level: edgy(u)?.abs(),
            normalize: u.arbitrary()?,
        })
    }
}

impl FitCase {
    fn solver(&self) -> sins_core::Result<Box<dyn Solver>> {
        Ok(match self.solver {
            0 => Box::new(
                StlsqParams::new(self.level)
                    .normalize(self.normalize)
                    .check()?,
            ),
            1 => Box::new(OlsParams::new().normalize(self.normalize).check()?),
            2 => Box::new(
                OlsParams::ridge(self.level)
                    .normalize(self.normalize)
                    .check()?,
            ),
            3 => Box::new(
                LassoParams::new(self.level)
                    .method(LassoMethod::CoordinateDescent)
                    .normalize(self.normalize)
                    .check()?,
            ),
            _ => Box::new(
                LassoParams::new(self.level)
                    .normalize(self.normalize)
                    .check()?,
            ),
        })
    }
}

/// PnP on arbitrary geometry: cameras from wide-angle to telephoto, point sets from collinear to
/// spread, at scales from 1e-200 to 1e200, poses in front of and behind the camera, with noise.
pub struct PnpGeometry;

impl Target for PnpGeometry {
    fn name(&self) -> &'static str {
        "pnp-geometry"
    }

    fn seeds(&self) -> Vec<Vec<u8>> {
        byte_seeds(40503)
    }

    fn run(&self, input: &[u8]) -> Result<Verdict, String> {
        let mut u = Unstructured::new(input);
        let Ok(case) = PnpCase::arbitrary(&mut u) else {
            return Ok(Verdict::Rejected);
        };
        let Ok(camera) = Camera::new(
            case.fx,
            case.fy,
            case.cx,
            case.cy,
            640,
            480,
            case.distortion,
        ) else {
            return Ok(Verdict::Rejected);
        };
        let pose = Pose::from_rpy_deg(case.rpy[0], case.rpy[1], case.rpy[2], &case.t.into());
        let image: Vec<Vector2<f64>> = case
            .object
            .iter()
            .zip(&case.noise)
            .map(|(p, n)| {
                camera
                    .project(&pose, p)
                    .map_or_else(|_| Vector2::new(n[0] * 100.0, n[1] * 100.0), |uv| uv + n)
            })
            .collect();
        let solver = PnpParams::default().check().map_err(|e| e.to_string())?;
        let result = solver.solve(&camera, &case.object, &image);
        if let Ok(r) = &result {
            check_pnp(r)?;
        }
        Ok(verdict(&result))
    }
}

#[derive(Debug)]
struct PnpCase {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    distortion: [f64; 5],
    object: Vec<Vector3<f64>>,
    noise: Vec<Vector2<f64>>,
    rpy: [f64; 3],
    t: [f64; 3],
}

impl<'a> Arbitrary<'a> for PnpCase {
    fn arbitrary(u: &mut Unstructured<'a>) -> arbitrary::Result<Self> {
        let focal = 10f64.powf(f64::from(u.int_in_range(-20..=60i32)?) / 10.0);
        let scale = 10f64.powi(u.int_in_range(-200..=200i32)?);
        let n = u.int_in_range(0..=40usize)?;
        // Layouts: spread in 3-D, on a plane, nearly on one (flatness 1e-k), on a line, on a
        // point, or wild values.
        let layout = u.int_in_range(0..=5u8)?;
        let flat = 10f64.powi(-u.int_in_range(0..=12i32)?);
        let mut object = Vec::with_capacity(n);
        for _ in 0..n {
            let mut c = [0.0; 3];
            for v in &mut c {
                *v = f64::from(u.int_in_range(-1000..=1000i32)?) / 1000.0;
            }
            let p = match layout {
                0 => Vector3::from(c),
                1 => Vector3::new(c[0], c[1], 0.0),
                2 => Vector3::new(c[0], c[1], c[2] * flat),
                3 => Vector3::new(c[0], 2.0 * c[0], -c[0]),
                4 => Vector3::new(0.25, 0.5, -0.75),
                _ => Vector3::new(edgy(u)?, edgy(u)?, edgy(u)?),
            };
            object.push(p * scale);
        }
        let noise = (0..n)
            .map(|_| {
                Ok(Vector2::new(
                    f64::from(u.int_in_range(-100..=100i32)?) / 100.0,
                    f64::from(u.int_in_range(-100..=100i32)?) / 100.0,
                ))
            })
            .collect::<arbitrary::Result<_>>()?;
        let distance = f64::from(u.int_in_range(-2..=50i32)?) * scale;
        Ok(Self {
            fx: focal,
            fy: focal * f64::from(u.int_in_range(50..=200u8)?) / 100.0,
            cx: 319.5 + f64::from(u.int_in_range(-50..=50i8)?),
            cy: 239.5 + f64::from(u.int_in_range(-50..=50i8)?),
            distortion: if u.arbitrary()? {
                [0.0; 5]
            } else {
                let mut d = [0.0; 5];
                for v in &mut d {
                    *v = f64::from(u.int_in_range(-500..=500i32)?) / 1000.0;
                }
                d
            },
            object,
            noise,
            rpy: [
                f64::from(u.int_in_range(-180..=180i32)?),
                f64::from(u.int_in_range(-89..=89i32)?),
                f64::from(u.int_in_range(-180..=180i32)?),
            ],
            t: [
                edgy(u)? % (10.0 * scale.max(1.0)),
                edgy(u)? % (10.0 * scale.max(1.0)),
                distance,
            ],
        })
    }
}
