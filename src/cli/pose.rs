//! `sins pose`: the camera target's pose from images — detection, PnP against the target's
//! corners with the calibrated camera and, given a SINS model, the corrected pose.

use std::path::{Path, PathBuf};
use std::time::Instant;

use pose_vision::frame::{FrameResult, FrameSolver, OutlierRule};
use pose_vision::{Camera, DICT_4X4_100, Detector, DetectorParams, PnpParams, Target};
use serde::Serialize;
use sins_core::io::NamedPath;

use super::CliError;
use super::common::{DecimateArg, IntArg, Outputs, check_paths, count, say, say_beside, to_json};
use super::image_file::read_gray_image;
use super::pose_correction::{Corrected, PoseCorrection};
use super::stream::Progress;

/// The extensions a directory's images are taken by.
const IMAGE_EXTENSIONS: [&str; 2] = ["png", "pgm"];

/// Most images one run takes (each frame's record stays in memory until the output is
/// written, about 2 kB).
const MAX_IMAGES: usize = 1_000_000;

/// Arguments of `sins pose`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
Examples:
  sins pose frame.png --camera camera.json
  sins pose frames/ --camera camera.json --model model.json --json poses.json
  sins pose 'run3/*.png' --camera camera.json --json poses.json
  sins pose frames/ --camera camera.json --decimate 2

IMAGE is an 8-bit grayscale PNG or binary PGM, a directory (its .png and .pgm files in name
order) or a glob pattern (quote it; matches in name order). Each image must have the size the
camera is calibrated for. The camera JSON is that of `sins pnp`:
  {\"fx\", \"fy\", \"cx\", \"cy\", \"width\", \"height\", \"distortion\": [k1, k2, p1, p2, k3]}

The target is the paper's camera target (DICT_4X4_100 ids 0-39, see `sins target`); markers of
other ids are reported and not used, an id seen twice is not used. A marker whose corners are
out of line with the pose the others give (its reprojection error above 3x the markers' lower
quartile and 0.2 px: one seen nearly edge-on, or with its border partly behind the body) is
left out of the pose and listed in outlier_ids; --keep-outliers uses every marker. The pose is the target's in
the camera frame (p_cam = R(rvec)·p_target + tvec, mm), also as position_mm and rpy_deg
(roll, pitch, yaw in degrees, R = Rz(yaw)·Ry(pitch)·Rx(roll)).

--model applies a SINS model fitted on rows whose 6 inputs are this same pose vector
[tx, ty, tz, roll, pitch, yaw] and whose 6 targets are the truth in the same frame: the
frame's \"corrected\" record holds its prediction. Inputs and targets are matched to the pose
values by name when their names mark them (x_tx ... x_yaw, y_tx ... y_yaw, in any order),
else taken in that order.

Output (--json, written atomically; without it a line per image on stdout):
  {\"frames\": [{\"image\", \"markers\": [{\"id\", \"corners\": [[x, y] x 4]}],
               \"used_ids\", \"outlier_ids\", \"foreign_ids\", \"ambiguous_ids\",
               \"pose\": {\"rvec\", \"tvec\", \"position_mm\", \"rpy_deg\", \"rmse_px\",
                        \"iterations\", \"converged\"} or null,
               \"corrected\": {\"position_mm\", \"rpy_deg\"} or null (with --model),
               \"error\": why there is no pose (only then),
               \"seconds\": {\"detect\", \"pnp\", \"correct\"}}],
   \"seconds\": processing time of all frames without I/O}

An image that cannot be read or has no pose does not stop the others: its record says why and
the exit status is 0. With --strict any such image is an error (exit status 1, no output).")]
pub struct PoseArgs {
    /// An image, a directory of images or a glob pattern.
    #[arg(value_name = "IMAGE")]
    pub image: String,
    /// The calibrated camera (JSON).
    #[arg(long, value_name = "camera.json")]
    pub camera: PathBuf,
    /// A SINS model (from `sins fit`) that corrects the pose.
    #[arg(long, value_name = "model.json")]
    pub model: Option<PathBuf>,
    /// Write the frames' records to this file instead of a line per image on stdout.
    #[arg(long, value_name = "FILE.json")]
    pub json: Option<PathBuf>,
    /// Fewest of the target's markers a pose is estimated from (1 to 40).
    #[arg(
        long,
        value_name = "N",
        default_value_t = 1,
        allow_hyphen_values = true
    )]
    pub min_markers: IntArg,
    /// Fail if any image cannot be read or has no pose.
    #[arg(long)]
    pub strict: bool,
    /// Solve from every matched marker, as OpenCV's pipeline does, instead of leaving out those
    /// whose corners are out of line with the others' (`outlier_ids`).
    #[arg(long)]
    pub keep_outliers: bool,
    #[command(flatten)]
    pub decimate: DecimateArg,
}

