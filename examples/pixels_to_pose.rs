//! From pixels to pose: the paper's camera target rendered at a few poses, its ArUco markers
//! found in each image, and its pose estimated by Levenberg–Marquardt PnP, markers out of line
//! with the others left out — the per-frame path of `sins pose`, in Rust, scored against the
//! truth the renderer knows.
//!
//! Run: `cargo run --release --example pixels_to_pose`. `sins reproduce --images` runs the same
//! path on every frame of the simulated experiment and then fits and applies the SINS model.
//!
//! The camera is the benches' (`Camera::bench_640x480`), not the paper's (the paper names no
//! focal length): f = 800 px on a 640 × 480 sensor with mild barrel distortion, the target
//! about a metre away, so that 6–12 markers of 10–60 px show in each view.

use std::error::Error;

use nalgebra::Vector3;
use pose_vision::frame::FrameSolver;
use pose_vision::pose::angular_distance;
use pose_vision::render::{RenderParams, Verdict, render, score};
use pose_vision::{Camera, DICT_4X4_100, Detector, DetectorParams, PnpParams, Pose, Target};

/// The views: roll, pitch, yaw (degrees) of the target in the camera frame and its position
/// (mm). A roll near 180° turns the target's +z face toward the camera.
const VIEWS: [([f64; 3], [f64; 3]); 5] = [
    ([180.0, 0.0, 0.0], [0.0, 0.0, 1000.0]),
    ([170.0, 12.0, 20.0], [30.0, -20.0, 900.0]),
    ([160.0, -15.0, -30.0], [-60.0, 40.0, 1100.0]),
    ([195.0, 20.0, 60.0], [80.0, 50.0, 1200.0]),
    ([150.0, 5.0, 120.0], [-40.0, -60.0, 950.0]),
];

/// Markers at least this large (px, `render::marker_size_px`: the shortest side and the
/// smallest height) are well resolved: their corners come out within a few hundredths of a
/// pixel. A marker seen within some 20° of edge-on is 8–10 px across its slant, and its
/// corners are off by tenths of a pixel to two pixels.
const RESOLVED_PX: f64 = 15.0;

/// What one view gave, against the truth.
struct View {
    /// Markers the renderer shows whole: facing the camera, all four corners in the image and
    /// nothing in front of them.
    whole: usize,
    /// Of those, the ones the detector read.
    read_whole: usize,
    /// Markers read that the renderer shows only in part (an edge of the body or a facet's
    /// wedge in front of their border): their ids are right but the hidden corners are off.
    read_in_part: usize,
    /// Misreads: ids the target does not carry, or read away from their marker.
    misread: usize,
    /// Mean distance of the whole markers' corners from their true image positions (px), for
    /// the markers of at least [`RESOLVED_PX`].
    corner_error_px: f64,
    /// The largest corner error of the other whole markers read, the steeply slanted ones
    /// (px; 0 when there are none).
    slanted_error_px: f64,
    /// PnP's position error (mm) and rotation error (degrees).
    translation_error_mm: f64,
    rotation_error_deg: f64,
    /// Ids of the markers read but left out of PnP, out of line with the others.
    left_out: Vec<u32>,
    detect_ms: f64,
    pnp_us: f64,
}

/// Renders, detects and solves every view.
fn run() -> Result<Vec<View>, Box<dyn Error>> {
    let camera = Camera::bench_640x480();
    let target = Target::paper();
    let detector = Detector::new(&DICT_4X4_100, DetectorParams::default())?;
    let solver = PnpParams::default().check()?;
    let mut frames = FrameSolver::new(detector, target.clone(), camera, solver, 2)?;
    let mut views = Vec::new();
    for ([roll, pitch, yaw], [x, y, z]) in VIEWS {
        let truth = Pose::from_rpy_deg(roll, pitch, yaw, &Vector3::new(x, y, z));
        let rendered = render(
            &target,
            &DICT_4X4_100,
            &camera,
            &truth,
            &RenderParams::default(),
        )?;
        let frame = frames.solve(&rendered.image)?;
        let (mut errors, mut slanted, mut read_whole) = (Vec::new(), 0.0_f64, 0);
        let (mut read_in_part, mut misread) = (0, 0);
        for scored in score(&frame.detected, &rendered, &target, &camera, &truth) {
            match scored.verdict {
                Verdict::Whole { errors_px, size_px } => {
                    read_whole += 1;
                    if size_px >= RESOLVED_PX {
                        errors.extend(errors_px);
                    } else {
                        slanted = errors_px.into_iter().fold(slanted, f64::max);
                    }
                }
                Verdict::InPart { .. } => read_in_part += 1,
                Verdict::Misread => misread += 1,
            }
        }
        let pose = frame.pose.map_err(|why| format!("no pose: {why}"))?.pose;
        views.push(View {
            whole: rendered.markers.len(),
            read_whole,
            read_in_part,
            misread,
            corner_error_px: errors.iter().sum::<f64>() / errors.len().max(1) as f64,
            slanted_error_px: slanted,
            translation_error_mm: (pose.translation - truth.translation).norm(),
            rotation_error_deg: angular_distance(&pose.rotation, &truth.rotation).to_degrees(),
            left_out: frame.outliers,
            detect_ms: frame.detect_seconds * 1e3,
            pnp_us: frame.pnp_seconds * 1e6,
        });
    }
    Ok(views)
}

fn main() -> Result<(), Box<dyn Error>> {
    println!(
        "view  whole markers read  read in part  misread  corner error (slanted, max)  \
         position error  rotation error  detect   PnP  left out"
    );
    for (k, v) in run()?.iter().enumerate() {
        println!(
            "{k:>4}  {:>12}/{:<5}  {:>12}  {:>7}  {:>9.3} px ({:>5.2} px)  {:>11.3} mm  {:>12.4}°  \
             {:>5.2} ms  {:>3.0} µs  {:?}",
            v.read_whole,
            v.whole,
            v.read_in_part,
            v.misread,
            v.corner_error_px,
            v.slanted_error_px,
            v.translation_error_mm,
            v.rotation_error_deg,
            v.detect_ms,
            v.pnp_us,
            v.left_out
        );
    }
    println!(
        "Corner errors are over the markers of {RESOLVED_PX} px and more; in brackets \
         the worst of the steeply slanted ones. A marker read in part (its border behind an edge \
         of the body) has its id right and its hidden corners off by a pixel or two; the frame \
         solver leaves such markers, and the slanted ones, out of PnP when their corners are out \
         of line with the others' (left out: the ids listed). Most whole markers not read are \
         slivers a few pixels wide. This is one image's error: the camera's systematic errors \
         that SINS removes come from the rig, which `sins reproduce --images` simulates."
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_view_is_read_without_misreads_and_posed_to_a_millimetre() {
        for (k, v) in run().unwrap().iter().enumerate() {
            assert_eq!(v.misread, 0, "view {k} misread a marker");
            assert!(v.read_whole >= 4, "view {k}: {}/{}", v.read_whole, v.whole);
            assert!(
                v.corner_error_px < 0.1,
                "view {k}: {} px",
                v.corner_error_px
            );
            assert!(
                v.translation_error_mm < 1.0 && v.rotation_error_deg < 0.2,
                "view {k}: {} mm, {}°",
                v.translation_error_mm,
                v.rotation_error_deg
            );
        }
    }
}
