//! `sins render`: the image the camera takes of the paper's target at a pose, as an 8-bit
//! grayscale PNG, with the true corners of the markers it shows as JSON.

use std::path::PathBuf;

use clap::ValueEnum;
use pose_vision::pose::{MAX_ANGLE_DEG, MAX_DISTANCE_MM};
use pose_vision::render::{Backdrop, Gradient, RenderParams, Rendered, render};
use pose_vision::{Camera, DICT_4X4_100, Pose, Target};
use serde::Serialize;
use sins_core::io::NamedPath;
use sins_core::numbers::brief;

use super::CliError;
use super::common::{IntArg, Outputs, check_paths, count, say_beside, to_json, vision_flags};
use super::image_file::{gray_png, read_gray_image};

/// Arguments of `sins render`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
Examples:
  sins render --pose 0,0,1000,180,0,0 --out top.png --corners top.json
  sins render --pose 40,-30,800,160,25,15 --blur 0.8 --noise 3 --seed 7 --out frame.png
  sins render --pose 0,0,1200,200,10,30 --background texture --gradient 0.3,45 --out busy.png
  sins render --pose 0,0,900,180,0,0 --backdrop-image photo.png --out over-photo.png

--pose x,y,z,roll,pitch,yaw is the pose of the target in the camera frame, the workspace's one
convention: p_cam = R*p_target + t, t = (x, y, z) in mm, R = Rz(yaw)*Ry(pitch)*Rx(roll) in
degrees. The camera looks along its +z, x right and y down in the image; roll 180 turns the
target's axis (+z) towards the camera, so 0,0,1000,180,0,0 looks straight down on the top
face from 1 m.

Without --camera: the paper scenario's camera (640x480, fx = fy = 400 px, principal point at
the centre, no distortion). Camera JSON: {\"fx\", \"fy\", \"cx\", \"cy\", \"width\", \"height\",
\"distortion\": [k1, k2, p1, p2, k3]} (pixels, pixel-centre coordinates).

Gray levels (our assumptions, not the paper's): white 255, black 0, the body and wedges 170,
the backdrop 60; a one-cell white quiet zone around each marker. Effects apply in this order:
gain and offset with the lighting gradient (level*gain*(1 + strength*s) + offset, s from -1 to
1 across the image along the gradient's direction, degrees clockwise from +x), then the
Gaussian blur, then the noise (seeded: one seed, one image), then rounding to 0-255.

--corners writes {\"markers\": [{\"id\", \"corners\": [[x, y] x 4]}]}: the markers facing the
camera with all four corners in the image and hidden by nothing, corners TL, TR, BR, BL in
pixel-centre coordinates (the centre of pixel (0, 0) is (0, 0)), as `sins detect --json` reports
them. Nothing is written unless everything succeeds.")]
pub struct RenderArgs {
    /// Pose of the target in the camera frame: mm and degrees (see below).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        required = true,
        value_name = "x,y,z,roll,pitch,yaw"
    )]
    pub pose: Vec<f64>,
    /// Camera intrinsics JSON (default: the paper scenario's camera).
    #[arg(long, value_name = "FILE.json")]
    pub camera: Option<PathBuf>,
    /// Write the image (8-bit grayscale PNG) to this file.
    #[arg(long, value_name = "FILE.png")]
    pub out: PathBuf,
    /// Write the true corners of the visible markers (JSON) to this file.
    #[arg(long, value_name = "FILE.json")]
    pub corners: Option<PathBuf>,
    /// Rays per pixel along each axis, 1 to 16.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 4,
        allow_hyphen_values = true
    )]
    pub supersampling: IntArg,
    /// White margin around each marker, in cells (0 to 4).
    #[arg(
        long,
        value_name = "CELLS",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    pub quiet_zone: f64,
    /// Gaussian blur, standard deviation in px (0 to 20; 0 = none).
    #[arg(
        long,
        value_name = "PX",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    pub blur: f64,
    /// Additive Gaussian noise, standard deviation in gray levels (0 to 255; 0 = none).
    #[arg(
        long,
        value_name = "LEVELS",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    pub noise: f64,
    /// Seed of the noise and the texture (0 to 2^64 - 1).
    #[arg(
        long,
        value_name = "N",
        default_value_t = 0,
        allow_hyphen_values = true
    )]
    pub seed: IntArg,
    /// Multiplicative gain (0 to 16).
    #[arg(
        long,
        value_name = "G",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    pub gain: f64,
    /// Gray levels added after the gain (-255 to 255).
    #[arg(
        long,
        value_name = "LEVELS",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    pub offset: f64,
    /// Lighting gradient: strength (0 to 1) and direction (degrees, default 0 = brighter to
    /// the right).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "STRENGTH[,DEG]"
    )]
    pub gradient: Option<Vec<f64>>,
    /// What lies behind the target: one gray level, or seeded value noise around it.
    #[arg(long, value_enum, default_value_t = BackgroundKind::Uniform)]
    pub background: BackgroundKind,
    /// Size of the texture's largest features, px (1 to 10000; --background texture).
    #[arg(
        long,
        value_name = "PX",
        default_value_t = 40.0,
        allow_hyphen_values = true
    )]
    pub texture_scale: f64,
    /// Largest departure of the texture from the backdrop level, gray levels (0 to 255).
    #[arg(
        long,
        value_name = "LEVELS",
        default_value_t = 50.0,
        allow_hyphen_values = true
    )]
    pub texture_contrast: f64,
    /// An image of the camera's size to put behind the target (8-bit grayscale PNG or PGM).
    #[arg(long, value_name = "FILE", conflicts_with = "background")]
    pub backdrop_image: Option<PathBuf>,
}

