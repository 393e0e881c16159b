//! `sins target`: the paper's camera target — export its marker geometry, and check the paper's
//! claim (markers on two distinct non-parallel planes from every direction within 90° of the
//! axis) as a table over distance and focal length, with OpenCV's ArUco detector gates.

use std::path::PathBuf;

use pose_vision::sheet::face_sheets;
use pose_vision::{
    Camera, DICT_4X4_100, DetectionRule, MeasureParams, Target, VisibilityParams, VisionError,
    analyse_visibility, analyse_visibility_measured,
};

use super::CliError;
use super::common::{Outputs, check_paths_making, say_beside, to_json};
use sins_core::CoreError;
use sins_core::io::NamedPath;

/// The paper scenario's nominal camera (640×480, fx = fy = 400 px, principal point at the image
/// centre, no distortion), which the simulator derives from keeping the workspace with the
/// target in view from 1 m: the sweep's default, and the base of `--focal-lengths` (each a copy
/// of it with another focal length).
fn default_camera() -> Result<Camera, CliError> {
    Ok(pose_vision::experiment::paper_camera())
}

/// The direction grid of `--measured` without `--step-deg`, degrees: 17 directions a cell
/// (θ 0°, 45°, 90°) instead of the 5° grid's 1297, since every view is rendered (≈ 0.18 s a
/// view on two loaded cores).
const MEASURED_STEP_DEG: f64 = 45.0;

/// Arguments of `sins target`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
Examples:
  sins target --visibility
  sins target --visibility --focal-lengths 400,1500 --distances 1000,1500,3000 --json vis.json
  sins target --visibility --camera camera.json --max-view-angle-deg 60 --min-cell-px 2
  sins target --visibility --measured --focal-lengths 400,1500 --json measured.json
  sins target --export target.json
  sins target --svg sheets/

Without --camera the sweep runs the scenario's camera (640x480, fx = fy = 400 px, principal
point at the centre, no distortion) at each of --focal-lengths. Camera JSON: {\"fx\", \"fy\",
\"cx\", \"cy\", \"width\", \"height\", \"distortion\": [k1, k2, p1, p2, k3]} (pixels, pixel-centre
coordinates).

A marker counts as detected when it passes OpenCV's ArUco detector defaults: perimeter at
least 0.03 x the image's larger side, corners at least 3 px from the border, at least
--min-cell-px source pixels per cell along its shortest side (the detector reads the bits from
the marker warped to 4 px per cell); and ours: facing the camera within --max-view-angle-deg,
not hidden by the body.
Directions run over the hemisphere around the target's axis (the normal of the face opposite
the flange), 0..90 degrees from the axis inclusive, at every distance, the camera looking at the
target's centre. The claim holds in a cell when every direction shows markers on at least two
planes whose normals are more than 5 degrees apart.

