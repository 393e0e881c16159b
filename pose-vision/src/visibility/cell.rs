//! One view and one cell of the table: what a camera sees from one direction, and the worst of
//! it over every direction at one distance.

use std::collections::BTreeMap;

use serde::Serialize;

use super::geometry::distinct_planes;
use super::measured::MeasuredCell;
use super::params::VisibilityParams;
use super::viewpoint::{Direction, ViewPoint};
use crate::camera::Camera;
use crate::detectability::{Gate, judge_markers};
use crate::target::Target;

/// Markers counted by the gate that rejected them.
pub type GateCounts = BTreeMap<Gate, usize>;

/// What one camera position sees.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ViewResult {
    /// The camera position.
    pub at: ViewPoint,
    /// Number of detected markers.
    pub visible_markers: usize,
    /// Number of distinct non-parallel planes among them.
    pub distinct_planes: usize,
    /// Ids of the detected markers.
    pub visible_ids: Vec<u32>,
    /// Markers that face the camera within the viewing angle and are in its line of sight, yet
    /// an image gate (perimeter, corner distance, border, cell size) rejects: by gate.
    pub missed_by: GateCounts,
}

impl ViewResult {
    /// Whether this view shows markers on two distinct non-parallel planes.
    pub fn holds(&self) -> bool {
        self.distinct_planes >= 2
    }
}

/// Evaluates one camera position looking at the target centre.
pub fn evaluate_view(
    target: &Target,
    camera: &Camera,
    params: &VisibilityParams,
    at: ViewPoint,
) -> ViewResult {
    let verdicts = judge_markers(target, camera, &at.pose(), &params.rule);
    let markers = target.markers();
    let mut visible_ids = Vec::new();
    let mut normals = Vec::new();
    let mut missed_by = GateCounts::new();
    for (marker, verdict) in markers.iter().zip(&verdicts) {
        match verdict {
            Ok(_) => {
                visible_ids.push(marker.id);
                normals.push(&marker.normal);
            }
            // Turned away or hidden is the geometry of the view, not a limit of the image.
            Err(Gate::ViewAngle | Gate::Hidden) => {}
            Err(gate) => *missed_by.entry(*gate).or_default() += 1,
        }
    }
    ViewResult {
        at,
        visible_markers: visible_ids.len(),
        distinct_planes: distinct_planes(normals, params.plane_tol_deg.to_radians()),
        visible_ids,
        missed_by,
    }
}

/// One cell of the table: one camera at one distance, over every direction of the sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cell {
    /// Camera distance from the target centre, mm.
    pub distance_mm: f64,
    /// Directions evaluated.
    pub directions: usize,
    /// Whether every direction shows markers on two distinct non-parallel planes.
    pub claim_holds: bool,
    /// Fewest detected markers over the directions.
    pub min_visible_markers: usize,
    /// Where that minimum first occurs (sweep order: θ, then φ, ascending).
    pub min_visible_markers_at: ViewPoint,
    /// Most detected markers over the directions (0: nothing is detected from anywhere).
    pub max_visible_markers: usize,
    /// Fewest distinct non-parallel planes over the directions.
    pub min_distinct_planes: usize,
    /// Where that minimum first occurs.
    pub min_distinct_planes_at: ViewPoint,
    /// Directions with fewer than two distinct planes.
    pub failing_directions: usize,
    /// The share of the hemisphere those directions stand for (0–1), by their solid angles.
    pub failing_fraction: f64,
    /// Smallest and largest angle from the axis (degrees) of a failing direction, if any.
    pub failing_angle_range_deg: Option<(f64, f64)>,
    /// Over the failing directions, the markers an image gate missed, by gate: why it fails.
    pub missed_in_failing: GateCounts,
    /// The worst directions — fewest planes, then fewest markers, the first in sweep order
    /// among equals — at most [`VisibilityParams::worst_listed`] of them.
    pub worst: Vec<ViewResult>,
    /// The same directions rendered and run through the detector
    /// ([`analyse_measured`](super::analyse_measured)); `None` (and absent from the JSON) for
    /// the rule alone.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub measured: Option<MeasuredCell>,
}