/// `--background`.
#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum BackgroundKind {
    /// One gray level.
    Uniform,
    /// Seeded fractal value noise (see --texture-scale, --texture-contrast, --seed).
    Texture,
}

/// The corners file: the shape of `sins detect --json`'s.
#[derive(Serialize)]
struct CornersOut {
    markers: Vec<MarkerOut>,
}

#[derive(Serialize)]
struct MarkerOut {
    id: u32,
    corners: [[f64; 2]; 4],
}

/// The renderer's parameters as this command's options.
const FLAGS: &[(&str, &str)] = &[
    ("supersampling", "--supersampling"),
    ("quiet_zone_cells", "--quiet-zone"),
    ("blur_sigma_px", "--blur"),
    ("noise_sigma", "--noise"),
    ("gain", "--gain"),
    ("offset", "--offset"),
    ("gradient.strength", "--gradient"),
    ("gradient.angle_deg", "--gradient"),
    ("backdrop.scale_px", "--texture-scale"),
    ("backdrop.contrast", "--texture-contrast"),
    ("backdrop", "--backdrop-image"),
    ("camera", "--camera"),
];

/// Runs `sins render`.
///
/// # Errors
/// A bad pose, option or camera file (naming the option), a backdrop image that cannot be
/// read or is not of the camera's size, outputs that clash with each other or an input, or an
/// output that cannot be written; nothing is written on failure.
pub fn run(args: &RenderArgs) -> Result<(), CliError> {
    let pose = pose_of(&args.pose)?;
    let gradient = gradient_of(args.gradient.as_deref())?;
    let seed = u64::try_from(args.seed).map_err(|_| {
        sins_core::CoreError::invalid("--seed", args.seed, "must be an integer from 0 to 2^64 - 1")
    })?;
    let supersampling = count("--supersampling", args.supersampling, 1..=16)?;
    let mut inputs = Vec::new();
    inputs.extend(
        args.camera
            .as_deref()
            .map(|p| NamedPath::new("--camera", p)),
    );
    inputs.extend(
        args.backdrop_image
            .as_deref()
            .map(|p| NamedPath::new("--backdrop-image", p)),
    );
    check_paths(
        &inputs,
        &[
            ("--out", Some(&args.out)),
            ("--corners", args.corners.as_deref()),
        ],
    )?;
    let camera = match &args.camera {
        Some(path) => Camera::from_path(path)?,
        None => pose_vision::experiment::paper_camera(),
    };
    let backdrop = match (&args.backdrop_image, args.background) {
        (Some(path), _) => Backdrop::Image(read_gray_image(path)?),
        (None, BackgroundKind::Uniform) => Backdrop::Uniform,
        (None, BackgroundKind::Texture) => Backdrop::Texture {
            scale_px: args.texture_scale,
            contrast: args.texture_contrast,
        },
    };
    let params = RenderParams {
        supersampling,
        quiet_zone_cells: args.quiet_zone,
        backdrop,
        gain: args.gain,
        offset: args.offset,
        gradient,
        blur_sigma_px: args.blur,
        noise_sigma: args.noise,
        seed,
        ..RenderParams::default()
    };
    let rendered = render(&Target::paper(), &DICT_4X4_100, &camera, &pose, &params)
        .map_err(|e| vision_flags(e, FLAGS))?;
    let mut files = Outputs::default();
    files.add(&args.out, gray_png(&rendered.image)?);
    if let Some(path) = &args.corners {
        files.add(path, to_json(&corners_of(&rendered))?);
    }
    files.write()?;
    say_beside(
        [Some(args.out.as_path()), args.corners.as_deref()]
            .into_iter()
            .flatten(),
        &summary(args, &rendered),
    )
}

