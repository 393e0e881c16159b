//! `sins pnp`: camera poses of a known point set from its images, by PnP (closed-form start and
//! Levenberg–Marquardt refinement).

use std::path::{Path, PathBuf};
use std::time::Instant;

use pose_vision::{Camera, PnpParams, PnpResult, VisionError};
use serde::{Deserialize, Serialize};

use super::CliError;
use super::common::say;

/// Arguments of `sins pnp`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
Example:
  sins pnp --input cases.json --out poses.json

Input (one object-point set shared by all cases, image points in pixel-centre coordinates,
the centre of pixel (0, 0) being (0, 0), in the order of the object points):
  {\"camera\": {\"fx\": 1500, \"fy\": 1500, \"cx\": 319.5, \"cy\": 239.5,
              \"width\": 640, \"height\": 480, \"distortion\": [0, 0, 0, 0, 0]},
   \"object_points\": [[x, y, z], ...],
   \"cases\": [{\"image_points\": [[u, v], ...]}, ...]}

Output, one pose per case in input order (p_cam = R(rvec)·p_obj + tvec; rvec is the Rodrigues
vector in radians, tvec in the units of the object points):
  {\"seconds\": total solve time without I/O,
   \"poses\": [{\"rvec\": [..], \"tvec\": [..], \"rmse_px\", \"iterations\", \"converged\",
              \"termination\", \"covariance\": 6x6 rows of [rvec; tvec] or null}, ...]}

A case that cannot be solved (too few, non-finite or degenerate points, points behind the
camera) fails the whole command with an error naming the case index; no output file is written.
A case whose refinement stops without converging is not an error: it has \"converged\": false.")]
pub struct PnpArgs {
    /// Input JSON with the camera, the object points and the cases.
    #[arg(long, value_name = "FILE.json")]
    pub input: PathBuf,
    /// Output JSON with one pose per case (written atomically).
    #[arg(long, value_name = "FILE.json")]
    pub out: PathBuf,
}

/// The input file.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Input {
    camera: Camera,
    object_points: Vec<[f64; 3]>,
    cases: Vec<Case>,
}

/// One view of the object points.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    image_points: Vec<[f64; 2]>,
}

/// The output file.
#[derive(Serialize)]
struct Output {
    seconds: f64,
    poses: Vec<PoseOut>,
}

/// One solved case.
#[derive(Serialize)]
struct PoseOut {
    rvec: [f64; 3],
    tvec: [f64; 3],
    rmse_px: f64,
    iterations: u64,
    converged: bool,
    termination: String,
    covariance: Option<[[f64; 6]; 6]>,
}

impl From<&PnpResult> for PoseOut {
    fn from(r: &PnpResult) -> Self {
        Self {
            rvec: r.pose.rodrigues().into(),
            tvec: r.pose.translation.into(),
            rmse_px: r.rmse_px,
            iterations: r.iterations,
            converged: r.converged,
            termination: r.termination.to_string(),
            // Symmetric, so the column-major arrays are also its rows.
            covariance: r.covariance.map(Into::into),
        }
    }
}

