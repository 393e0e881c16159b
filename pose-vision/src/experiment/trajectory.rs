//! The run: 16 ISO 9283 trajectories of the robot's flange in time, sampled as the paper's
//! synchronised samples.
//!
//! # The 16 trajectories
//! Four diagonal planes × four path shapes ([`PathShape`]). Trajectory `k` takes shape
//! `PathShape::ALL[k / 4]` on plane `DiagonalPlane::ALL[k % 4]`, so each quarter of the run
//! visits all four planes (a time-series split trains on the first rows: with the planes
//! interleaved, the training part is not one corner of the workspace). Every trajectory starts
//! at P1, stops [`dwell_s`](TrajectoryParams::dwell_s) at each of its five points — P1 first —
//! and returns to P1, where the next one starts. The run is
//! `16 × (5 stops + 5 moves)` and ends on the arrival at P1.
//!
//! # Timing
//! One average speed `v` for every move, from the paper's totals:
//! `v = total path length / (duration − 16·5·dwell)`. A move of length `L` takes `L/v` and
//! follows the minimum-jerk profile ([`profile`](super::profile)): at rest, with zero
//! acceleration, at both ends; its speed peaks at `1.875·v` mid-move. With the defaults
//! (6354 s = 105.9 min, 5 s stops, the paper's box) the run is 67.5 m of path in 5954 s of
//! motion: **11.34 mm/s on average, 21.27 mm/s at the peak**, accelerations up to 1.52 mm/s²;
//! the orientation turns at 0.74 °/s on average and 2.06 °/s at the peak ([`Run::summary`]
//! computes them). The paper's totals imply so slow a motion: 16 trajectories of 4.0–4.8 m
//! each in 105.9 min.
//!
//! # Samples
//! `samples` instants evenly spaced over `[0, duration]`, first and last included: the paper's
//! 63 551 samples over 105.9 min are 0.09998 s apart (≈ 10 Hz). Any other instant is
//! available from [`Run::sample_at`], a pure function of time.

use nalgebra::{Rotation3, Vector3};
use serde::{Deserialize, Serialize};

use super::iso9283::{DiagonalPlane, PAPER_BOX_SIZE_MM, TestBox, TestPlane, TestPoint};
use super::orientation::{OrientationParams, OrientationProgram};
use super::path::{PathShape, Segment, SegmentPath};
use super::profile::minimum_jerk;
use crate::error::{Result, VisionError};
use crate::pose::Pose;

/// Number of trajectories in the run.
pub const TRAJECTORIES: usize = 16;

/// Stops per trajectory: P1–P5.
pub const STOPS_PER_TRAJECTORY: usize = 5;

/// The paper's run: 105.9 min.
pub const PAPER_DURATION_S: f64 = 6354.0;

/// The paper's synchronised samples.
pub const PAPER_SAMPLES: usize = 63_551;

/// The paper's stop at each point (s).
pub const PAPER_DWELL_S: f64 = 5.0;

/// Fastest average speed a run may ask for (mm/s): 10 m/s is beyond any industrial robot's
/// flange, and keeps every move long enough for its times to be exact to well under a µs.
pub const MAX_AVERAGE_SPEED_MM_S: f64 = 10_000.0;

/// Grid intervals per move on which [`Run::summary`] evaluates rates (even, for Simpson's rule).
const SUMMARY_GRID: usize = 256;

/// Everything that defines the run; the defaults are the paper's.
///
/// Plain data for a scenario file: every field may be left out (it takes the default), unknown
/// fields are refused.
///
/// ```
/// use pose_vision::experiment::trajectory::TrajectoryParams;
///
/// let p: TrajectoryParams = serde_json::from_str(r#"{"duration_s": 3000, "samples": 30001}"#)?;
/// assert_eq!(p.box_size_mm, [1140.0, 610.0, 945.0]);
/// assert_eq!(p.dwell_s, 5.0);
/// # Ok::<(), serde_json::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrajectoryParams {
    /// Minimum corner of the test box in the robot base frame (mm). Default
    /// `[1000, −305, 300]`: our assumption, the box centred on the base's x axis 1 m in front
    /// of it and 0.3 m up, well inside the KR240 R2900's 2.9 m reach (the paper gives no
    /// placement).
    pub box_min_mm: [f64; 3],
    /// Edge lengths of the test box along the base's X, Y, Z (mm); the paper's 1140 × 610 × 945.
    pub box_size_mm: [f64; 3],
    /// Stop at each test point (s, ≥ 0); the paper's 5.
    pub dwell_s: f64,
    /// The whole run (s), longer than the 80 stops; the paper's 105.9 min.
    pub duration_s: f64,
    /// Synchronised samples over the run (≥ 2), the first at 0 and the last at `duration_s`.
    pub samples: usize,
    /// The orientation program.
    pub orientation: OrientationParams,
}

