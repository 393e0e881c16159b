//! The paper's design claim, checked: from any direction within 90° of the target's axis, at
//! 1–3 m, at least two markers on distinct non-parallel planes are detectable.
//!
//! # What "detectable" means here
//! The camera sits at distance `d` from the target centre in direction `(θ, φ)` — `θ` the angle
//! from the axis (0° on the axis, 90° on the rim of the hemisphere), `φ` the azimuth from `+x`
//! towards `+y` — and looks at the target centre, with the image x axis along the azimuthal
//! direction `φ̂` and the image y axis (down) along `θ̂`, so the axis points up in the image.
//! A marker is detectable when all of these hold:
//! 1. **front-facing** with viewing angle (between its normal and the direction from its centre
//!    to the camera) at most `max_view_angle_deg`;
//! 2. **not hidden by the body**: the segment from each corner to the camera centre does not pass
//!    through the body box (a slab test against the box shrunk by [`SURFACE_EPS_MM`], so rays
//!    that only touch the surface a marker lies on do not count). The facet wedges themselves
//!    are not modelled as occluders;
//! 3. all four corners project **inside the image**;
//! 4. **resolvable**: the shortest projected side divided by `cells_across` (6 for a 4×4 marker
//!    with its 1-cell border) is at least `min_cell_px`. The shortest side is what limits
//!    decoding under foreshortening: the bits along it get the fewest pixels.
//!
//! Two markers are on **distinct non-parallel planes** when the angle between the lines of their
//! normals exceeds `plane_tol_deg`.

use std::fmt;

use nalgebra::{Matrix3, Rotation3, Vector2, Vector3};
use serde::Serialize;

use crate::camera::Camera;
use crate::error::{Result, VisionError};
use crate::pose::Pose;
use crate::target::{Marker, Target};

/// Rays are tested against the body box shrunk by this much (mm), so that a ray leaving a
/// marker that lies on the surface is not counted as hitting the body it starts on.
pub const SURFACE_EPS_MM: f64 = 1e-6;

/// Parameters of the visibility sweep; the defaults are the ones the report uses.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VisibilityParams {
    /// Largest angle between a marker's normal and the direction to the camera (degrees).
    pub max_view_angle_deg: f64,
    /// Smallest projected cell size for decoding (pixels).
    pub min_cell_px: f64,
    /// Cells across a marker including the border (6 for DICT_4X4_*).
    pub cells_across: u32,
    /// Grid step of the directions, in θ and φ (degrees); θ = 90° is always included.
    pub step_deg: f64,
    /// Camera distances from the target centre (mm).
    pub distances_mm: Vec<f64>,
    /// Normals whose lines are closer than this are one plane (degrees).
    pub plane_tol_deg: f64,
    /// How many failing views the report lists.
    pub max_listed: usize,
}

impl Default for VisibilityParams {
    fn default() -> Self {
        Self {
            max_view_angle_deg: 75.0,
            min_cell_px: 2.0,
            cells_across: 6,
            step_deg: 5.0,
            distances_mm: vec![1000.0, 2000.0, 3000.0],
            plane_tol_deg: 5.0,
            max_listed: 50,
        }
    }
}

impl VisibilityParams {
    /// Checks the parameters.
    ///
    /// # Errors
    /// [`VisionError::InvalidInput`] naming the parameter and its valid range.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(VisionError::InvalidInput(m));
        if !(self.max_view_angle_deg > 0.0 && self.max_view_angle_deg < 90.0) {
            return bad(format!(
                "max viewing angle {}° must be in (0°, 90°)",
                self.max_view_angle_deg
            ));
        }
        if !(self.min_cell_px.is_finite() && self.min_cell_px >= 0.0) {
            return bad(format!(
                "min cell size {} px must be finite and ≥ 0",
                self.min_cell_px
            ));
        }
        if self.cells_across == 0 {
            return bad("cells across a marker must be ≥ 1".into());
        }
        if !(self.step_deg >= 0.1 && self.step_deg <= 90.0) {
            return bad(format!(
                "direction step {}° must be in [0.1°, 90°]",
                self.step_deg
            ));
        }
        if self.distances_mm.is_empty() {
            return bad("give at least one distance (mm)".into());
        }
        if let Some(d) = self
            .distances_mm
            .iter()
            .find(|d| !(d.is_finite() && **d > 0.0))
        {
            return bad(format!("distance {d} mm must be finite and > 0"));
        }
        if !(self.plane_tol_deg >= 0.0 && self.plane_tol_deg < 90.0) {
            return bad(format!(
                "plane tolerance {}° must be in [0°, 90°)",
                self.plane_tol_deg
            ));
        }
        Ok(())
    }
}

