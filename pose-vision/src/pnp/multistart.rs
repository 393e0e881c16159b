//! Refining the closed-form starts and keeping the best result, with two escalations for a
//! refinement that does not converge.

use nalgebra::{Vector2, Vector3};
use sins_solvers::lm::LevenbergMarquardt;

use super::starts::Starts;
use super::{PnpError, PnpResult, refine::refine_with};
use crate::camera::Camera;
use crate::pose::Pose;

/// Refines every start (internal units) and returns the lowest reprojection error (ties: the
/// earlier start).
///
/// If the best refinement has not converged, the case is a flat valley — a nearly planar set
/// seen from afar, where the cost barely changes along the flip between the two tilts. Then,
/// in turn:
/// 1. the plane's starts are refined too, if they were not: they may lie nearer the valley's
///    floor than the DLT's;
/// 2. the best point is refined once more from scratch: where the valley bends the damping has
///    grown until the steps crawl, and a fresh damping takes Gauss–Newton steps along the valley
///    again (on the one such view of 16 000 seeded near head-on views, the run had stopped at
///    its 100 iterations; the restart converged in 2, lower than the truth's start reaches).
///
/// # Errors
/// The last refinement's error when none succeeds.
pub(super) fn refine_starts(
    lm: &LevenbergMarquardt,
    camera: &Camera,
    object: &[Vector3<f64>],
    image: &[Vector2<f64>],
    starts: &mut Starts<'_>,
) -> Result<PnpResult, PnpError> {
    let refine = |start: &Pose| refine_with(lm, camera, object, image, start);
    let mut best = Best(None);
    starts.poses().iter().for_each(|s| best.offer(refine(s)));
    let refined = starts.poses().len();
    if !best.converged() && starts.add_plane_starts() {
        starts.poses()[refined..]
            .iter()
            .for_each(|s| best.offer(refine(s)));
    }
    if let Some(Ok(result)) = &best.0
        && !result.converged
    {
        let again = refine(&result.pose.clone());
        best.offer(again);
    }
    // `Starts` holds at least one start, so `best` holds an outcome.
    best.0
        .unwrap_or(Err(PnpError::Singular("the closed-form start")))
}

/// The lowest-RMSE refinement so far, else the last error.
struct Best(Option<Result<PnpResult, PnpError>>);

impl Best {
    fn offer(&mut self, outcome: Result<PnpResult, PnpError>) {
        self.0 = match (self.0.take(), outcome) {
            (Some(Ok(b)), Ok(r)) if r.rmse_px < b.rmse_px => Some(Ok(r)),
            (Some(Ok(b)), _) => Some(Ok(b)),
            (_, outcome) => Some(outcome),
        };
    }

    fn converged(&self) -> bool {
        matches!(&self.0, Some(Ok(r)) if r.converged)
    }
}