/// The output file.
#[derive(Serialize)]
struct Output {
    frames: Vec<FrameOut>,
    seconds: f64,
}

/// One image's record.
#[derive(Serialize)]
struct FrameOut {
    image: String,
    markers: Vec<pose_vision::DetectedMarker>,
    used_ids: Vec<u32>,
    outlier_ids: Vec<u32>,
    foreign_ids: Vec<u32>,
    ambiguous_ids: Vec<u32>,
    pose: Option<PoseOut>,
    /// Only with --model.
    #[serde(skip_serializing_if = "Option::is_none")]
    corrected: Option<Option<Corrected>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<String>,
    seconds: Seconds,
}

#[derive(Serialize)]
struct PoseOut {
    rvec: [f64; 3],
    tvec: [f64; 3],
    position_mm: [f64; 3],
    /// Null at gimbal lock (pitch ±90°), where roll and yaw are not defined.
    rpy_deg: Option<[f64; 3]>,
    rmse_px: f64,
    iterations: u64,
    converged: bool,
}

#[derive(Serialize, Default)]
struct Seconds {
    detect: f64,
    pnp: f64,
    correct: f64,
}

/// Runs `sins pose`.
///
/// # Errors
/// No image matched, an unreadable camera or model (or a model without 6 inputs and 6
/// targets), clashing outputs, an output that cannot be written; with `--strict`, the first
/// image without a pose.
pub fn run(args: &PoseArgs) -> Result<(), CliError> {
    let min_markers = count("--min-markers", args.min_markers, 1..=40)?;
    let decimation = args.decimate.factor()?;
    let images = image_list(&args.image)?;
    let mut inputs = vec![NamedPath::new("--camera", &args.camera)];
    if let Some(m) = &args.model {
        inputs.push(NamedPath::new("--model", m));
    }
    for path in &images {
        inputs.push(NamedPath::new("IMAGE", path));
    }
    check_paths(&inputs, &[("--json", args.json.as_deref())])?;
    let camera = Camera::from_path(&args.camera)?;
    let model = args
        .model
        .as_deref()
        .map(PoseCorrection::load)
        .transpose()?;
    let params = DetectorParams {
        decimation,
        ..DetectorParams::default()
    };
    let mut detector = Detector::new(&DICT_4X4_100, params)?;
    // Every image has the camera's size: the first frame's detection time is no different.
    detector.prepare(camera.width() as usize, camera.height() as usize);
    let solver = PnpParams::default()
        .check()
        .map_err(pose_vision::VisionError::from)?;
    let rule = (!args.keep_outliers).then(OutlierRule::default);
    let mut frames = FrameSolver::new(detector, Target::paper(), camera, solver, min_markers)?
        .with_outlier_rule(rule)?;
    let mut progress = Progress::counting("images", "images", Some(images.len()));
    let mut records = Vec::with_capacity(images.len());
    let mut seconds = 0.0;
    for (k, path) in images.iter().enumerate() {
        let solved = read_gray_image(path).and_then(|image| {
            let clock = Instant::now();
            let result = frames.solve(&image)?;
            let record = frame_record(path, result, frames.target(), model.as_ref());
            seconds += clock.elapsed().as_secs_f64();
            Ok(record)
        });
        let record = solved.unwrap_or_else(|e| failed_record(path, &e));
        if args.strict
            && let Some(why) = &record.error
        {
            return Err(CliError::Invalid(format!(
                "{}: {why} (--strict)",
                path.display()
            )));
        }
        if args.json.is_none() {
            say(&summary_line(&record))?;
        }
        records.push(record);
        progress.update(k + 1);
    }
    let failed = records.iter().filter(|r| r.error.is_some()).count();
    warn_of_poor_fits(&records);
    if let Some(out) = &args.json {
        let mut files = Outputs::default();
        files.add(
            out,
            to_json(&Output {
                frames: records,
                seconds,
            })?,
        );
        files.write()?;
        say_beside(
            [out.as_path()],
            &format!(
                "wrote {} frames ({} with a pose) to {}\n",
                images.len(),
                images.len() - failed,
                out.display()
            ),
        )?;
    }
    if failed > 0 {
        eprintln!("{failed} of {} images have no pose", images.len());
    }

    Ok(())
}