/// Where a camera is: angle from the target's axis, azimuth, distance from the target centre.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ViewPoint {
    /// θ, degrees from the axis (0–90).
    pub angle_from_axis_deg: f64,
    /// φ, degrees from `+x` towards `+y`.
    pub azimuth_deg: f64,
    /// Distance of the camera centre from the target centre, mm.
    pub distance_mm: f64,
}

/// What one camera position sees.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ViewResult {
    /// The camera position.
    pub at: ViewPoint,
    /// Number of detectable markers.
    pub visible_markers: usize,
    /// Number of distinct non-parallel planes among them.
    pub distinct_planes: usize,
    /// Ids of the detectable markers.
    pub visible_ids: Vec<u32>,
}

/// Worst case at one distance.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DistanceSummary {
    /// Camera distance, mm.
    pub distance_mm: f64,
    /// Fewest detectable markers over the directions.
    pub min_visible_markers: usize,
    /// Fewest distinct planes over the directions.
    pub min_distinct_planes: usize,
    /// Directions with fewer than two distinct planes.
    pub failing_views: usize,
    /// Largest angle from the axis (degrees) of a failing direction, if any.
    pub max_failing_angle_deg: Option<f64>,
    /// Smallest angle from the axis (degrees) of a failing direction, if any.
    pub min_failing_angle_deg: Option<f64>,
}

/// The result of the sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VisibilityReport {
    /// Parameters used.
    pub params: VisibilityParams,
    /// Camera used.
    pub camera: Camera,
    /// Number of camera positions evaluated.
    pub views: usize,
    /// Whether every view has at least two markers on distinct non-parallel planes.
    pub claim_holds: bool,
    /// Fewest detectable markers over all views.
    pub min_visible_markers: usize,
    /// Where that minimum first occurs (sweep order: distance, θ, φ ascending).
    pub min_visible_markers_at: ViewPoint,
    /// Fewest distinct planes over all views.
    pub min_distinct_planes: usize,
    /// Where that minimum first occurs.
    pub min_distinct_planes_at: ViewPoint,
    /// Views (direction and distance) with fewer than two distinct planes.
    pub failing_views: usize,
    /// Directions failing at one distance at least.
    pub failing_directions: usize,
    /// The first `max_listed` failing views.
    pub failing: Vec<ViewResult>,
    /// Worst case per distance.
    pub per_distance: Vec<DistanceSummary>,
}

/// Unit direction at angle `theta` from `+z` and azimuth `phi` (radians).
pub fn view_direction(theta: f64, phi: f64) -> Vector3<f64> {
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    Vector3::new(st * cp, st * sp, ct)
}

/// Pose (target → camera) of a camera at `distance` in direction `(theta, phi)` (radians)
/// looking at the target origin, image x along `φ̂`, image y (down) along `θ̂`.
pub fn camera_looking_at_centre(theta: f64, phi: f64, distance: f64) -> Pose {
    let r_hat = view_direction(theta, phi);
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    let phi_hat = Vector3::new(-sp, cp, 0.0);
    let theta_hat = Vector3::new(ct * cp, ct * sp, -st);
    // Rows are the camera axes in target coordinates; φ̂ × θ̂ = −r̂, so the frame is right-handed.
    let r = Matrix3::from_rows(&[
        phi_hat.transpose(),
        theta_hat.transpose(),
        (-r_hat).transpose(),
    ]);
    let rotation = Rotation3::from_matrix_unchecked(r);
    let centre = r_hat * distance;
    Pose::new(rotation, -(rotation * centre))
}

/// Whether the segment `a → b` passes through the interior of the box `|p_i| < half_i − ε`
/// ([`SURFACE_EPS_MM`]); slab method.
pub fn segment_hits_box(a: &Vector3<f64>, b: &Vector3<f64>, half: &Vector3<f64>) -> bool {
    let d = b - a;
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for i in 0..3 {
        let h = half[i] - SURFACE_EPS_MM;
        if d[i] == 0.0 {
            if a[i].abs() >= h {
                return false;
            }
            continue;
        }
        let (ta, tb) = ((-h - a[i]) / d[i], (h - a[i]) / d[i]);
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
        if t0 >= t1 {
            return false;
        }
    }
    true
}

