//! The sweep measured: every view the rule judges is also rendered ([`crate::render`]) and run
//! through the detector ([`crate::detect`]), and the markers and distinct planes it finds are
//! set beside the rule's counts, cell by cell, with where the two disagree.

use std::collections::BTreeSet;

use rayon::prelude::*;
use serde::Serialize;

use super::cell::evaluate_view;
use super::geometry::distinct_planes;
use super::params::VisibilityParams;
use super::report::{VisibilityReport, analyse};
use super::viewpoint::{ViewPoint, sweep_directions};
use crate::aruco::DICT_4X4_100;
use crate::camera::Camera;
use crate::detect::{Detector, DetectorParams};
use crate::error::Result;
use crate::render::{RenderParams, render};
use crate::target::Target;

/// Views rendered and detected by one worker in a row (one detector's buffers reused).
const VIEWS_PER_TASK: usize = 8;

/// How the views are rendered and detected.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasureParams {
    /// The renderer's settings (DICT_4X4_100 markers); [`MeasureParams::default`]: the clean
    /// image at 2 × 2 supersampling.
    pub render: RenderParams,
    /// The detector's settings.
    pub detector: DetectorParams,
}

impl Default for MeasureParams {
    /// The renderer's clean image (no blur, noise or clutter) at 2 × 2 rays a pixel, a quarter
    /// of its default 4 × 4, for speed; the detector's OpenCV defaults.
    fn default() -> Self {
        Self {
            render: RenderParams {
                supersampling: 2,
                ..RenderParams::default()
            },
            detector: DetectorParams::default(),
        }
    }
}

/// What the detector found in one rendered view.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeasuredView {
    /// The camera position.
    pub at: ViewPoint,
    /// Markers of the target detected (distinct ids).
    pub detected_markers: usize,
    /// Distinct non-parallel planes among them.
    pub distinct_planes: usize,
    /// Detections whose id is not one of the target's (misreadings).
    pub foreign_detections: usize,
    /// Markers the rule counts as detected in this view.
    pub rule_markers: usize,
    /// Distinct planes among the rule's markers.
    pub rule_planes: usize,
}

impl MeasuredView {
    /// Whether the detector found markers on two distinct non-parallel planes.
    pub fn holds(&self) -> bool {
        self.distinct_planes >= 2
    }

    /// Whether the rule says the view shows two distinct non-parallel planes.
    pub fn rule_holds(&self) -> bool {
        self.rule_planes >= 2
    }
}

/// How the rule and the detector compare over a set of views.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct Agreement {
    /// Views compared.
    pub views: usize,
    /// Views where both say the same about "≥ 2 distinct planes".
    pub agree: usize,
    /// Views where the rule says ≥ 2 planes and the detector finds fewer.
    pub rule_only: usize,
    /// Views where the detector finds ≥ 2 planes and the rule does not.
    pub measured_only: usize,
    /// Views where the detector finds fewer markers than the rule counts.
    pub fewer_markers: usize,
    /// Views where it finds more.
    pub more_markers: usize,
    /// Detections of ids that are not the target's, over the views.
    pub foreign_detections: usize,
}

impl Agreement {
    /// Counts one more view.
    fn add(&mut self, view: &MeasuredView) {
        self.views += 1;
        match (view.rule_holds(), view.holds()) {
            (true, false) => self.rule_only += 1,
            (false, true) => self.measured_only += 1,
            _ => self.agree += 1,
        }
        self.fewer_markers += usize::from(view.detected_markers < view.rule_markers);
        self.more_markers += usize::from(view.detected_markers > view.rule_markers);
        self.foreign_detections += view.foreign_detections;
    }

    /// Adds another set's counts.
    fn merge(&mut self, other: &Self) {
        self.views += other.views;
        self.agree += other.agree;
        self.rule_only += other.rule_only;
        self.measured_only += other.measured_only;
        self.fewer_markers += other.fewer_markers;
        self.more_markers += other.more_markers;
        self.foreign_detections += other.foreign_detections;
    }
}

/// One cell of the table, measured: the cell's directions rendered and detected.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeasuredCell {
    /// Whether the detector finds markers on two distinct planes from every direction.
    pub claim_holds: bool,
    /// Fewest markers detected over the directions.
    pub min_detected_markers: usize,
    /// Most markers detected over the directions.
    pub max_detected_markers: usize,
    /// Markers detected per view, on average over the directions (not weighted by solid
    /// angle).
    pub mean_detected_markers: f64,
    /// Markers the rule counts per view, on the same average.
    pub mean_rule_markers: f64,
    /// Fewest distinct planes detected over the directions.
    pub min_distinct_planes: usize,
    /// Directions where the detector finds fewer than two distinct planes.
    pub failing_directions: usize,
    /// The share of the hemisphere those directions stand for (0–1), by their solid angles.
    pub failing_fraction: f64,
    /// The rule against the detector over the directions.
    pub agreement: Agreement,
    /// The first directions (sweep order) where they disagree on "≥ 2 planes", at most
    /// [`VisibilityParams::worst_listed`] of them.
    pub disagreements: Vec<MeasuredView>,
}

