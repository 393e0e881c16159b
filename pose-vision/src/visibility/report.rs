//! The sweep over cameras and distances, and its report: one [`Cell`] per camera and distance,
//! and the minima over everything swept.

use serde::Serialize;

use super::cell::Cell;
use super::measured::MeasuredSummary;
use super::params::VisibilityParams;
use super::viewpoint::{ViewPoint, sweep_directions};
use crate::camera::Camera;
use crate::error::{Result, VisionError};
use crate::target::Target;

/// One camera's column of the table: a cell per distance, in the order of
/// [`VisibilityParams::distances_mm`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CameraColumn {
    /// The camera.
    pub camera: Camera,
    /// Whether the claim holds at every distance with this camera.
    pub claim_holds: bool,
    /// One cell per distance.
    pub cells: Vec<Cell>,
}

/// A view of the sweep, with the camera it was seen by (named by its focal length).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SweptView {
    /// The camera's fx, pixels.
    pub fx_px: f64,
    /// Where the camera was.
    #[serde(flatten)]
    pub at: ViewPoint,
}

/// The result of the sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VisibilityReport {
    /// Parameters used.
    pub params: VisibilityParams,
    /// Side of the target's smallest marker, mm (the closed forms of the text use it).
    pub marker_side_mm: f64,
    /// Largest tilt of a marker on a facet against its face, degrees (`None` without facets).
    pub facet_tilt_deg: Option<f64>,
    /// Directions per cell.
    pub directions: usize,
    /// Camera positions evaluated: directions × distances × cameras.
    pub views: usize,
    /// Whether every view of every camera shows markers on two distinct non-parallel planes.
    pub claim_holds: bool,
    /// Fewest detected markers over everything swept.
    pub min_visible_markers: usize,
    /// Where that minimum first occurs (cameras in the order given, then distances, θ, φ).
    pub min_visible_markers_at: SweptView,
    /// Fewest distinct non-parallel planes over everything swept.
    pub min_distinct_planes: usize,
    /// Where that minimum first occurs.
    pub min_distinct_planes_at: SweptView,
    /// One column per camera, in the order given.
    pub cameras: Vec<CameraColumn>,
    /// The views rendered and detected ([`analyse_measured`](super::analyse_measured)); `None`
    /// (and absent from the JSON) for the rule alone.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub measured: Option<MeasuredSummary>,
}