/// Number of distinct non-parallel planes among unit normals: greedy clustering of the normals'
/// lines with tolerance `tol` (radians).
pub fn distinct_planes<'a>(normals: impl IntoIterator<Item = &'a Vector3<f64>>, tol: f64) -> usize {
    let cos_tol = tol.cos();
    let mut reps: Vec<&Vector3<f64>> = Vec::new();
    for n in normals {
        if reps.iter().all(|r| r.dot(n).abs() < cos_tol) {
            reps.push(n);
        }
    }
    reps.len()
}

/// Whether `marker` is detectable by `camera` at `pose` (see the module docs).
pub fn marker_detectable(
    marker: &Marker,
    target: &Target,
    camera: &Camera,
    pose: &Pose,
    params: &VisibilityParams,
) -> bool {
    let cam_centre = pose.inverse().translation;
    let to_cam = (cam_centre - marker.centre).normalize();
    if marker.normal.dot(&to_cam) < params.max_view_angle_deg.to_radians().cos() {
        return false;
    }
    let half = target.half_extents();
    if marker
        .corners
        .iter()
        .any(|c| segment_hits_box(c, &cam_centre, &half))
    {
        return false;
    }
    let mut uv = [Vector2::zeros(); 4];
    for (p, c) in uv.iter_mut().zip(&marker.corners) {
        match camera.project(pose, c) {
            Ok(q) if camera.is_inside_image(&q) => *p = q,
            _ => return false,
        }
    }
    let shortest = (0..4)
        .map(|i| (uv[(i + 1) % 4] - uv[i]).norm())
        .fold(f64::INFINITY, f64::min);
    shortest / f64::from(params.cells_across) >= params.min_cell_px
}

/// Evaluates one camera position (angles in degrees, distance in mm).
pub fn evaluate_view(
    target: &Target,
    camera: &Camera,
    params: &VisibilityParams,
    at: ViewPoint,
) -> ViewResult {
    let pose = camera_looking_at_centre(
        at.angle_from_axis_deg.to_radians(),
        at.azimuth_deg.to_radians(),
        at.distance_mm,
    );
    let seen: Vec<&Marker> = target
        .markers()
        .iter()
        .filter(|m| marker_detectable(m, target, camera, &pose, params))
        .collect();
    ViewResult {
        at,
        visible_markers: seen.len(),
        distinct_planes: distinct_planes(
            seen.iter().map(|m| &m.normal),
            params.plane_tol_deg.to_radians(),
        ),
        visible_ids: seen.iter().map(|m| m.id).collect(),
    }
}

/// `0, step, 2·step, … < end`, then `end` itself if `include_end`.
fn grid(step: f64, end: f64, include_end: bool) -> Vec<f64> {
    let mut v: Vec<f64> = (0..)
        .map(|i| f64::from(i) * step)
        .take_while(|x| *x < end - 1e-9)
        .collect();
    if include_end {
        v.push(end);
    }
    v
}

/// The camera directions of the sweep, `(θ, φ)` in degrees: θ from 0 to 90 inclusive, φ over
/// [0, 360) (a single φ on the axis).
pub fn sweep_directions(step_deg: f64) -> Vec<(f64, f64)> {
    let azimuths = grid(step_deg, 360.0, false);
    grid(step_deg, 90.0, true)
        .into_iter()
        .flat_map(|t| {
            let az = if t == 0.0 {
                vec![0.0]
            } else {
                azimuths.clone()
            };
            az.into_iter().map(move |p| (t, p))
        })
        .collect()
}