impl MeasuredCell {
    /// Folds views, each with the solid angle its direction stands for, in sweep order;
    /// `None` when there are none.
    fn from_views(views: &[(MeasuredView, f64)], listed: usize) -> Option<Self> {
        let n = views.len();
        let mut agreement = Agreement::default();
        let mut failing_fraction = 0.0;
        for (view, weight) in views {
            agreement.add(view);
            if !view.holds() {
                failing_fraction += weight / std::f64::consts::TAU;
            }
        }
        let detected = views.iter().map(|(v, _)| v.detected_markers);
        let mean = |total: usize| total as f64 / n as f64;
        Some(Self {
            claim_holds: views.iter().all(|(v, _)| v.holds()),
            min_detected_markers: detected.clone().min()?,
            max_detected_markers: detected.clone().max()?,
            mean_detected_markers: mean(detected.sum()),
            mean_rule_markers: mean(views.iter().map(|(v, _)| v.rule_markers).sum()),
            min_distinct_planes: views.iter().map(|(v, _)| v.distinct_planes).min()?,
            failing_directions: views.iter().filter(|(v, _)| !v.holds()).count(),
            failing_fraction,
            agreement,
            disagreements: views
                .iter()
                .filter(|(v, _)| v.holds() != v.rule_holds())
                .take(listed)
                .map(|(v, _)| v.clone())
                .collect(),
        })
    }
}

/// The measurement over the whole sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeasuredSummary {
    /// Rays per pixel along each axis of the renderings.
    pub supersampling: usize,
    /// The detector's settings.
    pub detector: DetectorParams,
    /// Whether the detector finds two distinct planes in every view of every camera.
    pub claim_holds: bool,
    /// Cells (camera × distance) compared.
    pub cells: usize,
    /// Cells where the rule's verdict on the claim and the detector's are the same.
    pub cells_agreeing: usize,
    /// The rule against the detector over every view.
    pub agreement: Agreement,
}

/// The rule-based sweep of [`analyse`], each of its views also rendered and detected: every
/// cell gains [`Cell::measured`](super::Cell::measured) and the report
/// [`VisibilityReport::measured`]. Views are rendered in parallel (rayon), each worker with its
/// own detector; the result does not depend on the number of threads.
///
/// # Errors
/// Those of [`analyse`]; [`VisionError::InvalidParameter`](crate::VisionError) for renderer or
/// detector settings out of range ([`RenderParams::check`], [`DetectorParams::validate`]) or a
/// camera too large to render.
pub fn analyse_measured(
    target: &Target,
    cameras: &[Camera],
    params: &VisibilityParams,
    measure: &MeasureParams,
) -> Result<VisibilityReport> {
    measure.render.check()?;
    measure.detector.validate()?;
    let mut report = analyse(target, cameras, params)?;
    let directions = &sweep_directions(params.step_deg);
    let jobs: Vec<(&Camera, ViewPoint, f64)> = cameras
        .iter()
        .flat_map(|camera| {
            params.distances_mm.iter().flat_map(move |&d| {
                directions
                    .iter()
                    .map(move |dir| (camera, dir.at(d), dir.solid_angle_sr))
            })
        })
        .collect();
    let views: Vec<Vec<(MeasuredView, f64)>> = jobs
        .par_chunks(VIEWS_PER_TASK)
        .map(|chunk| {
            let mut detector = Detector::new(&DICT_4X4_100, measure.detector.clone())?;
            chunk
                .iter()
                .map(|&(camera, at, weight)| {
                    let view = measure_view(target, camera, params, measure, &mut detector, at)?;
                    Ok((view, weight))
                })
                .collect()
        })
        .collect::<Result<_>>()?;
    let mut views = views.into_iter().flatten();
    let mut summary = MeasuredSummary {
        supersampling: measure.render.supersampling,
        detector: measure.detector.clone(),
        claim_holds: true,
        cells: 0,
        cells_agreeing: 0,
        agreement: Agreement::default(),
    };
    for cell in report.cameras.iter_mut().flat_map(|c| c.cells.iter_mut()) {
        let cell_views: Vec<(MeasuredView, f64)> = views.by_ref().take(cell.directions).collect();
        let Some(measured) = MeasuredCell::from_views(&cell_views, params.worst_listed) else {
            continue;
        };
        summary.cells += 1;
        summary.cells_agreeing += usize::from(measured.claim_holds == cell.claim_holds);
        summary.claim_holds &= measured.claim_holds;
        summary.agreement.merge(&measured.agreement);
        cell.measured = Some(measured);
    }
    report.measured = Some(summary);
    Ok(report)
}