impl Cell {
    /// Sweeps `directions` (in sweep order) at `distance_mm`; `None` when there are none.
    pub fn sweep(
        target: &Target,
        camera: &Camera,
        params: &VisibilityParams,
        directions: &[Direction],
        distance_mm: f64,
    ) -> Option<Self> {
        let mut views = directions.iter().map(|dir| {
            (
                evaluate_view(target, camera, params, dir.at(distance_mm)),
                dir.solid_angle_sr,
            )
        });
        let (first, weight) = views.next()?;
        let mut cell = Self {
            distance_mm,
            directions: 0,
            claim_holds: true,
            min_visible_markers: first.visible_markers,
            min_visible_markers_at: first.at,
            max_visible_markers: first.visible_markers,
            min_distinct_planes: first.distinct_planes,
            min_distinct_planes_at: first.at,
            failing_directions: 0,
            failing_fraction: 0.0,
            failing_angle_range_deg: None,
            missed_in_failing: GateCounts::new(),
            worst: Vec::with_capacity(params.worst_listed + 1),
            measured: None,
        };
        for (view, weight) in std::iter::once((first, weight)).chain(views) {
            cell.add(view, weight, params.worst_listed);
        }
        Some(cell)
    }

    /// Folds one more view (in sweep order), standing for `solid_angle_sr` of the hemisphere,
    /// into the cell.
    fn add(&mut self, view: ViewResult, solid_angle_sr: f64, worst_listed: usize) {
        self.directions += 1;
        if view.visible_markers < self.min_visible_markers {
            self.min_visible_markers = view.visible_markers;
            self.min_visible_markers_at = view.at;
        }
        self.max_visible_markers = self.max_visible_markers.max(view.visible_markers);
        if view.distinct_planes < self.min_distinct_planes {
            self.min_distinct_planes = view.distinct_planes;
            self.min_distinct_planes_at = view.at;
        }
        if !view.holds() {
            self.claim_holds = false;
            self.failing_directions += 1;
            self.failing_fraction += solid_angle_sr / std::f64::consts::TAU;
            let t = view.at.angle_from_axis_deg;
            self.failing_angle_range_deg = Some(match self.failing_angle_range_deg {
                Some((lo, hi)) => (lo.min(t), hi.max(t)),
                None => (t, t),
            });
            for (gate, n) in &view.missed_by {
                *self.missed_in_failing.entry(*gate).or_default() += n;
            }
        }
        // Worst first; a later view goes after the equally bad ones already listed.
        let key = |v: &ViewResult| (v.distinct_planes, v.visible_markers);
        let at = self.worst.partition_point(|w| key(w) <= key(&view));
        if at < worst_listed {
            self.worst.insert(at, view);
            self.worst.truncate(worst_listed);
        }
    }