/// Runs `sins pnp`.
///
/// # Errors
/// [`CliError::Read`] / [`CliError::Json`] for the input, [`CliError::Invalid`] naming the case
/// that failed, [`CliError::Core`] if the output cannot be written.
pub fn run(args: &PnpArgs) -> Result<(), CliError> {
    refuse_to_overwrite(&args.input, &args.out)?;
    let text = std::fs::read_to_string(&args.input).map_err(|source| CliError::Read {
        path: args.input.clone(),
        source,
    })?;
    let input: Input = serde_json::from_str(&text).map_err(|source| CliError::Json {
        path: args.input.clone(),
        source,
    })?;
    let object: Vec<_> = input.object_points.iter().map(|&p| p.into()).collect();
    let images: Vec<Vec<_>> = input
        .cases
        .iter()
        .map(|c| c.image_points.iter().map(|&p| p.into()).collect())
        .collect();

    let solver = PnpParams::default().check().map_err(VisionError::from)?;
    let clock = Instant::now();
    let results = images
        .iter()
        .enumerate()
        .map(|(index, image)| {
            solver
                .solve(&input.camera, &object, image)
                .map_err(|e| CliError::Invalid(format!("case {index}: {}", VisionError::from(e))))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let seconds = clock.elapsed().as_secs_f64();

    let output = Output {
        seconds,
        poses: results.iter().map(PoseOut::from).collect(),
    };
    let bytes = serde_json::to_vec_pretty(&output).map_err(|source| CliError::Json {
        path: args.out.clone(),
        source,
    })?;
    sins_core::io::write_output(&args.out, &bytes)?;
    let not_converged = results.iter().filter(|r| !r.converged).count();
    say(&format!(
        "solved {} case(s) in {seconds:.6} s ({not_converged} not converged); wrote {}\n",
        results.len(),
        args.out.display()
    ))?;
    Ok(())
}

/// Inputs are never overwritten: `--out` must name another file.
fn refuse_to_overwrite(input: &Path, out: &Path) -> Result<(), CliError> {
    let same = match (input.canonicalize(), out.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same {
        return Err(CliError::Invalid(format!(
            "--out {} is the input file; choose another output path",
            out.display()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Writes an input file for a noise-free view of a 3-D point set and solves it.
    #[test]
    fn solves_cases_and_writes_the_documented_fields() {
        let dir = tempfile::tempdir().unwrap();
        let camera = Camera::telephoto_640x480();
        let object: Vec<[f64; 3]> = (0..12)
            .map(|i| {
                let f = f64::from(i);
                [
                    (f * 37.0) % 200.0 - 100.0,
                    (f * 53.0) % 160.0 - 80.0,
                    (f * 29.0) % 120.0 - 60.0,
                ]
            })
            .collect();
        let pose = pose_vision::Pose::from_rpy_deg(170.0, 10.0, 5.0, &[20.0, -10.0, 1500.0].into());
        let image: Vec<[f64; 2]> = object
            .iter()
            .map(|&p| camera.project(&pose, &p.into()).unwrap().into())
            .collect();
        let input = serde_json::json!({
            "camera": camera,
            "object_points": object,
            "cases": [{"image_points": image}, {"image_points": image}],
        });
        let in_path = dir.path().join("cases.json");
        let out_path = dir.path().join("poses.json");
        std::fs::write(&in_path, input.to_string()).unwrap();
        let args = PnpArgs {
            input: in_path.clone(),
            out: out_path.clone(),
        };
        run(&args).unwrap();
        let out: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&out_path).unwrap()).unwrap();
        assert!(out["seconds"].as_f64().unwrap() >= 0.0);
        let poses = out["poses"].as_array().unwrap();
        assert_eq!(poses.len(), 2);
        let tvec: Vec<f64> = serde_json::from_value(poses[0]["tvec"].clone()).unwrap();
        let rvec: Vec<f64> = serde_json::from_value(poses[0]["rvec"].clone()).unwrap();
        let truth_r: [f64; 3] = pose.rodrigues().into();
        for i in 0..3 {
            assert!((tvec[i] - pose.translation[i]).abs() < 1e-6);
            assert!((rvec[i] - truth_r[i]).abs() < 1e-9);
        }
        assert!(poses[0]["rmse_px"].as_f64().unwrap() < 1e-6);
        assert!(poses[0]["iterations"].is_u64());
        assert_eq!(poses[0]["converged"], true);
        assert!(poses[0]["termination"].is_string());

        // A failing case names its index and writes nothing.
        let bad_out = dir.path().join("bad.json");
        let input = serde_json::json!({
            "camera": camera,
            "object_points": object,
            "cases": [{"image_points": image}, {"image_points": &image[..5]}],
        });
        std::fs::write(&in_path, input.to_string()).unwrap();
        let err = run(&PnpArgs {
            input: in_path.clone(),
            out: bad_out.clone(),
        })
        .unwrap_err();
        assert!(err.to_string().contains("case 1"), "{err}");
        assert!(!bad_out.exists());

        // The input is never the output.
        let err = run(&PnpArgs {
            input: in_path.clone(),
            out: in_path,
        })
        .unwrap_err();
        assert!(err.to_string().contains("is the input file"), "{err}");
    }
}