impl Default for TrajectoryParams {
    fn default() -> Self {
        Self {
            box_min_mm: [1000.0, -305.0, 300.0],
            box_size_mm: PAPER_BOX_SIZE_MM,
            dwell_s: PAPER_DWELL_S,
            duration_s: PAPER_DURATION_S,
            samples: PAPER_SAMPLES,
            orientation: OrientationParams::default(),
        }
    }
}

/// Which trajectory: a plane and a shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct TrajectoryId {
    /// The diagonal plane it runs in.
    pub plane: DiagonalPlane,
    /// How it goes round the plane's points.
    pub shape: PathShape,
}

impl TrajectoryId {
    /// The 16 trajectories in run order: shape `k / 4`, plane `k % 4`.
    pub fn all() -> [TrajectoryId; TRAJECTORIES] {
        std::array::from_fn(|k| TrajectoryId {
            plane: DiagonalPlane::ALL[k % 4],
            shape: PathShape::ALL[k / 4],
        })
    }
}

/// One stop of a trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StopInfo {
    /// The test point.
    pub point: TestPoint,
    /// Its position (mm, base frame).
    pub position_mm: Vector3<f64>,
    /// When the stop starts (s from the start of the run).
    pub start_s: f64,
    /// When it ends (s).
    pub end_s: f64,
}

/// One trajectory of the run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrajectoryInfo {
    /// Index in the run, 0–15.
    pub index: usize,
    /// Plane and shape.
    pub id: TrajectoryId,
    /// Start (s from the start of the run): the start of its stop at P1.
    pub start_s: f64,
    /// End (s): the arrival back at P1.
    pub end_s: f64,
    /// Path length of its five moves (mm).
    pub length_mm: f64,
    /// Its stops in order, P1 first.
    pub stops: [StopInfo; STOPS_PER_TRAJECTORY],
}

/// The run's speeds and totals, computed from the timeline.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MotionSummary {
    /// Path length of all moves (mm).
    pub total_length_mm: f64,
    /// Time spent stopped (s): 16 × 5 × dwell.
    pub stops_s: f64,
    /// Time spent moving (s).
    pub motion_s: f64,
    /// Interval between synchronised samples (s).
    pub sample_interval_s: f64,
    /// Average speed while moving, `total_length_mm / motion_s` (mm/s); every move has it.
    pub average_speed_mm_s: f64,
    /// Peak speed (mm/s): `1.875 ×` the average, mid-move.
    pub peak_speed_mm_s: f64,
    /// Peak acceleration (mm/s²), tangential and centripetal together.
    pub peak_acceleration_mm_s2: f64,
    /// Average angular speed while moving (°/s): the rotation angle travelled over the motion
    /// time.
    pub average_angular_speed_deg_s: f64,
    /// Peak angular speed (°/s), the largest on the grid (2e-6 below the true peak with the
    /// defaults).
    pub peak_angular_speed_deg_s: f64,
}

/// The flange's state at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time from the start of the run (s).
    pub time_s: f64,
    /// Trajectory index, 0–15.
    pub trajectory: usize,
    /// `Some(point)` while stopped at a test point, `None` while moving.
    pub stop: Option<TestPoint>,
    /// Flange position (mm, base frame).
    pub position_mm: Vector3<f64>,
    /// Flange orientation: rotates flange-frame vectors into the base frame.
    pub orientation: Rotation3<f64>,
    /// Linear velocity of the flange origin (mm/s, base frame).
    pub velocity_mm_s: Vector3<f64>,
    /// Angular velocity (rad/s, base frame): `Ṙ·Rᵀ = [ω]×`.
    pub angular_velocity_rad_s: Vector3<f64>,
}