/// Sweeps the hemisphere around the target's axis at every distance and reports the worst case.
///
/// # Errors
/// [`VisionError::InvalidInput`] for invalid parameters.
pub fn analyse(
    target: &Target,
    camera: &Camera,
    params: &VisibilityParams,
) -> Result<VisibilityReport> {
    params.validate()?;
    let directions = sweep_directions(params.step_deg);
    let mut all = Vec::with_capacity(directions.len() * params.distances_mm.len());
    let mut per_distance = Vec::with_capacity(params.distances_mm.len());
    for &distance_mm in &params.distances_mm {
        let views: Vec<ViewResult> = directions
            .iter()
            .map(|&(t, p)| {
                let at = ViewPoint {
                    angle_from_axis_deg: t,
                    azimuth_deg: p,
                    distance_mm,
                };
                evaluate_view(target, camera, params, at)
            })
            .collect();
        let failing: Vec<&ViewResult> = views.iter().filter(|v| v.distinct_planes < 2).collect();
        let fail_angles = failing.iter().map(|v| v.at.angle_from_axis_deg);
        per_distance.push(DistanceSummary {
            distance_mm,
            min_visible_markers: views.iter().map(|v| v.visible_markers).min().unwrap_or(0),
            min_distinct_planes: views.iter().map(|v| v.distinct_planes).min().unwrap_or(0),
            failing_views: failing.len(),
            max_failing_angle_deg: fail_angles.clone().reduce(f64::max),
            min_failing_angle_deg: fail_angles.reduce(f64::min),
        });
        all.extend(views);
    }
    // `validate` guarantees at least one distance and direction; min_by_key keeps the first.
    let by_markers = all.iter().min_by_key(|v| v.visible_markers);
    let by_planes = all.iter().min_by_key(|v| v.distinct_planes);
    let (Some(by_markers), Some(by_planes)) = (by_markers, by_planes) else {
        return Err(VisionError::InvalidInput("the sweep has no views".into()));
    };
    let failing: Vec<&ViewResult> = all.iter().filter(|v| v.distinct_planes < 2).collect();
    let mut failing_dirs: Vec<(f64, f64)> = failing
        .iter()
        .map(|v| (v.at.angle_from_axis_deg, v.at.azimuth_deg))
        .collect();
    failing_dirs.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    failing_dirs.dedup();
    Ok(VisibilityReport {
        params: params.clone(),
        camera: *camera,
        views: all.len(),
        claim_holds: failing.is_empty(),
        min_visible_markers: by_markers.visible_markers,
        min_visible_markers_at: by_markers.at,
        min_distinct_planes: by_planes.distinct_planes,
        min_distinct_planes_at: by_planes.at,
        failing_views: failing.len(),
        failing_directions: failing_dirs.len(),
        failing: failing
            .iter()
            .take(params.max_listed)
            .map(|v| (*v).clone())
            .collect(),
        per_distance,
    })
}

impl fmt::Display for ViewPoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "θ = {}° from the axis, azimuth {}°, {} mm",
            self.angle_from_axis_deg, self.azimuth_deg, self.distance_mm
        )
    }
}