/// A pose whose corners miss their projections by more than this RMS (pixels) is no fit of a
/// calibrated camera: a detector's corners are a tenth of a pixel off, an outlier marker is
/// left out, so pixels of error say the camera file does not describe the camera.
const POOR_FIT_PX: f64 = 2.0;

/// Warns when some poses fit their corners poorly ([`POOR_FIT_PX`]), naming the worst.
fn warn_of_poor_fits(records: &[FrameOut]) {
    let poor: Vec<(&str, f64)> = records
        .iter()
        .filter_map(|r| r.pose.as_ref().map(|p| (r.image.as_str(), p.rmse_px)))
        .filter(|&(_, rmse)| rmse > POOR_FIT_PX)
        .collect();
    if let Some(&(image, worst)) = poor.iter().max_by(|a, b| a.1.total_cmp(&b.1)) {
        eprintln!(
            "warning: {} of {} poses miss their corners by more than {POOR_FIT_PX} px RMS \
             (the worst {worst:.3} px, {image}): check that the camera file is this camera's \
             calibration, at this image size",
            poor.len(),
            records.len()
        );
    }
}

/// The images `spec` names: a file, a directory's images in name order, or a glob's matches
/// in name order.
fn image_list(spec: &str) -> Result<Vec<PathBuf>, CliError> {
    let path = Path::new(spec);
    let mut images: Vec<PathBuf> = if path.is_dir() {
        let entries = std::fs::read_dir(path)
            .map_err(|e| CliError::Invalid(format!("cannot list the directory {spec}: {e}")))?;
        // Every entry named as an image but a directory: one that cannot be read (a dangling
        // link, no permission) gets its record saying so, as the help promises.
        entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| !p.is_dir() && has_image_extension(p))
            .collect()
    } else if path.exists() {
        vec![path.to_path_buf()]
    } else if !spec.contains(['*', '?', '[']) {
        return Err(CliError::Invalid(format!(
            "IMAGE {spec} does not exist: give an image file, a directory of images or a glob \
             pattern (quoted)"
        )));
    } else {
        let matches = glob::glob(spec).map_err(|e| {
            CliError::Invalid(format!("IMAGE {spec} is not a valid glob pattern: {e}"))
        })?;
        matches
            .filter_map(|m| m.ok())
            .filter(|p| !p.is_dir())
            .collect()
    };
    if images.is_empty() {
        return Err(CliError::Invalid(format!(
            "IMAGE {spec} names no image: give a .png or .pgm file, a directory holding some, \
             or a glob pattern that matches some"
        )));
    }
    if images.len() > MAX_IMAGES {
        return Err(CliError::Invalid(format!(
            "IMAGE {spec} names {} images, more than the {MAX_IMAGES} one run takes; split \
             the run",
            images.len()
        )));
    }
    images.sort();
    Ok(images)
}