impl Sample {
    /// The flange pose as a transform from the flange frame to the base frame,
    /// `p_base = R·p_flange + t`.
    pub fn pose(&self) -> Pose {
        Pose::new(self.orientation, self.position_mm)
    }
}

/// What the flange does during one phase of the run.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Activity {
    /// At rest at a test point.
    Stop {
        point: TestPoint,
        position: Vector3<f64>,
    },
    /// Moving along a path.
    Move { path: SegmentPath },
}

/// A stretch of time with one activity; progress runs from `progress[0]` to `progress[1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Phase {
    start_s: f64,
    end_s: f64,
    trajectory: usize,
    progress: [f64; 2],
    activity: Activity,
}

/// The whole run, checked and laid out in time: a pure function from time to flange state.
///
/// ```
/// use nalgebra::Rotation3;
/// use pose_vision::experiment::iso9283::TestPoint;
/// use pose_vision::experiment::trajectory::{Run, TrajectoryParams};
///
/// let run = Run::new(&TrajectoryParams::default(), &Rotation3::identity())?;
/// let first = run.sample_at(0.0)?;
/// assert_eq!((first.trajectory, first.stop), (0, Some(TestPoint::P1)));
/// assert_eq!(run.samples().len(), 63_551);
/// let speeds = run.summary();
/// assert!((speeds.average_speed_mm_s - 11.34).abs() < 0.005);
/// # Ok::<(), pose_vision::VisionError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    params: TrajectoryParams,
    test_box: TestBox,
    orientation: OrientationProgram,
    phases: Vec<Phase>,
    trajectories: Vec<TrajectoryInfo>,
    total_length_mm: f64,
}