    /// The image gate that missed the most markers in the failing directions (the earlier gate
    /// on a tie); `None` when the claim holds or no image gate missed anything there.
    pub fn main_failing_gate(&self) -> Option<Gate> {
        let most = self.missed_in_failing.values().copied().max()?;
        self.missed_in_failing
            .iter()
            .find(|&(_, &n)| n == most)
            .map(|(gate, _)| *gate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::target::{Face, TargetBuilder};
    use crate::visibility::viewpoint::sweep_directions;

    fn at(t: f64, p: f64, d: f64) -> ViewPoint {
        ViewPoint {
            angle_from_axis_deg: t,
            azimuth_deg: p,
            distance_mm: d,
        }
    }

    fn camera(f: f64) -> Camera {
        Camera::ideal(f, 640, 480).unwrap()
    }

    /// The paper's target seen along its axis by a 640×480 camera of focal length `f`.
    fn head_on(f: f64, d: f64) -> ViewResult {
        let params = VisibilityParams::default();
        evaluate_view(&Target::paper(), &camera(f), &params, at(0.0, 0.0, d))
    }

    #[test]
    fn head_on_at_3_m_with_a_long_lens_shows_the_face_and_its_facets() {
        // fx = 1500: the top face's planar markers span 30·1500/2875 = 15.7 px (2.6 px per
        // cell), its 60° facets half that along their tilt, 1.3 px per cell: all 8 detected,
        // on 5 planes.
        let v = head_on(1500.0, 3000.0);
        assert_eq!(v.visible_ids, (0..8).collect::<Vec<u32>>());
        assert_eq!(v.distinct_planes, 5);
        assert!(v.missed_by.is_empty(), "{:?}", v.missed_by);
    }

    #[test]
    fn head_on_at_2_m_with_the_scenario_lens_loses_the_facets_to_the_cell_gate() {
        // fx = 440: planar markers 30·440/1875 = 7.0 px (1.17 px per cell) pass; the facets,
        // foreshortened by cos 60° along their tilt, are 3.5 px, 0.59 px per cell: one plane.
        let v = head_on(440.0, 2000.0);
        assert_eq!(v.visible_ids, vec![0, 1, 2, 3]);
        assert_eq!(v.distinct_planes, 1);
        assert!(!v.holds());
        assert_eq!(v.missed_by.get(&Gate::CellSize), Some(&4));
    }

    #[test]
    fn a_cell_keeps_the_minima_the_failures_and_the_worst_views() {
        let target = Target::paper();
        let params = VisibilityParams::default();
        let dirs = sweep_directions(params.step_deg);
        // At 3 m with fx = 440 every marker is under the perimeter gate: 30·440/3000 = 4.4 px
        // a side at most (4.8 px needed), so nothing is seen from anywhere.
        let cell = Cell::sweep(&target, &camera(440.0), &params, &dirs, 3000.0).unwrap();
        assert_eq!(cell.directions, dirs.len());
        assert_eq!(cell.max_visible_markers, 0);
        assert_eq!(cell.failing_directions, dirs.len());
        assert!((cell.failing_fraction - 1.0).abs() < 1e-12);
        assert_eq!(cell.failing_angle_range_deg, Some((0.0, 90.0)));
        assert_eq!(cell.main_failing_gate(), Some(Gate::Perimeter));
        assert_eq!(
            cell.missed_in_failing.keys().collect::<Vec<_>>(),
            [&Gate::Perimeter]
        );
        assert_eq!(cell.worst.len(), params.worst_listed);
        assert_eq!(cell.worst[0].at, at(0.0, 0.0, 3000.0));
        assert_eq!(cell.min_distinct_planes_at, at(0.0, 0.0, 3000.0));
        assert!(Cell::sweep(&target, &camera(440.0), &params, &[], 3000.0).is_none());
    }

    #[test]
    fn worst_views_are_ordered_and_a_one_plane_design_fails_everywhere() {
        let one_face = TargetBuilder {
            faces: vec![Face::PosZ],
            tilted_per_face: 0,
            ..Default::default()
        }
        .build()
        .unwrap();
        let params = VisibilityParams::default();
        let dirs = sweep_directions(params.step_deg);
        let cell = Cell::sweep(&one_face, &camera(1500.0), &params, &dirs, 1000.0).unwrap();
        assert!(!cell.claim_holds);
        assert_eq!(cell.failing_directions, dirs.len());
        assert_eq!(cell.min_distinct_planes, 0);
        let keys: Vec<_> = cell
            .worst
            .iter()
            .map(|v| (v.distinct_planes, v.visible_markers))
            .collect();
        assert!(keys.windows(2).all(|w| w[0] <= w[1]), "{keys:?}");
        // The face is 125 mm above the centre, so from θ = 75° at 1 m its nearest marker
        // (centre 35 mm towards the camera) is seen at atan((1000·sin 75° − 35) /
        // (1000·cos 75° − 125)) = 81.8°, beyond the 80° gate: the first view with nothing.
        assert_eq!(keys[0], (0, 0));
        assert_eq!(cell.worst[0].at, at(75.0, 0.0, 1000.0));
        assert!(cell.worst[0].missed_by.is_empty());
    }
}