impl fmt::Display for VisibilityReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = &self.params;
        writeln!(
            f,
            "visibility of the camera target: {} views (step {}°, distances {:?} mm)",
            self.views, p.step_deg, p.distances_mm
        )?;
        writeln!(
            f,
            "detectable = viewing angle ≤ {}°, ≥ {} px per cell ({} cells), inside the {}×{} image (fx {}), not hidden by the body",
            p.max_view_angle_deg,
            p.min_cell_px,
            p.cells_across,
            self.camera.width(),
            self.camera.height(),
            self.camera.fx()
        )?;
        writeln!(
            f,
            "min visible markers:  {} at {}",
            self.min_visible_markers, self.min_visible_markers_at
        )?;
        writeln!(
            f,
            "min distinct planes:  {} at {}",
            self.min_distinct_planes, self.min_distinct_planes_at
        )?;
        for d in &self.per_distance {
            write!(
                f,
                "  {} mm: min markers {}, min planes {}, failing directions {}",
                d.distance_mm, d.min_visible_markers, d.min_distinct_planes, d.failing_views
            )?;
            if let (Some(lo), Some(hi)) = (d.min_failing_angle_deg, d.max_failing_angle_deg) {
                write!(f, " (θ from {lo}° to {hi}°)")?;
            }
            writeln!(f)?;
        }
        if self.claim_holds {
            writeln!(
                f,
                "claim holds: every view shows markers on ≥ 2 non-parallel planes"
            )
        } else {
            writeln!(
                f,
                "claim FAILS in {} views ({} directions) with < 2 non-parallel planes; first ones:",
                self.failing_views, self.failing_directions
            )?;
            for v in self.failing.iter().take(10) {
                writeln!(
                    f,
                    "  {}: {} markers {:?}, {} plane(s)",
                    v.at, v.visible_markers, v.visible_ids, v.distinct_planes
                )?;
            }
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::target::{Face, TargetBuilder};
    use approx::assert_relative_eq;

    #[test]
    fn camera_looks_at_the_centre_with_the_axis_up() {
        let cam = Camera::telephoto_640x480();
        for (t, p) in [(0.0, 0.0), (0.7, 2.0), (std::f64::consts::FRAC_PI_2, 4.0)] {
            let pose = camera_looking_at_centre(t, p, 2000.0);
            let uv = cam.project(&pose, &Vector3::zeros()).unwrap();
            assert_relative_eq!(uv, Vector2::new(319.5, 239.5), epsilon = 1e-9);
            assert_relative_eq!(pose.rotation.matrix().determinant(), 1.0, epsilon = 1e-12);
            assert_relative_eq!(
                pose.inverse().translation,
                view_direction(t, p) * 2000.0,
                epsilon = 1e-9
            );
        }
        // On the rim the axis points up (smaller v) in the image.
        let pose = camera_looking_at_centre(std::f64::consts::FRAC_PI_2, 0.0, 1000.0);
        assert!(
            cam.project(&pose, &Vector3::new(0.0, 0.0, 100.0))
                .unwrap()
                .y
                < 239.5
        );
    }

    #[test]
    fn segment_box_test() {
        let h = Vector3::new(1.0, 1.0, 1.0);
        assert!(segment_hits_box(
            &Vector3::new(-2.0, 0.0, 0.0),
            &Vector3::new(2.0, 0.0, 0.0),
            &h
        ));
        assert!(!segment_hits_box(
            &Vector3::new(-2.0, 1.5, 0.0),
            &Vector3::new(2.0, 1.5, 0.0),
            &h
        ));
        // Stops short of the box.
        assert!(!segment_hits_box(
            &Vector3::new(-3.0, 0.0, 0.0),
            &Vector3::new(-1.5, 0.0, 0.0),
            &h
        ));
        // Leaving the surface outwards, or grazing along it, does not count.
        assert!(!segment_hits_box(
            &Vector3::new(1.0, 0.0, 0.0),
            &Vector3::new(5.0, 3.0, 0.0),
            &h
        ));
        assert!(!segment_hits_box(
            &Vector3::new(0.0, 0.0, 1.0),
            &Vector3::new(5.0, 0.0, 1.0),
            &h
        ));
        // Starting on the surface and going through the body does.
        assert!(segment_hits_box(
            &Vector3::new(0.0, 0.0, 1.0),
            &Vector3::new(5.0, 0.0, -1.0),
            &h
        ));
    }

    #[test]
    fn distinct_planes_counts_lines_not_directions() {
        let n = [
            Vector3::z(),
            -Vector3::z(),
            Vector3::x(),
            Vector3::new(0.01, 0.0, 1.0).normalize(),
        ];
        assert_eq!(distinct_planes(&n, 5f64.to_radians()), 2);
        assert_eq!(distinct_planes(&n[..2], 5f64.to_radians()), 1);
    }

    #[test]
    fn sweep_includes_axis_and_rim() {
        let d = sweep_directions(5.0);
        assert_eq!(d.len(), 1 + 18 * 72);
        assert_eq!(d[0], (0.0, 0.0));
        assert!(d.contains(&(90.0, 355.0)));
        // A step that does not divide 90 still ends on the rim.
        assert!(sweep_directions(7.0).iter().any(|&(t, _)| t == 90.0));
    }

    #[test]
    fn face_on_marker_resolution_follows_focal_length() {
        // 30 mm at 3 m with fx = 1500: 15 px, 2.5 px per cell: detectable face-on.
        let t = Target::paper();
        let cam = Camera::telephoto_640x480();
        let v = evaluate_view(
            &t,
            &cam,
            &VisibilityParams::default(),
            ViewPoint {
                angle_from_axis_deg: 0.0,
                azimuth_deg: 0.0,
                distance_mm: 3000.0,
            },
        );
        assert_eq!(v.visible_ids, vec![0, 1, 2, 3]);
        assert_eq!(v.distinct_planes, 1);
    }

    #[test]
    fn planar_single_face_design_fails_the_two_plane_criterion() {
        let t = TargetBuilder {
            faces: vec![Face::PosZ],
            tilted_per_face: 0,
            ..Default::default()
        }
        .build()
        .unwrap();
        let r = analyse(
            &t,
            &Camera::telephoto_640x480(),
            &VisibilityParams::default(),
        )
        .unwrap();
        assert!(!r.claim_holds);
        assert_eq!(r.min_distinct_planes, 0);
        assert_eq!(r.failing_views, r.views);
    }

    #[test]
    fn bad_parameters_are_rejected() {
        let t = Target::paper();
        let cam = Camera::telephoto_640x480();
        for p in [
            VisibilityParams {
                step_deg: 0.0,
                ..Default::default()
            },
            VisibilityParams {
                step_deg: f64::NAN,
                ..Default::default()
            },
            VisibilityParams {
                distances_mm: vec![],
                ..Default::default()
            },
            VisibilityParams {
                distances_mm: vec![1000.0, -1.0],
                ..Default::default()
            },
            VisibilityParams {
                max_view_angle_deg: 90.0,
                ..Default::default()
            },
            VisibilityParams {
                cells_across: 0,
                ..Default::default()
            },
        ] {
            assert!(
                matches!(analyse(&t, &cam, &p), Err(VisionError::InvalidInput(_))),
                "{p:?}"
            );
        }
    }
}

