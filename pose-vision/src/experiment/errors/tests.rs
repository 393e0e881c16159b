use super::*;
use approx::assert_relative_eq;

#[test]
fn corner_sigma_grows_below_the_reference_side() {
    let n = CornerNoise {
        sigma_px: 0.4,
        reference_side_px: 20.0,
        exponent: 1.5,
    };
    assert_eq!(n.sigma(40.0), 0.4);
    assert_eq!(n.sigma(20.0), 0.4);
    assert_relative_eq!(n.sigma(5.0), 0.4 * 8.0, epsilon = 1e-12);
    assert_eq!(CornerNoise::none().sigma(5.0), 0.0);
}

#[test]
fn true_camera_applies_the_calibration_error() {
    let nominal = Camera::new(
        440.0,
        440.0,
        319.5,
        239.5,
        640,
        480,
        [0.1, 0.0, 0.0, 0.0, 0.0],
    )
    .unwrap();
    let e = CalibrationError {
        focal_scale: [0.01, -0.02],
        principal_point_px: [3.0, -4.0],
        distortion: [-0.02, 0.01, 0.0, 0.0, 0.0],
    };
    let t = e.true_camera(&nominal).unwrap();
    assert_relative_eq!(t.fx(), 444.4, epsilon = 1e-12);
    assert_relative_eq!(t.fy(), 431.2, epsilon = 1e-12);
    assert_eq!((t.cx(), t.cy()), (322.5, 235.5));
    assert_relative_eq!(t.distortion()[0], 0.08, epsilon = 1e-15);
    assert_eq!(t.distortion()[1], 0.01);
    assert_eq!(
        CalibrationError::none().true_camera(&nominal).unwrap(),
        nominal
    );
}

#[test]
fn only_keeps_one_source() {
    let paper = ErrorSources::default();
    for source in Source::ALL {
        let one = paper.only(source);
        assert_ne!(one, ErrorSources::none(), "{source:?}");
        // Switching every source on one at a time covers every field.
        assert!(one.validate().is_ok());
    }
    let focal = paper.only(Source::FocalLength);
    assert_eq!(focal.calibration.focal_scale, paper.calibration.focal_scale);
    assert_eq!(focal.calibration.principal_point_px, [0.0; 2]);
    assert_eq!(
        paper.only(Source::TargetScale).placement.marker_sigma_mm,
        0.0
    );
}

#[test]
fn registration_pose_is_the_rotation_vector_in_degrees() {
    let r = Registration {
        rotation_deg: [0.0, 0.0, 90.0],
        translation_mm: [1.0, 2.0, 3.0],
    };
    let p = r.pose();
    assert_relative_eq!(p.rotation * Vector3::x(), Vector3::y(), epsilon = 1e-15);
    assert_eq!(p.translation, Vector3::new(1.0, 2.0, 3.0));
}

#[test]
fn validation_names_the_field() {
    let name = |edit: fn(&mut ErrorSources)| {
        let mut e = ErrorSources::default();
        edit(&mut e);
        match e.validate() {
            Err(VisionError::InvalidParameter { name, .. }) => name,
            other => panic!("{other:?}"),
        }
    };
    assert_eq!(
        name(|e| e.corner_noise.sigma_px = -0.1),
        "corner_noise.sigma_px"
    );
    assert_eq!(
        name(|e| e.corner_noise.reference_side_px = 0.0),
        "corner_noise.reference_side_px"
    );
    assert_eq!(
        name(|e| e.corner_noise.exponent = f64::NAN),
        "corner_noise.exponent"
    );
    assert_eq!(
        name(|e| e.calibration.focal_scale[1] = 0.6),
        "calibration.focal_scale[1]"
    );
    assert_eq!(
        name(|e| e.calibration.distortion[4] = f64::INFINITY),
        "calibration.distortion[4]"
    );
    assert_eq!(name(|e| e.placement.scale = 0.2), "placement.scale");
    assert_eq!(
        name(|e| e.camera_registration.rotation_deg[2] = 11.0),
        "camera_registration.rotation_deg[2]"
    );
    assert_eq!(
        name(|e| e.probe_registration.rotation_deg = [8.0, 8.0, 0.0]),
        "probe_registration.rotation_deg"
    );
    assert_eq!(
        name(|e| e.probe_registration.translation_mm[0] = f64::NAN),
        "probe_registration.translation_mm[0]"
    );
    assert_eq!(name(|e| e.time_offset_s = 2.0), "time_offset_s");
    assert_eq!(name(|e| e.flip_probability = 1.5), "flip_probability");
    assert_eq!(name(|e| e.tracker.sigma_deg = -1.0), "tracker.sigma_deg");
}