impl Run {
    /// Checks the parameters and lays out the run about the facing orientation `facing` (the
    /// flange orientation, flange → base, at which the target faces the camera).
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] naming the field: `box_min_mm[i]`, `box_size_mm[i]`,
    /// `dwell_s` (finite, ≥ 0), `samples` (≥ 2), `duration_s` (finite, long enough for the
    /// stops and for the moves at [`MAX_AVERAGE_SPEED_MM_S`]), `orientation.*[i]` or `facing`
    /// (see [`OrientationProgram::new`]).
    pub fn new(params: &TrajectoryParams, facing: &Rotation3<f64>) -> Result<Self> {
        let test_box = TestBox::new(params.box_min_mm, params.box_size_mm)?;
        if !(params.dwell_s.is_finite() && params.dwell_s >= 0.0) {
            return Err(VisionError::invalid(
                "dwell_s",
                params.dwell_s,
                "a finite stop time ≥ 0 s",
            ));
        }
        if params.samples < 2 {
            return Err(VisionError::invalid(
                "samples",
                params.samples,
                "at least 2 (the first at 0 s, the last at duration_s)",
            ));
        }
        let orientation = OrientationProgram::new(&params.orientation, facing)?;
        let plans = TrajectoryId::all().map(|id| {
            let plane = test_box.plane(id.plane);
            (id, plane, id.shape.segments(&plane))
        });
        let total_length_mm: f64 = plans
            .iter()
            .flat_map(|(_, _, segs)| segs.iter().map(|s| s.path.length()))
            .sum();
        let stops_s = (TRAJECTORIES * STOPS_PER_TRAJECTORY) as f64 * params.dwell_s;
        let shortest = stops_s + total_length_mm / MAX_AVERAGE_SPEED_MM_S;
        if !(params.duration_s.is_finite() && params.duration_s >= shortest) {
            return Err(VisionError::invalid(
                "duration_s",
                params.duration_s,
                format!(
                    "finite and at least {shortest} s: the {stops_s} s of stops (16 \
                     trajectories × 5 stops × dwell_s) and the {total_length_mm:.0} mm of path at \
                     {MAX_AVERAGE_SPEED_MM_S} mm/s"
                ),
            ));
        }
        let speed = total_length_mm / (params.duration_s - stops_s);
        let mut run = Self {
            params: params.clone(),
            test_box,
            orientation,
            phases: Vec::with_capacity(TRAJECTORIES * 2 * STOPS_PER_TRAJECTORY),
            trajectories: Vec::with_capacity(TRAJECTORIES),
            total_length_mm,
        };
        for (k, (id, plane, segments)) in plans.iter().enumerate() {
            run.lay_out(k, *id, plane, segments, speed);
        }
        // The sum of the move times is the motion time up to rounding; end exactly on time.
        let duration = params.duration_s;
        if let (Some(last), Some(info)) = (run.phases.last_mut(), run.trajectories.last_mut()) {
            last.end_s = duration;
            info.end_s = duration;
        }
        Ok(run)
    }

    /// Appends trajectory `k`'s phases, from where the previous one ended, and its table entry.
    fn lay_out(
        &mut self,
        k: usize,
        id: TrajectoryId,
        plane: &TestPlane,
        segments: &[Segment; STOPS_PER_TRAJECTORY],
        speed: f64,
    ) {
        let dwell = self.params.dwell_s;
        let length: f64 = segments.iter().map(|s| s.path.length()).sum();
        let start_s = self.trajectories.last().map_or(0.0, |t| t.end_s);
        let mut t = start_s;
        let mut covered = 0.0;
        let stops = segments.map(|seg| {
            let at = k as f64 + covered / length;
            let stop = StopInfo {
                point: seg.from,
                position_mm: plane.point(seg.from),
                start_s: t,
                end_s: t + dwell,
            };
            let activity = Activity::Stop {
                point: seg.from,
                position: stop.position_mm,
            };
            self.push(t, t + dwell, k, [at; 2], activity);
            t += dwell;
            covered += seg.path.length();
            let end = t + seg.path.length() / speed;
            let progress = [at, k as f64 + covered / length];
            self.push(t, end, k, progress, Activity::Move { path: seg.path });
            t = end;
            stop
        });
        self.trajectories.push(TrajectoryInfo {
            index: k,
            id,
            start_s,
            end_s: t,
            length_mm: length,
            stops,
        });
    }

    fn push(&mut self, start_s: f64, end_s: f64, k: usize, progress: [f64; 2], a: Activity) {
        self.phases.push(Phase {
            start_s,
            end_s,
            trajectory: k,
            progress,
            activity: a,
        });
    }

    /// The parameters the run was built from.
    pub fn params(&self) -> &TrajectoryParams {
        &self.params
    }

    /// The test box.
    pub fn test_box(&self) -> &TestBox {
        &self.test_box
    }

    /// The orientation program (with the facing orientation).
    pub fn orientation(&self) -> &OrientationProgram {
        &self.orientation
    }

    /// The 16 trajectories in run order, with their stops.
    pub fn trajectories(&self) -> &[TrajectoryInfo] {
        &self.trajectories
    }

    /// The run's duration (s).
    pub fn duration_s(&self) -> f64 {
        self.params.duration_s
    }

    /// The time of synchronised sample `i` (s): `duration · i / (samples − 1)`.
    pub fn sample_time(&self, i: usize) -> f64 {
        self.params.duration_s * (i as f64 / (self.params.samples - 1) as f64)
    }

    /// The state at time `t_s` (s from the start of the run). Before the start the flange
    /// rests at P1 as it does at 0 s, after the end at rest where the run ends; `time_s` is
    /// `t_s` as given.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] (`t_s`) when `t_s` is not finite.
    pub fn sample_at(&self, t_s: f64) -> Result<Sample> {
        if !t_s.is_finite() {
            return Err(VisionError::invalid("t_s", t_s, "a finite time in s"));
        }
        let mut sample = self.state(t_s.clamp(0.0, self.params.duration_s));
        sample.time_s = t_s;
        Ok(sample)
    }

    /// The synchronised samples, in time order (computed on demand).
    pub fn samples(&self) -> impl ExactSizeIterator<Item = Sample> + '_ {
        // The times increase, so the phase is found by walking on from the previous one
        // instead of a binary search per sample; the result is the same as `sample_at`'s.
        let last = self.phases.len() - 1;
        let mut at = 0;
        (0..self.params.samples).map(move |i| {
            let t = self.sample_time(i);
            while at < last && self.phases[at].end_s <= t {
                at += 1;
            }
            self.state_in(&self.phases[at], t)
        })
    }

    /// The state at `t` in `[0, duration]`, in the phase holding it: the first whose end is
    /// after `t`, so a stop of zero length is never chosen and the end of the run is the last
    /// move's.
    fn state(&self, t: f64) -> Sample {
        let i = self.phases.partition_point(|p| p.end_s <= t);
        self.state_in(&self.phases[i.min(self.phases.len() - 1)], t)
    }

    /// The state at `t` in `phase`.
    fn state_in(&self, phase: &Phase, t: f64) -> Sample {
        let (stop, position, velocity, progress, rate) = match phase.activity {
            Activity::Stop { point, position } => (
                Some(point),
                position,
                Vector3::zeros(),
                phase.progress[0],
                0.0,
            ),
            Activity::Move { path } => {
                let span = phase.end_s - phase.start_s;
                let f = minimum_jerk((t - phase.start_s) / span);
                let length = path.length();
                let (point, tangent) = path.at(length * f.fraction);
                let dprogress = phase.progress[1] - phase.progress[0];
                (
                    None,
                    point,
                    tangent * (length * f.rate / span),
                    phase.progress[0] + dprogress * f.fraction,
                    dprogress * f.rate / span,
                )
            }
        };
        let (orientation, omega) = self.orientation.evaluate(progress, rate);
        Sample {
            time_s: t,
            trajectory: phase.trajectory,
            stop,
            position_mm: position,
            orientation,
            velocity_mm_s: velocity,
            angular_velocity_rad_s: omega,
        }
    }

    /// The run's totals and speeds. Rates are evaluated on a 256-interval grid of each move
    /// (the peak speed falls on its midpoint exactly); the rotation angle travelled is
    /// integrated on it by Simpson's rule.
    pub fn summary(&self) -> MotionSummary {
        let stops_s = (TRAJECTORIES * STOPS_PER_TRAJECTORY) as f64 * self.params.dwell_s;
        let motion_s = self.params.duration_s - stops_s;
        let (mut peak_v, mut peak_a, mut peak_w, mut angle) = (0.0f64, 0.0f64, 0.0f64, 0.0);
        for phase in &self.phases {
            let Activity::Move { path } = phase.activity else {
                continue;
            };
            let span = phase.end_s - phase.start_s;
            let (length, curvature) = (path.length(), path.curvature());
            let mut integral = 0.0;
            for j in 0..=SUMMARY_GRID {
                let tau = j as f64 / SUMMARY_GRID as f64;
                let sample = self.state_in(phase, phase.start_s + span * tau);
                let f = minimum_jerk(tau);
                let speed = length * f.rate / span;
                let along = length * f.acceleration / (span * span);
                peak_a = peak_a.max(along.hypot(curvature * speed * speed));
                peak_v = peak_v.max(sample.velocity_mm_s.norm());
                let w = sample.angular_velocity_rad_s.norm();
                peak_w = peak_w.max(w);
                let weight = match j {
                    0 | SUMMARY_GRID => 1.0,
                    j if j % 2 == 1 => 4.0,
                    _ => 2.0,
                };
                integral += weight * w;
            }
            angle += integral * span / (3.0 * SUMMARY_GRID as f64);
        }
        MotionSummary {
            total_length_mm: self.total_length_mm,
            stops_s,
            motion_s,
            sample_interval_s: self.sample_time(1),
            average_speed_mm_s: self.total_length_mm / motion_s,
            peak_speed_mm_s: peak_v,
            peak_acceleration_mm_s2: peak_a,
            average_angular_speed_deg_s: (angle / motion_s).to_degrees(),
            peak_angular_speed_deg_s: peak_w.to_degrees(),
        }
    }
}

#[cfg(test)]
mod tests;
