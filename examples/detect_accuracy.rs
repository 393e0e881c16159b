//! The detector's accuracy on rendered frames: the paper's target at seeded poses (roll
//! 180 ± 30°, pitch ± 30°, any yaw, 0.5–2 m), a third of the frames clean, a third noisy, a
//! third blurred and noisy, detected in the default and the decimated mode, each detection
//! scored against the renderer's truth.
//!
//! Run: `cargo run --release --example detect_accuracy -- [FRAMES] [SEED]` (150 frames and
//! seed 7 by default: the figures the README gives). The camera is the benches'
//! (`Camera::bench_640x480`: f = 800 px, 640 × 480, mild barrel distortion), our choice, not
//! the paper's (it names no focal length).

use std::error::Error;

use pose_vision::accuracy::{
    AccuracyReport, Condition, GROSS_PX, MIN_MARKERS, OFF_PX, PosePath, RESOLVED_PX, StudyParams,
    Tally, default_and_decimated, measure_accuracy,
};
use pose_vision::{Camera, Target};

fn row(mode: &str, condition: &str, t: &Tally) {
    println!(
        "{mode:<11} {condition:<8} {:>6} {:>5}/{:<5} {:>6.1} % {:>5}/{:<5} {:>6.1} % {:>8.4} {:>8.4} {:>7.2} {:>6} {:>6} {:>7}/{:<4} {:>7} {:>7.3}",
        t.frames,
        t.found,
        t.listed,
        100.0 * t.recall(),
        t.found_resolved,
        t.listed_resolved,
        100.0 * t.recall_resolved(),
        t.mean_corner_error_px(),
        t.mean_resolved_error_px(),
        t.max_corner_error_px,
        t.corners_off,
        t.corners_gross,
        t.in_part_off,
        t.in_part,
        t.misread,
        t.mean_detect_ms(),
    );
}

fn print(mode: &str, report: &AccuracyReport) {
    for (condition, tally) in Condition::ALL.iter().zip(&report.by_condition) {
        row(mode, &format!("{condition:?}").to_lowercase(), tally);
    }
    row(mode, "all", &report.total());
}

fn print_poses(mode: &str, report: &AccuracyReport) {
    let total = report.total();
    for (path, e) in PosePath::ALL.iter().zip(&total.pose) {
        println!(
            "{mode:<11} {:<13} {:>6} {:>8.3} {:>8.3} {:>9.2} {:>9.4} {:>9.4} {:>9.3}",
            format!("{path:?}"),
            e.translation_mm.len(),
            e.translation_quantile_mm(0.5),
            e.translation_quantile_mm(0.95),
            e.translation_quantile_mm(1.0),
            e.rotation_quantile_deg(0.5),
            e.rotation_quantile_deg(0.95),
            e.rotation_quantile_deg(1.0),
        );
    }
}

fn main() -> Result<(), Box<dyn Error>> {
    let mut args = std::env::args().skip(1);
    let mut study = StudyParams::default();
    if let Some(frames) = args.next() {
        study.frames = frames.parse()?;
    }
    if let Some(seed) = args.next() {
        study.seed = seed.parse()?;
    }
    let detectors = default_and_decimated();
    let reports = measure_accuracy(
        &Target::paper(),
        &Camera::bench_640x480(),
        &study,
        &detectors,
    )?;
    println!(
        "mode        frames   found/listed  recall  ≥{RESOLVED_PX} px found   recall  mean px  (≥{RESOLVED_PX})  max px  >{OFF_PX}px  >{GROSS_PX}px  \
         in part off  misread  ms/frame"
    );
    print("default", &reports[0]);
    print("decimated 2", &reports[1]);
    println!(
        "found/listed: markers the renderer shows whole (facing, corners in the image and hidden \
         by nothing) and how many were read, then those of at least {RESOLVED_PX} px (shortest side and height); \
         corner errors are over all the markers read, in brackets over those of {RESOLVED_PX} px and more. In part: markers read \
         with a corner hidden (by another part of the target or the image's edge), and how many \
         of them have a corner more than {OFF_PX} px off. Misread: an id the target does not \
         carry, or read away from its marker. ms/frame: the mean detection call, frames detected \
         one after another (not a benchmark: see `cargo bench -p pose-vision --bench detect`)."
    );
    println!();
    println!(
        "mode        pose path     frames   median mm   95 % mm    max mm  median °    95 % °     max °"
    );
    print_poses("default", &reports[0]);
    print_poses("decimated 2", &reports[1]);
    println!(
        "Pose errors of the frames all three paths could pose (at least {MIN_MARKERS} markers): \
         OutlierRule is the frame solver's path (markers with a strip of their frame hidden, \
         and those out of line with the others, left out, as `sins pose` does); AllMarkers takes every marker detected (OpenCV's pipeline); \
         WholeMarkers only the markers the renderer shows whole (what skipping every partly \
         hidden marker would give). Corner errors alone: the true camera and target."
    );
    Ok(())
}
