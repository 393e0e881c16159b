//! The detector on 30 frames of the accuracy study (`pose_vision::accuracy`: seeded poses of
//! the paper's target, clean, noisy and blurred), both modes, scored against the renderer's
//! truth, and the poses PnP makes of the detections. `cargo run --release --example detect_accuracy` prints the same figures on 150.

use pose_vision::accuracy::{StudyParams, default_and_decimated, measure_accuracy};
use pose_vision::{Camera, Target};

#[test]
fn the_study_frames_are_read_without_misreads_to_a_tenth_of_a_pixel() {
    let study = StudyParams {
        frames: 30,
        ..StudyParams::default()
    };
    let detectors = default_and_decimated();
    let reports = measure_accuracy(
        &Target::paper(),
        &Camera::bench_640x480(),
        &study,
        &detectors,
    )
    .unwrap();
    for report in &reports {
        let t = report.total();
        let mode = format!("decimation {}", report.detector.decimation);
        eprintln!(
            "{mode}: {}/{} listed ({}/{} of 18 px and more), mean corner error {:.4} px \
             ({:.4} px), {} corners > 0.5 px, {} in part, {} misread",
            t.found,
            t.listed,
            t.found_resolved,
            t.listed_resolved,
            t.mean_corner_error_px(),
            t.mean_resolved_error_px(),
            t.corners_off,
            t.in_part,
            t.misread
        );
        assert_eq!(t.misread, 0, "{mode}");
        assert_eq!(t.corners_gross, 0, "{mode}");
        assert!(t.mean_corner_error_px() < 0.1, "{mode}");
        assert!(t.mean_resolved_error_px() < 0.05, "{mode}");
        // The one resolved marker the default mode misses (frame 21, id 2) has its frame
        // crossed by a wedge's edge; OpenCV 5.1 does not read it either.
        assert!(t.found_resolved + 1 >= t.listed_resolved, "{mode}");
        assert!(t.listed_resolved >= 90, "{mode}");
        // The pose: leaving out the markers with a strip of their frame hidden and those out of
        // line with the others cuts the median error of taking every marker by 65–85 % (30
        // frames: 0.15 against 1.08 mm by default, 0.26 against 0.79 mm decimated), and does
        // better than only the whole markers (0.26 and 0.28 mm): it also leaves out whole
        // markers with bad corners.
        let [rule, all, whole] = &t.pose;
        eprintln!(
            "{mode}: {} frames posed, median position error {:.3} mm with the outlier rule, \
             {:.3} mm with every marker, {:.3} mm with the whole ones",
            rule.translation_mm.len(),
            rule.translation_quantile_mm(0.5),
            all.translation_quantile_mm(0.5),
            whole.translation_quantile_mm(0.5)
        );
        assert!(rule.translation_mm.len() >= 25, "{mode}");
        assert!(rule.translation_quantile_mm(0.5) < 0.5 * all.translation_quantile_mm(0.5));
        assert!(whole.translation_quantile_mm(0.5) < 0.7 * all.translation_quantile_mm(0.5));
        assert!(rule.translation_quantile_mm(0.5) < whole.translation_quantile_mm(0.5));
        assert!(rule.translation_quantile_mm(1.0) < 5.0, "{mode}");
        assert!(rule.rotation_quantile_deg(1.0) < 0.5, "{mode}");
    }
    // The decimated mode reads every resolved marker, the 45° ones too (their shrunk contours
    // were not quadrilaterals under OpenCV's tolerance).
    let decimated = reports[1].total();
    assert_eq!(decimated.found_resolved, decimated.listed_resolved);
}