#[cfg(test)]
mod paper_figures {
    //! The figures of the paper's target with the default detection model and camera. They pin
    //! the design: a change of layout or model that moves them must be noticed.
    use super::*;

    fn at(t: f64, p: f64, d: f64) -> ViewPoint {
        ViewPoint {
            angle_from_axis_deg: t,
            azimuth_deg: p,
            distance_mm: d,
        }
    }

    #[test]
    fn paper_target_report() {
        let r = analyse(
            &Target::paper(),
            &Camera::telephoto_640x480(),
            &VisibilityParams::default(),
        )
        .unwrap();
        assert_eq!(r.views, 3 * (1 + 18 * 72));
        assert_eq!(r.min_visible_markers, 2);
        assert_eq!(r.min_visible_markers_at, at(40.0, 0.0, 3000.0));
        assert_eq!(r.min_distinct_planes, 1);
        assert_eq!(r.min_distinct_planes_at, at(0.0, 0.0, 2000.0));
        // The claim fails exactly when a face is seen head-on from 2 m or more: its 60° facets are
        // then foreshortened to 30·cos 60° mm, 1.9 px per cell at 2 m, below the 2 px needed.
        assert!(!r.claim_holds);
        assert_eq!(r.failing_views, 10);
        assert_eq!(r.failing_directions, 5);
        let dirs: Vec<(f64, f64)> = r.failing[..5]
            .iter()
            .map(|v| (v.at.angle_from_axis_deg, v.at.azimuth_deg))
            .collect();
        assert_eq!(
            dirs,
            [
                (0.0, 0.0),
                (90.0, 0.0),
                (90.0, 90.0),
                (90.0, 180.0),
                (90.0, 270.0)
            ]
        );
        assert!(
            r.failing
                .iter()
                .all(|v| v.visible_markers == 4 && v.distinct_planes == 1)
        );
        let d: Vec<_> = r
            .per_distance
            .iter()
            .map(|d| {
                (
                    d.min_visible_markers,
                    d.min_distinct_planes,
                    d.failing_views,
                )
            })
            .collect();
        assert_eq!(d, [(7, 4, 0), (4, 1, 5), (2, 1, 5)]);
        // At 1 m the claim holds everywhere, rim included.
        let v: serde_json::Value = serde_json::to_value(&r).unwrap();
        assert_eq!(v["min_visible_markers"], 2);
        assert_eq!(v["min_distinct_planes_at"]["distance_mm"], 2000.0);
        assert_eq!(v["params"]["step_deg"], 5.0);
    }

    #[test]
    fn off_the_face_normals_two_planes_are_seen_at_3_m() {
        // 5° away from a face normal the facets already resolve: the failures are isolated.
        let t = Target::paper();
        let cam = Camera::telephoto_640x480();
        let p = VisibilityParams::default();
        for (th, az) in [(5.0, 0.0), (85.0, 0.0), (90.0, 5.0), (90.0, 45.0)] {
            let v = evaluate_view(&t, &cam, &p, at(th, az, 3000.0));
            assert!(v.distinct_planes >= 2, "{v:?}");
        }
    }
}
