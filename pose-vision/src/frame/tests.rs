use nalgebra::Vector3;

use super::*;
use crate::aruco::DICT_4X4_100;
use crate::detect::DetectorParams;
use crate::pnp::PnpParams;
use crate::pose::Pose;
use crate::render::{RenderParams, render};

fn camera() -> Camera {
    Camera::new(
        800.0,
        800.0,
        319.5,
        239.5,
        640,
        480,
        [-0.08, 0.05, 0.0005, -0.0003, 0.0],
    )
    .unwrap()
}

fn solver(min_markers: usize) -> FrameSolver {
    FrameSolver::new(
        Detector::new(&DICT_4X4_100, DetectorParams::default()).unwrap(),
        Target::paper(),
        camera(),
        PnpParams::default().check().unwrap(),
        min_markers,
    )
    .unwrap()
}

#[test]
fn a_rendered_frame_gives_the_true_pose() {
    // An oblique view that shows several faces and tilted facets.
    let truth = Pose::from_rpy_deg(160.0, 25.0, 15.0, &Vector3::new(20.0, -15.0, 650.0));
    let rendered = render(
        &Target::paper(),
        &DICT_4X4_100,
        &camera(),
        &truth,
        &RenderParams::default(),
    )
    .unwrap();
    assert!(rendered.markers.len() >= 6, "{}", rendered.markers.len());
    let mut frame = solver(1);
    let result = frame.solve(&rendered.image).unwrap();
    let seen: Vec<u32> = result.detected.iter().map(|m| m.id).collect();
    let visible: Vec<u32> = rendered.markers.iter().map(|m| m.id).collect();
    assert!(
        visible.iter().all(|id| seen.contains(id)),
        "{seen:?} {visible:?}"
    );
    let pnp = result.pose.unwrap();
    // Sub-pixel corners make a sub-millimetre pose at 0.65 m.
    let position_mm = (pnp.pose.translation - truth.translation).norm();
    let angle_deg = pnp.pose.angular_distance_deg(&truth);
    assert!(position_mm < 0.5, "{position_mm} mm");
    assert!(angle_deg < 0.05, "{angle_deg}°");
    assert!(pnp.rmse_px < 0.2, "{} px", pnp.rmse_px);
    assert!(result.correspondences.foreign.is_empty());
    // The same detections solved on their own give the same pose and pairs, bit for bit.
    let again = frame.solve_detected(&rendered.image, result.detected.clone());
    assert_eq!(again.pose.unwrap().pose, pnp.pose);
    assert_eq!(again.correspondences, result.correspondences);
    assert_eq!(again.outliers, result.outliers);
    assert_eq!(again.detect_seconds, 0.0);
    // Too few of them: no pose, and why.
    let one = solver(2).solve_detected(&rendered.image, result.detected[..1].to_vec());
    assert!(one.pose.unwrap_err().contains("1 of"));
}

#[test]
fn a_blank_image_has_no_pose_and_says_why() {
    let mut frame = solver(2);
    let result = frame.solve(&GrayImage::filled(640, 480, 128)).unwrap();
    assert!(result.detected.is_empty());
    let why = result.pose.unwrap_err();
    assert!(
        why.contains("0 of the target's markers found, 2 needed"),
        "{why}"
    );
    assert_eq!(result.pnp_seconds, 0.0);
}

#[test]
fn an_image_of_another_size_is_refused() {
    let err = solver(1)
        .solve(&GrayImage::filled(320, 240, 0))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("320 × 240") && err.contains("640 × 480"),
        "{err}"
    );
}

#[test]
fn zero_markers_needed_is_refused() {
    let err = FrameSolver::new(
        Detector::new(&DICT_4X4_100, DetectorParams::default()).unwrap(),
        Target::paper(),
        camera(),
        PnpParams::default().check().unwrap(),
        0,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("min_markers"), "{err}");
}

#[test]
fn twice_seen_and_foreign_ids_are_not_used() {
    let target = Target::paper();
    let id = target.markers()[3].id;
    let corners = [
        nalgebra::Vector2::new(1.0, 1.0),
        nalgebra::Vector2::new(9.0, 1.0),
        nalgebra::Vector2::new(9.0, 9.0),
        nalgebra::Vector2::new(1.0, 9.0),
    ];
    let foreign = (0..100).find(|i| target.marker(*i).is_none()).unwrap();
    let seen = [
        DetectedMarker { id, corners },
        DetectedMarker {
            id: foreign,
            corners,
        },
        DetectedMarker { id, corners },
    ];
    let pairs = Correspondences::match_target(&target, &seen);
    assert!(pairs.markers.is_empty() && pairs.object.is_empty());
    assert_eq!(pairs.ambiguous, vec![id]);
    assert_eq!(pairs.foreign, vec![foreign]);
}

#[test]
fn markers_read_with_a_strip_of_their_frame_hidden_are_left_out() {
    // Frame 2 of the accuracy study: the top face's edge hides a strip of three ramp markers'
    // lower edges (ids 13, 21, 37: corners 2 and 3 some 2–3 px off).
    use crate::accuracy::{StudyParams, study_frames};
    let study = StudyParams {
        frames: 3,
        ..StudyParams::default()
    };
    let frame = &study_frames(&study).unwrap()[2];
    let camera = Camera::bench_640x480();
    let params = frame.condition.render_params(frame.noise_seed);
    let rendered = render(
        &Target::paper(),
        &DICT_4X4_100,
        &camera,
        &frame.pose,
        &params,
    )
    .unwrap();
    let detector = Detector::new(&DICT_4X4_100, DetectorParams::default()).unwrap();
    let pnp = PnpParams::default().check().unwrap();
    let mut frames = FrameSolver::new(detector, Target::paper(), camera, pnp, 2).unwrap();
    let result = frames.solve(&rendered.image).unwrap();
    for id in [13, 21, 37] {
        assert!(result.detected.iter().any(|m| m.id == id), "{id} read");
        assert!(
            rendered.markers.iter().all(|m| m.id != id),
            "{id} shown in part"
        );
        assert!(result.outliers.contains(&id), "{id}: {:?}", result.outliers);
    }
    let error = |r: &FrameResult| {
        let pose = &r.pose.as_ref().unwrap().pose;
        (pose.translation - frame.pose.translation).norm()
    };
    // Without the check, as OpenCV's pipeline takes them, the pose is worse.
    let every = frames.with_outlier_rule(None).unwrap();
    let all = every.solve_detected(&rendered.image, result.detected.clone());
    eprintln!(
        "{:.3} mm without them, {:.3} mm with them",
        error(&result),
        error(&all)
    );
    assert!(error(&result) < 0.5 * error(&all));
}

/// Inconsistent correspondences in a frame are the image's or the camera file's fault, not the
/// order or handedness of points the user never gave: the message says so.
#[test]
fn a_layout_that_is_not_the_targets_is_named_as_such() {
    let e = frame_pnp_error(PnpError::BehindCamera {
        behind: 39,
        total: 160,
    });
    assert!(e.contains("39 of the 160 corners behind the camera"), "{e}");
    assert!(e.contains("not laid out as on the camera target") && !e.contains("handed"));
    let e = frame_pnp_error(PnpError::Singular("the DLT"));
    assert_eq!(
        e,
        "PnP failed: singular system in the DLT; the correspondences are (nearly) degenerate"
    );
}