/// Sweeps the hemisphere around the target's axis with every camera at every distance.
///
/// # Errors
/// [`VisionError::InvalidParameter`] for invalid parameters (see
/// [`VisibilityParams::validate`]) or no camera (`cameras`).
pub fn analyse(
    target: &Target,
    cameras: &[Camera],
    params: &VisibilityParams,
) -> Result<VisibilityReport> {
    params.validate(target)?;
    let no_views = || VisionError::invalid("cameras", "[]", "give at least one camera");
    let directions = sweep_directions(params.step_deg);
    let columns: Vec<CameraColumn> = cameras
        .iter()
        .map(|camera| {
            let cells: Vec<Cell> = params
                .distances_mm
                .iter()
                .filter_map(|&d| Cell::sweep(target, camera, params, &directions, d))
                .collect();
            CameraColumn {
                camera: *camera,
                claim_holds: cells.iter().all(|c| c.claim_holds),
                cells,
            }
        })
        .collect();
    let swept = || {
        columns
            .iter()
            .flat_map(|col| col.cells.iter().map(move |cell| (col.camera.fx(), cell)))
    };
    // `min_by_key` keeps the first of equal minima: the sweep order the docs promise.
    let (fx_m, by_markers) = swept()
        .min_by_key(|(_, c)| c.min_visible_markers)
        .ok_or_else(no_views)?;
    let (fx_p, by_planes) = swept()
        .min_by_key(|(_, c)| c.min_distinct_planes)
        .ok_or_else(no_views)?;
    Ok(VisibilityReport {
        params: params.clone(),
        marker_side_mm: target
            .markers()
            .iter()
            .map(|m| m.side_mm)
            .fold(f64::INFINITY, f64::min),
        facet_tilt_deg: target
            .markers()
            .iter()
            .filter(|m| m.tilted)
            .map(|m| m.normal.angle(&m.face.frame()[2]).to_degrees())
            .reduce(f64::max),
        directions: directions.len(),
        views: directions.len() * params.distances_mm.len() * cameras.len(),
        claim_holds: columns.iter().all(|c| c.claim_holds),
        min_visible_markers: by_markers.min_visible_markers,
        min_visible_markers_at: SweptView {
            fx_px: fx_m,
            at: by_markers.min_visible_markers_at,
        },
        min_distinct_planes: by_planes.min_distinct_planes,
        min_distinct_planes_at: SweptView {
            fx_px: fx_p,
            at: by_planes.min_distinct_planes_at,
        },
        cameras: columns,
        measured: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detectability::Gate;

    fn camera(f: f64) -> Camera {
        Camera::ideal(f, 640, 480).unwrap()
    }

    fn at(t: f64, p: f64, d: f64) -> ViewPoint {
        ViewPoint {
            angle_from_axis_deg: t,
            azimuth_deg: p,
            distance_mm: d,
        }
    }

    #[test]
    fn the_table_follows_the_closed_forms() {
        let cams = [camera(440.0), camera(1000.0), camera(1500.0)];
        let r = analyse(&Target::paper(), &cams, &VisibilityParams::default()).unwrap();
        assert_eq!(r.directions, 1 + 18 * 72);
        assert_eq!(r.views, 3 * 3 * r.directions);
        assert_eq!(r.marker_side_mm, 30.0);
        assert!((r.facet_tilt_deg.unwrap() - 60.0).abs() < 1e-9);
        assert!(r.cameras.iter().all(|c| c.cells.len() == 3));
        // At 1 m the claim holds for every one of these lenses; fx = 1500 holds everywhere.
        assert!(r.cameras.iter().all(|c| c.cells[0].claim_holds));
        assert!(r.cameras[2].claim_holds);
        // fx = 440 at 3 m: no marker comes nearer than d − 212 mm (the body's half-diagonal),
        // where 30 mm spans at most 30·440/2788 = 4.73 px, under the perimeter gate's
        // 0.03·640/4 = 4.8 px: nothing is detected from anywhere.
        let c = &r.cameras[0].cells[2];
        assert_eq!(c.max_visible_markers, 0);
        assert_eq!(c.failing_directions, r.directions);
        assert_eq!(c.main_failing_gate(), Some(Gate::Perimeter));
        // fx = 1000 at 3 m head-on to the top face: its facets, leaning out at 60°, span at most
        // 30·cos 60°·1000/(3000 − 125 − 26) = 5.3 px along their tilt, under the 6 px of
        // 1 px per cell: only the 4 planar markers, one plane. At 2 m they span ≥ 6 px.
        let c = &r.cameras[1].cells[2];
        assert!(!c.claim_holds);
        assert_eq!(c.worst[0].at, at(0.0, 0.0, 3000.0));
        assert_eq!(c.worst[0].visible_ids, vec![0, 1, 2, 3]);
        assert_eq!(c.main_failing_gate(), Some(Gate::CellSize));
        assert!(r.cameras[1].cells[1].claim_holds);
        // Over everything: the first cell with the fewest is fx = 440 at 2 m.
        assert!(!r.claim_holds);
        assert_eq!(r.min_visible_markers, 0);
        assert_eq!(r.min_distinct_planes, 0);
        assert_eq!(r.min_visible_markers_at.fx_px, 440.0);
        assert_eq!(r.min_visible_markers_at.at.distance_mm, 2000.0);
    }

    #[test]
    fn the_json_has_the_contract_fields() {
        let r = analyse(
            &Target::paper(),
            &[camera(440.0)],
            &VisibilityParams {
                step_deg: 10.0,
                distances_mm: vec![3000.0],
                ..VisibilityParams::default()
            },
        )
        .unwrap();
        let v = serde_json::to_value(&r).unwrap();
        assert_eq!(v["min_visible_markers"], 0);
        assert_eq!(v["min_distinct_planes"], 0);
        for key in ["min_visible_markers_at", "min_distinct_planes_at"] {
            for field in ["fx_px", "angle_from_axis_deg", "azimuth_deg", "distance_mm"] {
                assert!(v[key][field].is_number(), "{key}.{field}");
            }
        }
        assert_eq!(v["params"]["rule"]["min_perimeter_rate"], 0.03);
        let cell = &v["cameras"][0]["cells"][0];
        assert_eq!(v["cameras"][0]["camera"]["fx"], 440.0);
        assert_eq!(cell["failing_directions"], 1 + 9 * 36);
        assert!(cell["missed_in_failing"]["perimeter"].as_u64().unwrap() > 0);
        assert_eq!(cell["worst"].as_array().unwrap().len(), 5);
    }

    #[test]
    fn no_camera_or_bad_parameters_are_refused() {
        let t = Target::paper();
        let p = VisibilityParams::default();
        for (cams, params, field) in [
            (vec![], p.clone(), "cameras"),
            (
                vec![camera(440.0)],
                VisibilityParams {
                    step_deg: -5.0,
                    ..p.clone()
                },
                "step_deg",
            ),
        ] {
            match analyse(&t, &cams, &params) {
                Err(VisionError::InvalidParameter { name, .. }) => assert_eq!(name, field),
                other => panic!("expected InvalidParameter, got {other:?}"),
            }
        }
    }
}