/// Renders the view from `at`, detects, and counts the target's markers and planes found,
/// beside the rule's.
fn measure_view(
    target: &Target,
    camera: &Camera,
    params: &VisibilityParams,
    measure: &MeasureParams,
    detector: &mut Detector,
    at: ViewPoint,
) -> Result<MeasuredView> {
    let tol = params.plane_tol_deg.to_radians();
    let rule = evaluate_view(target, camera, params, at);
    let image = render(target, &DICT_4X4_100, camera, &at.pose(), &measure.render)?.image;
    let found = detector.detect(&image);
    let ids: BTreeSet<u32> = found.iter().map(|m| m.id).collect();
    let ours: Vec<_> = ids.iter().filter_map(|&id| target.marker(id)).collect();
    Ok(MeasuredView {
        at,
        detected_markers: ours.len(),
        distinct_planes: distinct_planes(ours.iter().map(|m| &m.normal), tol),
        foreign_detections: found
            .iter()
            .filter(|m| target.marker(m.id).is_none())
            .count(),
        rule_markers: rule.visible_markers,
        rule_planes: rule.distinct_planes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera(f: f64) -> Camera {
        Camera::ideal(f, 640, 480).unwrap()
    }

    #[test]
    fn with_large_markers_the_detector_agrees_with_the_rule() {
        // fx = 1500 at 1 m: a 30 mm marker spans 45 px head on, 7.5 px a cell.
        let params = VisibilityParams {
            step_deg: 45.0,
            distances_mm: vec![1000.0],
            ..VisibilityParams::default()
        };
        let report = analyse_measured(
            &Target::paper(),
            &[camera(1500.0)],
            &params,
            &MeasureParams::default(),
        )
        .unwrap();
        let cell = &report.cameras[0].cells[0];
        let m = cell.measured.as_ref().unwrap();
        // θ 0°, then 45° and 90° at φ 0°, 45°, …, 315°.
        assert_eq!(m.agreement.views, 17);
        assert!(m.agreement.agree >= 15, "{:?}", m.agreement);
        assert_eq!(m.agreement.foreign_detections, 0);
        assert!(m.min_detected_markers > 0, "{m:?}");
        assert!(m.mean_detected_markers > 0.7 * m.mean_rule_markers, "{m:?}");
        let s = report.measured.as_ref().unwrap();
        assert_eq!(s.agreement, m.agreement);
        assert_eq!(s.supersampling, 2);
        assert_eq!(s.cells, 1);
    }

    #[test]
    fn the_detector_reads_side_views_the_rule_gives_up_on() {
        // fx = 400 at 1 m head on to a face: its 60° facets span 30·cos 60°·400/1000 = 6.0 px
        // along their tilt, one pixel a cell. The rule's gate gives them up, and so does the
        // detector, which (as OpenCV's `validBitIdThreshold`) takes a cell half white for
        // neither colour: both count the 4 planar markers, one plane. Seen from the side
        // (90° from the axis) the rule still counts one face's markers, one plane; the
        // detector reads markers of two or more planes from each of the four sides.
        let params = VisibilityParams {
            step_deg: 90.0,
            distances_mm: vec![1000.0],
            ..VisibilityParams::default()
        };
        let run = || {
            analyse_measured(
                &Target::paper(),
                &[camera(400.0)],
                &params,
                &MeasureParams::default(),
            )
            .unwrap()
        };
        let report = run();
        let cell = &report.cameras[0].cells[0];
        let m = cell.measured.as_ref().unwrap();
        assert!(!cell.claim_holds);
        // Head on, one plane for both: the claim fails either way.
        assert!(!m.claim_holds);
        assert_eq!(m.min_distinct_planes, 1);
        assert_eq!(m.agreement.views, 1 + 4);
        assert_eq!((m.agreement.agree, m.agreement.measured_only), (1, 4));
        assert_eq!(m.disagreements.len(), 4);
        for d in &m.disagreements {
            assert_eq!(d.at.angle_from_axis_deg, 90.0);
            assert_eq!((d.rule_markers, d.rule_planes), (4, 1));
            assert!(d.distinct_planes >= 2, "{d:?}");
        }
        assert_eq!(report.measured.as_ref().unwrap().cells_agreeing, 1);
        // The same report, bit for bit, however the views were shared out.
        assert_eq!(run(), report);
        let bad = MeasureParams {
            render: RenderParams {
                supersampling: 0,
                ..RenderParams::default()
            },
            ..MeasureParams::default()
        };
        assert!(analyse_measured(&Target::paper(), &[camera(400.0)], &params, &bad).is_err());
    }
}