/// The pose of `--pose x,y,z,roll,pitch,yaw`.
fn pose_of(values: &[f64]) -> Result<Pose, CliError> {
    match values {
        [x, y, z, roll, pitch, yaw] if values.iter().all(|v| v.is_finite()) => {
            let distance = x.hypot(*y).hypot(*z);
            if distance > MAX_DISTANCE_MM {
                return Err(CliError::Invalid(format!(
                    "--pose {}: the target would be {:e} mm from the camera; at most \
                     {MAX_DISTANCE_MM:e} mm (1 km)",
                    join(values),
                    distance
                )));
            }
            if let Some(angle) = [roll, pitch, yaw]
                .into_iter()
                .find(|a| a.abs() > MAX_ANGLE_DEG)
            {
                return Err(CliError::Invalid(format!(
                    "--pose {}: an angle of {}° is no orientation to render; give roll, pitch \
                     and yaw within ±{MAX_ANGLE_DEG}° (e.g. 180, not 180 plus a multiple of 360 \
                     that large)",
                    join(values),
                    brief(*angle)
                )));
            }
            Ok(Pose::from_rpy_deg(
                *roll,
                *pitch,
                *yaw,
                &[*x, *y, *z].into(),
            ))
        }
        _ => Err(CliError::Invalid(format!(
            "--pose {}: give six finite numbers x,y,z,roll,pitch,yaw (mm, degrees), e.g. \
             --pose 0,0,1000,180,0,0",
            join(values)
        ))),
    }
}

/// The gradient of `--gradient STRENGTH[,DEG]` (none without it).
fn gradient_of(values: Option<&[f64]>) -> Result<Gradient, CliError> {
    match values {
        None => Ok(Gradient::default()),
        Some([strength]) => Ok(Gradient {
            strength: *strength,
            angle_deg: 0.0,
        }),
        Some([strength, angle_deg]) => Ok(Gradient {
            strength: *strength,
            angle_deg: *angle_deg,
        }),
        Some(other) => Err(CliError::Invalid(format!(
            "--gradient {}: give the strength (0 to 1) and optionally the direction in \
             degrees, e.g. --gradient 0.3,45",
            join(other)
        ))),
    }
}

fn join(values: &[f64]) -> String {
    values
        .iter()
        .map(|&v| brief(v))
        .collect::<Vec<_>>()
        .join(",")
}

fn corners_of(rendered: &Rendered) -> CornersOut {
    CornersOut {
        markers: rendered
            .markers
            .iter()
            .map(|m| MarkerOut {
                id: m.id,
                corners: m.corners.map(|c| [c.x, c.y]),
            })
            .collect(),
    }
}

/// What was written, in a line or two.
fn summary(args: &RenderArgs, rendered: &Rendered) -> String {
    let ids: Vec<String> = rendered.markers.iter().map(|m| m.id.to_string()).collect();
    let mut text = format!(
        "rendered {} x {} px with {} marker(s) fully visible{} to {}",
        rendered.image.width(),
        rendered.image.height(),
        ids.len(),
        if ids.is_empty() {
            String::new()
        } else {
            format!(" (ids {})", ids.join(", "))
        },
        args.out.display()
    );
    if let Some(path) = &args.corners {
        text.push_str(&format!("; true corners to {}", path.display()));
    }
    text.push('\n');
    text
}
