//! `sins target`: the paper's camera target — export its marker geometry and check the visibility
//! claim (markers on two non-parallel planes from every direction within 90° of the axis).

use std::path::PathBuf;

use pose_vision::{Camera, Target, VisibilityParams, analyse_visibility};

use super::CliError;
use super::common::{Outputs, check_paths, say, to_json};
use sins_core::io::NamedPath;

/// Arguments of `sins target`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
Examples:
  sins target --visibility
  sins target --visibility --step-deg 2 --distances 1000,1500,3000 --json visibility.json
  sins target --visibility --camera camera.json --max-view-angle-deg 60 --min-cell-px 3
  sins target --export target.json

Camera JSON: {\"fx\", \"fy\", \"cx\", \"cy\", \"width\", \"height\", \"distortion\": [k1, k2, p1, p2, k3]}
(pixels, pixel-centre coordinates). Without --camera: 640x480, fx = fy = 1500, no distortion.
Directions run over the hemisphere around the target's axis (the normal of the face opposite
the flange), 0..90 degrees from the axis inclusive, at every distance.")]
pub struct TargetArgs {
    /// Sweep the viewing directions and report the worst case.
    #[arg(long)]
    pub visibility: bool,
    /// Write the visibility report as JSON to this file (needs --visibility).
    #[arg(long, value_name = "FILE", requires = "visibility")]
    pub json: Option<PathBuf>,
    /// Grid step of the directions in degrees (angle from the axis and azimuth).
    #[arg(
        long,
        value_name = "DEG",
        default_value_t = 5.0,
        allow_hyphen_values = true
    )]
    pub step_deg: f64,
    /// Camera distances from the target centre in mm, comma separated.
    #[arg(
        long,
        value_name = "MM,..",
        value_delimiter = ',',
        default_values_t = [1000.0, 2000.0, 3000.0],
        allow_hyphen_values = true
    )]
    pub distances: Vec<f64>,
    /// Camera intrinsics JSON (default: the paper's 640x480, fx = 1500 camera).
    #[arg(long, value_name = "FILE")]
    pub camera: Option<PathBuf>,
    /// Largest angle between a marker's normal and the direction to the camera, degrees.
    #[arg(
        long,
        value_name = "DEG",
        default_value_t = 75.0,
        allow_hyphen_values = true
    )]
    pub max_view_angle_deg: f64,
    /// Smallest projected marker cell (shortest side / 6) in pixels for detection.
    #[arg(
        long,
        value_name = "PX",
        default_value_t = 2.0,
        allow_hyphen_values = true
    )]
    pub min_cell_px: f64,
    /// Write the target's markers (id, corners, normal, in mm) as JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub export: Option<PathBuf>,
}

/// Runs `sins target`.
///
/// # Errors
/// Invalid parameters, an unreadable or invalid camera file, or an output file that cannot be
/// written — each with a message naming the problem.
pub fn run(args: &TargetArgs) -> Result<(), CliError> {
    if !args.visibility && args.export.is_none() {
        return Err(CliError::Invalid(
            "nothing to do: pass --visibility to check the visibility claim and/or --export FILE \
             to write the target (see sins target --help)"
                .into(),
        ));
    }
    let inputs: Vec<NamedPath<'_>> = args
        .camera
        .iter()
        .map(|c| NamedPath::new("--camera", c))
        .collect();
    check_paths(
        &inputs,
        &[
            ("--export", args.export.as_deref()),
            ("--json", args.json.as_deref()),
        ],
    )?;
    let target = Target::paper();
    let mut files = Outputs::default();
    if let Some(path) = &args.export {
        files.add(path, target.to_json()?);
    }
    let report = if args.visibility {
        let camera = match &args.camera {
            Some(path) => Camera::from_path(path)?,
            None => Camera::telephoto_640x480(),
        };
        let params = VisibilityParams {
            max_view_angle_deg: args.max_view_angle_deg,
            min_cell_px: args.min_cell_px,
            step_deg: args.step_deg,
            distances_mm: args.distances.clone(),
            ..VisibilityParams::default()
        };
        let report = analyse_visibility(&target, &camera, &params)?;
        if let Some(path) = &args.json {
            files.add(path, to_json(&report)?);
        }
        Some(report)
    } else {
        None
    };
    // The files first, together: a closed stdout must not cost the user the report.
    files.write()?;
    if let Some(path) = &args.export {
        say(&format!(
            "wrote {} markers of the camera target to {}\n",
            target.markers().len(),
            path.display()
        ))?;
    }
    if let Some(report) = report {
        say(&report.to_string())?;
    }
    if let Some(path) = &args.json {
        say(&format!("wrote the report to {}\n", path.display()))?;
    }
    Ok(())
}