--measured also renders every view (clean image, --supersampling 2: 2x2 rays a pixel) and runs
our ArUco detector (OpenCV's defaults) on it, counting the target's markers it finds and the
distinct planes among them, beside the rule's counts; then where the two disagree. Without
--step-deg it sweeps a 45-degree grid (17 directions a cell, 306 renders for the default
3 distances x 6 focal lengths, about a minute on two cores) rather than the rule's 5-degree
grid (1297 a cell); --step-deg 15 (2610 renders) took 8 minutes on two loaded cores.

--svg DIR writes one print-ready sheet per face (face-0-pos-z.svg ... face-4-neg-y.svg; the
directory is created if missing): the face seen from outside at true scale (width, height and
viewBox in mm: print at 100 %, the scale bar must measure its length), every marker cell by
cell with its id below it, the face label, and for the tilted markers their facet unfolded
onto the face about its fold line, the facet's edge on the face, drawn dashed.")]
pub struct TargetArgs {
    /// Sweep the viewing directions and report, per distance and camera, where the claim holds.
    #[arg(long)]
    pub visibility: bool,
    /// Write the visibility report as JSON to this file (needs --visibility).
    #[arg(long, value_name = "FILE", requires = "visibility")]
    pub json: Option<PathBuf>,
    /// Also render every view and run the detector on it: the markers and planes it finds
    /// beside the rule's, and where they disagree (needs --visibility; slower, see --step-deg).
    #[arg(long, requires = "visibility")]
    pub measured: bool,
    /// Rays per pixel along each axis of the renderings of --measured, 1 to 16.
    #[arg(long, value_name = "N", default_value_t = MeasureParams::default().render.supersampling,
          requires = "measured")]
    pub supersampling: usize,
    /// Grid step of the directions in degrees (angle from the axis and azimuth), 0.5 to 90;
    /// 45 with --measured, where each view is rendered [default: 5].
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub step_deg: Option<f64>,
    /// Camera distances from the target centre in mm, comma separated.
    #[arg(
        long,
        value_name = "MM,..",
        default_value = "1000,2000,3000",
        allow_hyphen_values = true
    )]
    pub distances: String,
    /// Camera intrinsics JSON: sweep this one camera instead of --focal-lengths.
    #[arg(long, value_name = "FILE")]
    pub camera: Option<PathBuf>,
    /// Focal lengths fx = fy in pixels, comma separated: one column each, the scenario's camera
    /// with that focal length (400 is the scenario's own).
    #[arg(
        long,
        value_name = "PX,..",
        default_value = "300,400,600,800,1000,1500",
        allow_hyphen_values = true,
        conflicts_with = "camera"
    )]
    pub focal_lengths: String,
    /// Largest angle between a marker's normal and the direction to the camera, degrees, in
    /// (0, 90).
    #[arg(
        long,
        value_name = "DEG",
        default_value_t = DetectionRule::default().max_view_angle_deg,
        allow_hyphen_values = true
    )]
    pub max_view_angle_deg: f64,
    /// Fewest source-image pixels per marker cell along the shortest side for the bits to be
    /// read (6 cells across a 4x4 marker with its border).
    #[arg(
        long,
        value_name = "PX",
        default_value_t = DetectionRule::default().min_cell_px,
        allow_hyphen_values = true
    )]
    pub min_cell_px: f64,
    /// Write the target's markers (id, corners, normal, in mm) as JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub export: Option<PathBuf>,
    /// Write print-ready SVG sheets of the target's faces, at true scale in mm, into this
    /// directory (created if missing).
    #[arg(long, value_name = "DIR")]
    pub svg: Option<PathBuf>,
}

/// Runs `sins target`.
///
/// # Errors
/// Invalid parameters (naming the option), an unreadable or invalid camera file, or an output
/// file that cannot be written — each with a message naming the problem.
pub fn run(args: &TargetArgs) -> Result<(), CliError> {
    if !args.visibility && args.export.is_none() && args.svg.is_none() {
        return Err(CliError::Invalid(
            "nothing to do: pass --visibility to check the visibility claim, --export FILE \
             to write the target and/or --svg DIR to write its sheets (see sins target --help)"
                .into(),
        ));
    }
    let inputs: Vec<NamedPath<'_>> = args
        .camera
        .iter()
        .map(|c| NamedPath::new("--camera", c))
        .collect();
    let target = Target::paper();
    let sheets = match &args.svg {
        Some(dir) => face_sheets(&target, &DICT_4X4_100)?
            .into_iter()
            .map(|sheet| (dir.join(&sheet.file_name), sheet.svg))
            .collect(),
        None => Vec::new(),
    };
    let mut outputs = vec![
        ("--export", args.export.as_deref()),
        ("--json", args.json.as_deref()),
    ];
    outputs.extend(
        sheets
            .iter()
            .map(|(path, _)| ("--svg", Some(path.as_path()))),
    );
    let made: Vec<NamedPath<'_>> = args
        .svg
        .iter()
        .map(|d| NamedPath::new("--svg", d))
        .collect();
    check_paths_making(&inputs, &outputs, &made)?;
    if let Some(dir) = &args.svg {
        std::fs::create_dir_all(dir).map_err(|e| {
            CliError::Invalid(format!(
                "--svg {}: cannot create the directory ({e}); give a directory that can be \
                 created or written",
                dir.display()
            ))
        })?;
    }
    let mut files = Outputs::default();
    if let Some(path) = &args.export {
        files.add(path, target.to_json()?);
    }
    for (path, svg) in &sheets {
        files.add(path, svg.as_bytes());
    }
    let report = if args.visibility {
        let (cameras, which) = cameras(args)?;
        let params = VisibilityParams {
            rule: DetectionRule {
                max_view_angle_deg: args.max_view_angle_deg,
                min_cell_px: args.min_cell_px,
                ..DetectionRule::default()
            },
            step_deg: args.step_deg.unwrap_or(if args.measured {
                MEASURED_STEP_DEG
            } else {
                VisibilityParams::default().step_deg
            }),
            distances_mm: numbers("--distances", &args.distances)?,
            ..VisibilityParams::default()
        };
        let started = std::time::Instant::now();
        let report = if args.measured {
            let measure = MeasureParams::default();
            let measure = MeasureParams {
                render: pose_vision::render::RenderParams {
                    supersampling: args.supersampling,
                    ..measure.render
                },
                ..measure
            };
            analyse_visibility_measured(&target, &cameras, &params, &measure)
        } else {
            analyse_visibility(&target, &cameras, &params)
        }
        .map_err(named_option)?;
        if let Some(path) = &args.json {
            files.add(path, to_json(&report)?);
        }
        let timing = if args.measured {
            format!(
                "measured: {} views rendered and detected in {:.1} s\n",
                report.views,
                started.elapsed().as_secs_f64()
            )
        } else {
            String::new()
        };
        Some(format!("{which}\n{report}{timing}"))
    } else {
        None
    };
    // The files first, together: a closed stdout must not cost the user the report.
    files.write()?;
    let outs = [args.export.as_deref(), args.json.as_deref()];
    let say = |text: &str| say_beside(outs.into_iter().flatten(), text);
    if let Some(path) = &args.export {
        say(&format!(
            "wrote {} markers of the camera target to {}\n",
            target.markers().len(),
            path.display()
        ))?;
    }
    if let Some(dir) = &args.svg {
        let names: Vec<String> = sheets
            .iter()
            .filter_map(|(p, _)| p.file_name().map(|n| n.to_string_lossy().into_owned()))
            .collect();
        say(&format!(
            "wrote {} face sheets (SVG, true scale in mm) to {}: {}\n",
            sheets.len(),
            dir.display(),
            names.join(", ")
        ))?;
    }
    if let Some(report) = report {
        say(&report)?;
    }
    if let Some(path) = &args.json {
        say(&format!("wrote the report to {}\n", path.display()))?;
    }
    Ok(())
}