fn has_image_extension(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
}

fn frame_record(
    path: &Path,
    result: FrameResult,
    target: &Target,
    model: Option<&PoseCorrection>,
) -> FrameOut {
    let pairs = &result.correspondences;
    let mut record = FrameOut {
        image: path.display().to_string(),
        used_ids: pairs
            .markers
            .iter()
            .map(|&i| target.markers()[i].id)
            .filter(|id| !result.outliers.contains(id))
            .collect(),
        outlier_ids: result.outliers.clone(),
        foreign_ids: pairs.foreign.clone(),
        ambiguous_ids: pairs.ambiguous.clone(),
        markers: result.detected,
        pose: None,
        corrected: model.map(|_| None),
        error: None,
        seconds: Seconds {
            detect: result.detect_seconds,
            pnp: result.pnp_seconds,
            correct: 0.0,
        },
    };
    let pnp = match result.pose {
        Ok(pnp) => pnp,
        Err(why) => {
            record.error = Some(why);
            return record;
        }
    };
    let t = pnp.pose.translation;
    let rpy = pnp.pose.rpy_deg().ok();
    let r = pnp.pose.rodrigues();
    record.pose = Some(PoseOut {
        rvec: [r.x, r.y, r.z],
        tvec: [t.x, t.y, t.z],
        position_mm: [t.x, t.y, t.z],
        rpy_deg: rpy,
        rmse_px: pnp.rmse_px,
        iterations: pnp.iterations,
        converged: pnp.converged,
    });
    if let Some(model) = model {
        let clock = Instant::now();
        match rpy.ok_or_else(|| "the pose is at gimbal lock (pitch ±90°)".to_string()) {
            Ok(rpy) => match model.correct([t.x, t.y, t.z, rpy[0], rpy[1], rpy[2]]) {
                Ok(c) => record.corrected = Some(Some(c)),
                Err(why) => record.error = Some(format!("the model cannot correct it: {why}")),
            },
            Err(why) => record.error = Some(format!("the model cannot correct it: {why}")),
        }
        record.seconds.correct = clock.elapsed().as_secs_f64();
    }
    record
}

/// The record of an image that could not be read or solved.
fn failed_record(path: &Path, error: &CliError) -> FrameOut {
    let image = path.display().to_string();
    // The record names the image; its reason need not again.
    let text = error.to_string();
    let why = text
        .strip_prefix(&format!("{image}: "))
        .unwrap_or(&text)
        .to_owned();
    FrameOut {
        image,
        markers: Vec::new(),
        used_ids: Vec::new(),
        outlier_ids: Vec::new(),
        foreign_ids: Vec::new(),
        ambiguous_ids: Vec::new(),
        pose: None,
        corrected: None,
        error: Some(why),
        seconds: Seconds::default(),
    }
}

/// One line of the terminal output.
fn summary_line(r: &FrameOut) -> String {
    let mut line = format!("{}: {} markers", r.image, r.markers.len());
    if let Some(p) = &r.pose {
        let [x, y, z] = p.position_mm;
        line += &format!(
            ", t = [{x:.2}, {y:.2}, {z:.2}] mm, RMSE {:.3} px",
            p.rmse_px
        );
        if let Some([a, b, c]) = p.rpy_deg {
            line += &format!(", rpy = [{a:.3}, {b:.3}, {c:.3}]°");
        }
    }
    if let Some(Some(c)) = &r.corrected {
        let [x, y, z] = c.position_mm;
        let [a, b, d] = c.rpy_deg;
        line += &format!(
            "; corrected t = [{x:.2}, {y:.2}, {z:.2}] mm, rpy = [{a:.3}, {b:.3}, {d:.3}]°"
        );
    }
    if let Some(why) = &r.error {
        line += &format!("; {why}");
    }
    line + "\n"
}
