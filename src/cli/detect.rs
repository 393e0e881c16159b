//! `sins detect`: the ArUco markers (DICT_4X4_100) in an 8-bit grayscale PNG or binary PGM, by
//! pose-vision's detector (OpenCV's pipeline and defaults, sub-pixel corners).

use std::path::PathBuf;
use std::time::Instant;

use pose_vision::aruco::DICT_4X4_100;
use pose_vision::detect::{DetectedMarker, Detector, DetectorParams};
use serde::Serialize;
use sins_core::io::NamedPath;

use super::CliError;
use super::common::{DecimateArg, check_paths, say, say_beside};
use super::image_file::read_gray_image;

/// Arguments of `sins detect`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
Examples:
  sins detect frame.png
  sins detect frame.pgm --json markers.json
  sins detect frame.png --decimate 2

The image must be 8-bit grayscale: a PNG (colour type gray, bit depth 8) or a binary PGM (P5,
maxval up to 255; other maxvals are scaled to 0-255), at most 2^26 pixels.

Output JSON (corners TL, TR, BR, BL of each marker, clockwise in the image, in pixel-centre
coordinates: the centre of pixel (0, 0) is (0, 0); markers in id order):
  {\"image\": {\"width\": W, \"height\": H},
   \"markers\": [{\"id\": 7, \"corners\": [[x, y], [x, y], [x, y], [x, y]]}, ...],
   \"seconds\": detection time without I/O}

seconds is the detection proper: the detector's buffers are allocated for the image's size
before the clock starts, so it is what each frame of a video costs.

--decimate 2 (OpenCV's \"Aruco3\" idea) thresholds and traces contours on the image shrunk
2 x 2 and reads the bits and sub-pixel corners at full resolution: about a third less time on
a 640 x 480 frame, the same corners; markers under about 18 px a side may be skipped.")]
pub struct DetectArgs {
    /// The image: 8-bit grayscale PNG or binary PGM (P5).
    #[arg(value_name = "IMAGE")]
    pub image: PathBuf,
    /// Write the markers as JSON to this file (written atomically; `-` for stdout).
    #[arg(long, value_name = "FILE.json")]
    pub json: Option<PathBuf>,
    /// Report the corners of the contours, without sub-pixel refinement (OpenCV's default
    /// CORNER_REFINE_NONE).
    #[arg(long, conflicts_with = "decimate")]
    pub no_refine: bool,
    #[command(flatten)]
    pub decimate: DecimateArg,
}

/// The output file.
#[derive(Serialize)]
struct Output<'a> {
    image: ImageSize,
    markers: &'a [DetectedMarker],
    seconds: f64,
}

#[derive(Serialize)]
struct ImageSize {
    width: usize,
    height: usize,
}

/// Runs `sins detect`.
///
/// # Errors
/// An image that cannot be read or is not 8-bit grayscale (naming what is wrong), or an output
/// that cannot be written.
pub fn run(args: &DetectArgs) -> Result<(), CliError> {
    check_paths(
        &[NamedPath::new("IMAGE", &args.image)],
        &[("--json", args.json.as_deref())],
    )?;
    let decimation = args.decimate.factor()?;
    let image = read_gray_image(&args.image)?;
    let params = DetectorParams {
        refine_corners: !args.no_refine,
        decimation,
        ..DetectorParams::default()
    };
    let mut detector = Detector::new(&DICT_4X4_100, params)?;
    // Buffers first, so that `seconds` is the detection alone.
    detector.prepare(image.width(), image.height());
    let clock = Instant::now();
    let markers = detector.detect(&image);
    let seconds = clock.elapsed().as_secs_f64();
    let ids: Vec<String> = markers.iter().map(|m| m.id.to_string()).collect();
    let summary = format!(
        "found {} marker(s) in the {} x {} image in {seconds:.6} s{}{}\n",
        markers.len(),
        image.width(),
        image.height(),
        if ids.is_empty() { "" } else { ": ids " },
        ids.join(", ")
    );
    let Some(out) = &args.json else {
        let mut text = summary;
        for m in &markers {
            let c: Vec<String> = m
                .corners
                .iter()
                .map(|p| format!("({:.3}, {:.3})", p.x, p.y))
                .collect();
            text.push_str(&format!("  {:>2}: {}\n", m.id, c.join(" ")));
        }
        return say(&text);
    };
    let output = Output {
        image: ImageSize {
            width: image.width(),
            height: image.height(),
        },
        markers: &markers,
        seconds,
    };
    let bytes = serde_json::to_vec_pretty(&output).map_err(|source| CliError::Json {
        path: out.clone(),
        source,
    })?;
    sins_core::io::write_output(out, &bytes)?;
    say_beside(
        [out.as_path()],
        &format!("{}wrote {}\n", summary, out.display()),
    )
}