/// The cameras to sweep — the `--camera` file, or the scenario's camera at each of
/// `--focal-lengths` — and a line saying which they are.
fn cameras(args: &TargetArgs) -> Result<(Vec<Camera>, String), CliError> {
    if let Some(path) = &args.camera {
        let camera = Camera::from_path(path)?;
        return Ok((vec![camera], format!("camera: {}", path.display())));
    }
    let base = default_camera()?;
    let cameras = numbers("--focal-lengths", &args.focal_lengths)?
        .into_iter()
        .map(|f| {
            if !(f.is_finite() && f > 0.0) {
                return Err(CoreError::invalid(
                    "--focal-lengths",
                    f,
                    "every focal length must be finite and > 0 (pixels)",
                )
                .into());
            }
            let (w, h) = (base.width(), base.height());
            Ok(Camera::new(f, f, base.cx(), base.cy(), w, h, base.distortion())?.plausible()?)
        })
        .collect::<Result<Vec<Camera>, CliError>>()?;
    let which = format!(
        "cameras: the scenario's ({}×{}, fx = fy = {} px, principal point ({}, {}), no \
         distortion) at each of --focal-lengths",
        base.width(),
        base.height(),
        base.fx(),
        base.cx(),
        base.cy()
    );
    Ok((cameras, which))
}

/// A comma-separated list of numbers. Parsed here rather than by clap, so that an empty list or
/// a word is refused like every other bad value: naming the option, exit status 1.
fn numbers(option: &'static str, text: &str) -> Result<Vec<f64>, CliError> {
    if text.trim().is_empty() {
        return Err(CoreError::invalid(
            option,
            "\"\"",
            "give at least one number, comma separated",
        )
        .into());
    }
    text.split(',')
        .map(|item| {
            item.trim().parse::<f64>().map_err(|_| {
                CoreError::invalid(option, format!("{item:?}"), "must be a number").into()
            })
        })
        .collect()
}

/// A sweep parameter's error, renamed from the library's field to this command's option.
fn named_option(e: VisionError) -> CliError {
    let VisionError::InvalidParameter {
        name,
        value,
        expected,
    } = e
    else {
        return e.into();
    };
    // `distances_mm[2]` is `--distances`; the message keeps the value at fault.
    let option = match name.split('[').next().unwrap_or_default() {
        "step_deg" => "--step-deg",
        "distances_mm" => "--distances",
        "rule.max_view_angle_deg" => "--max-view-angle-deg",
        "rule.min_cell_px" => "--min-cell-px",
        "supersampling" => "--supersampling",
        _ => {
            return VisionError::InvalidParameter {
                name,
                value,
                expected,
            }
            .into();
        }
    };
    CoreError::invalid(option, value, expected).into()
}
