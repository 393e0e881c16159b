//! The simulated experiment, frame by frame: one data-set row per synchronised sample.
//!
//! # The stages of a frame
//! 1. **Truth** ([`Simulator::tracker_measurement`]): the flange at the sample's time `t`, the
//!    true rig's probe in the tracker's user frame, plus the tracker's noise — the row's y.
//! 2. **Image** ([`Simulator::view`]): the flange at `t + time_offset_s`, the true target in the
//!    true camera; the markers the detector finds ([`seen_markers`] on the printed target with
//!    the true camera); their true corners projected through the true camera, plus corner noise.
//! 3. **Estimate** ([`Simulator::estimate`]): PnP with the nominal camera and the CAD target's
//!    corners; when every detected marker lies on one plane, with probability
//!    `flip_probability` LM starts from that plane's mirrored pose ([`super::flip`]).
//! 4. **Row**: the estimate through the nominal registration into the tracker's user frame —
//!    the row's x ([`super::row`]).
//!
//! A frame that has too few markers, whose PnP fails or whose estimate cannot be written as
//! angles is recorded as missing with its reason ([`Missing`]); it never stops the run.
//!
//! # Determinism
//! Every random draw comes from a ChaCha8 generator seeded from the simulation's seed, one
//! stream per (frame, stage), so a frame is a pure function of the scenario, the seed and its
//! index: the frames are computed in parallel (rayon, in chunks) and come out bit-identical
//! with any number of threads. The printed target's per-marker errors are drawn once, from
//! the scenario's `rig_seed` (or the seed) on a stream of their own.

use nalgebra::{Rotation3, Vector2, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;

mod frame;
mod simulation;

pub use frame::{Estimate, Frame, ImagedMarker, Missing, View};
pub use simulation::Simulation;

use crate::camera::Camera;
use crate::detectability::seen_markers;
use crate::error::{Result, VisionError};
use crate::experiment::errors::ErrorSources;
use crate::experiment::flip::mirrored_pose;
use crate::experiment::imaging::{ImagePath, Imaging};
use crate::experiment::iso9283::TestBox;
use crate::experiment::printed::PrintedTarget;
use crate::experiment::rig::Rig;
use crate::experiment::row::RowConvention;
use crate::experiment::scenario::Scenario;
use crate::experiment::trajectory::{Run, Sample};
use crate::pnp::PnpSolver;
use crate::pose::Pose;
use crate::target::Target;
use crate::visibility::distinct_planes;

/// Most frames a simulation may have (157 paper runs): every frame is kept in memory (about
/// 200 bytes each) and costs some 20 µs.
pub const MAX_FRAMES: usize = 10_000_000;

/// Frames per parallel chunk: the progress callback runs after each.
const CHUNK: usize = 4096;

/// Markers whose normals are within this angle (radians, 1°) lie on parallel planes.
const PLANE_TOL_RAD: f64 = 0.017_453_292_519_943_295;

/// The random streams of a frame.
#[derive(Clone, Copy)]
enum Stream {
    Corners = 0,
    Flip = 1,
    Tracker = 2,
}

/// Streams per frame (the stream of frame `i`, stage `s` is `i·STREAMS + s`).
const STREAMS: u64 = 3;

/// The stream of the rig's draws, beyond every frame's.
const RIG_STREAM: u64 = u64::MAX;

/// The first of the image path's streams (one per frame, for its image's noise seed): far
/// above every frame's stage streams (below `MAX_FRAMES · STREAMS`), so adding the image path
/// changes no other draw.
const IMAGE_STREAMS: u64 = 1 << 62;

fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

fn frame_rng(seed: u64, index: usize, stream: Stream) -> ChaCha8Rng {
    rng(seed, index as u64 * STREAMS + stream as u64)
}

/// A vector of three independent standard normal draws.
fn normal3(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    Vector3::from_fn(|_, _| rng.sample(StandardNormal))
}

/// A checked scenario and seed, ready to produce frames.
#[derive(Debug, Clone)]
pub struct Simulator {
    seed: u64,
    errors: ErrorSources,
    detection: crate::detectability::DetectionRule,
    min_markers: usize,
    max_rmse_px: f64,
    run: Run,
    nominal: Rig,
    truth: Rig,
    camera: Camera,
    true_camera: Camera,
    target: Target,
    printed: PrintedTarget,
    solver: PnpSolver,
    rows: RowConvention,
    /// Render and detect instead of projecting corners ([`Simulator::with_images`]).
    imaging: Option<Imaging>,
}

impl Simulator {
    /// Checks `scenario` and lays out the experiment for `seed`.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] or [`VisionError::Field`] naming the scenario field
    /// at fault (its path from the scenario's root).
    pub fn new(scenario: &Scenario, seed: u64) -> Result<Self> {
        let traj = &scenario.trajectory;
        if traj.samples > MAX_FRAMES {
            return Err(VisionError::invalid(
                "trajectory.samples",
                traj.samples,
                format!("at most {MAX_FRAMES} frames"),
            ));
        }
        let test_box =
            TestBox::new(traj.box_min_mm, traj.box_size_mm).map_err(|e| e.within("trajectory"))?;
        let nominal = Rig::nominal(&scenario.rig, &test_box).map_err(|e| e.within("rig"))?;
        let p1 = (test_box.min_mm() + test_box.max_mm()) / 2.0;
        let facing = nominal.facing(&p1).map_err(|e| e.within("rig"))?;
        let run = Run::new(traj, &facing).map_err(|e| e.within("trajectory"))?;
        let errors = &scenario.errors;
        errors.validate().map_err(|e| e.within("errors"))?;
        let true_camera = errors
            .calibration
            .true_camera(&scenario.camera)
            .map_err(|e| e.within("errors"))?;
        let target = scenario.target.build().map_err(|e| e.within("target"))?;
        let mut rig_rng = rng(scenario.rig_seed.unwrap_or(seed), RIG_STREAM);
        let printed = PrintedTarget::new(&scenario.target, &errors.placement, &mut rig_rng)
            .map_err(|e| e.within("errors"))?;
        scenario
            .detection
            .validate()
            .map_err(|e| e.within("detection"))?;
        let solver = scenario.pnp.solver().map_err(|e| e.within("pnp"))?;
        let truth = nominal.with_registration_errors(
            &errors.camera_registration.pose(),
            &errors.probe_registration.pose(),
        );
        let reference = nominal.probe_in_tracker(&Pose::new(facing, p1)).rotation;
        Ok(Self {
            seed,
            errors: errors.clone(),
            detection: scenario.detection.clone(),
            min_markers: scenario.pnp.min_markers,
            max_rmse_px: scenario.pnp.max_rmse_px,
            run,
            nominal,
            truth,
            camera: scenario.camera,
            true_camera,
            target,
            printed,
            solver,
            rows: RowConvention::new(reference),
            imaging: None,
        })
    }

    /// This simulator with every frame's markers found in a rendered image of the printed
    /// target by the detector ([`super::imaging`]), instead of projected true corners plus
    /// the scenario's corner noise.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] for a render or detector setting out of range.
    pub fn with_images(mut self, path: ImagePath) -> Result<Self> {
        self.imaging = Some(Imaging::new(path, &self.printed)?);
        Ok(self)
    }

    /// Whether frames are rendered and detected ([`Simulator::with_images`]).
    pub fn renders_images(&self) -> bool {
        self.imaging.is_some()
    }

    /// The number of frames: the run's synchronised samples.
    pub fn len(&self) -> usize {
        self.run.params().samples
    }

    /// Whether there are no frames (never: a run has at least 2 samples).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The robot's run.
    pub fn run(&self) -> &Run {
        &self.run
    }

    /// The rig as calibration believes it.
    pub fn nominal_rig(&self) -> &Rig {
        &self.nominal
    }

    /// The rig as it is.
    pub fn true_rig(&self) -> &Rig {
        &self.truth
    }

    /// The nominal (calibrated) camera, which PnP uses.
    pub fn nominal_camera(&self) -> &Camera {
        &self.camera
    }

    /// The true camera, which takes the images.
    pub fn true_camera(&self) -> &Camera {
        &self.true_camera
    }

    /// The CAD target, whose corners PnP uses.
    pub fn target(&self) -> &Target {
        &self.target
    }

    /// The printed target, which the camera sees.
    pub fn printed_target(&self) -> &PrintedTarget {
        &self.printed
    }

    /// The rows' convention (reference orientation).
    pub fn rows(&self) -> &RowConvention {
        &self.rows
    }

    /// The flange state at `t` (s); `t` is finite wherever the simulator asks.
    fn state(&self, t: f64) -> Result<Sample> {
        self.run.sample_at(t)
    }

    fn check_index(&self, index: usize) -> Result<()> {
        if index < self.len() {
            Ok(())
        } else {
            Err(VisionError::invalid(
                "frame index",
                index,
                format!("below the run's {} samples", self.len()),
            ))
        }
    }

    /// Stage 1: the tracker's measurement of the probe (probe → tracker user frame) at frame
    /// `index`'s sample, with the tracker's noise.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] for an index beyond the run.
    pub fn tracker_measurement(&self, index: usize) -> Result<(Sample, Pose)> {
        self.check_index(index)?;
        let sample = self.state(self.run.sample_time(index))?;
        let actual = self.truth.probe_in_tracker(&sample.pose());
        let noise = &self.errors.tracker;
        let mut rng = frame_rng(self.seed, index, Stream::Tracker);
        let in_base = self
            .truth
            .tracker_in_base
            .transform_point(&actual.translation);
        let range = (in_base - self.truth.tracker_station_mm).norm();
        let offset = normal3(&mut rng) * noise.sigma_position_mm(range);
        let turn = normal3(&mut rng) * noise.sigma_deg.to_radians();
        let measured = Pose::new(
            actual.rotation * Rotation3::from_scaled_axis(turn),
            actual.translation + offset,
        );
        Ok((sample, measured))
    }

    /// Stage 2: what the camera sees at frame `index`.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] for an index beyond the run.
    pub fn view(&self, index: usize) -> Result<View> {
        self.check_index(index)?;
        let t = self.run.sample_time(index) + self.errors.time_offset_s;
        let image_sample = self.state(t)?;
        let target_in_camera = self.truth.target_in_camera(&image_sample.pose());
        let markers = match &self.imaging {
            Some(imaging) => {
                let noise_seed = rng(self.seed, IMAGE_STREAMS + index as u64).random();
                imaging.markers(&self.true_camera, &target_in_camera, noise_seed)?
            }
            None => self.projected_markers(&target_in_camera, index),
        };
        let normals = markers
            .iter()
            .map(|m| &self.target.markers()[m.index].normal);
        let planes = distinct_planes(normals, PLANE_TOL_RAD);
        Ok(View {
            image_sample,
            target_in_camera,
            markers,
            planes,
        })
    }

    /// The markers the detector would find by its geometric rule, their true corners
    /// projected through the true camera plus corner noise.
    fn projected_markers(&self, target_in_camera: &Pose, index: usize) -> Vec<ImagedMarker> {
        let seen = seen_markers(
            self.printed.gates(),
            &self.true_camera,
            target_in_camera,
            &self.detection,
        );
        let mut rng = frame_rng(self.seed, index, Stream::Corners);
        seen.iter()
            .filter_map(|m| {
                let sigma = self.errors.corner_noise.sigma(m.shortest_side_px);
                let mut corners_px = [Vector2::zeros(); 4];
                for (px, corner) in corners_px.iter_mut().zip(self.printed.corners(m.index)) {
                    let noise =
                        Vector2::new(rng.sample(StandardNormal), rng.sample(StandardNormal));
                    *px = self.true_camera.project(target_in_camera, corner).ok()? + noise * sigma;
                }
                Some(ImagedMarker {
                    index: m.index,
                    id: m.id,
                    corners_px,
                    side_px: m.shortest_side_px,
                })
            })
            .collect()
    }

    /// Stage 3: the camera's estimate from a view of frame `index`.
    ///
    /// # Errors
    /// [`Missing::TooFewMarkers`], [`Missing::Pnp`] or [`Missing::Residual`]: the frame has no
    /// estimate.
    pub fn estimate(&self, view: &View, index: usize) -> Result<Estimate, Missing> {
        let estimate = self.solve(view, index)?;
        if estimate.pnp.rmse_px > self.max_rmse_px {
            return Err(Missing::Residual {
                rmse_px: estimate.pnp.rmse_px,
                limit_px: self.max_rmse_px,
            });
        }
        Ok(estimate)
    }

    /// PnP on a view, with the flip mechanism.
    fn solve(&self, view: &View, index: usize) -> Result<Estimate, Missing> {
        if view.markers.len() < self.min_markers {
            return Err(Missing::TooFewMarkers {
                seen: view.markers.len(),
                needed: self.min_markers,
            });
        }
        let design = self.target.markers();
        let object: Vec<Vector3<f64>> = view
            .markers
            .iter()
            .flat_map(|m| design[m.index].corners)
            .collect();
        let image: Vec<Vector2<f64>> = view.markers.iter().flat_map(|m| m.corners_px).collect();
        let pnp_error = |e: crate::pnp::PnpError| Missing::Pnp(e.to_string());
        let first = self
            .solver
            .solve(&self.camera, &object, &image)
            .map_err(pnp_error)?;
        let mut rng = frame_rng(self.seed, index, Stream::Flip);
        let draw: f64 = rng.random();
        if view.planes != 1 || draw >= self.errors.flip_probability {
            return Ok(Estimate {
                pnp: first,
                flipped_start: false,
            });
        }
        let centre = view
            .markers
            .iter()
            .map(|m| design[m.index].centre)
            .sum::<Vector3<f64>>()
            / view.markers.len() as f64;
        let normal = design[view.markers[0].index].normal;
        let start = mirrored_pose(&first.pose, &centre, &normal);
        let second = self
            .solver
            .refine(&self.camera, &object, &image, &start)
            .map_err(pnp_error)?;
        Ok(Estimate {
            pnp: second,
            flipped_start: true,
        })
    }

    /// All stages of frame `index`.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] for an index beyond the run; a frame without an
    /// estimate is not an error but a [`Frame`] with `missing` set.
    pub fn frame(&self, index: usize) -> Result<Frame> {
        let (sample, measured) = self.tracker_measurement(index)?;
        let view = self.view(index)?;
        let estimate = self.estimate(&view, index).and_then(|e| {
            let probe = self.nominal.probe_in_tracker_from_camera(&e.pnp.pose);
            let row = self
                .rows
                .row(&probe)
                .map_err(|err| Missing::GimbalLock(err.to_string()))?;
            Ok((e, row))
        });
        let (flipped_start, estimate, rmse_px, missing) = match estimate {
            Ok((e, row)) => (e.flipped_start, Some(row), Some(e.pnp.rmse_px), None),
            Err(m) => (false, None, None, Some(m)),
        };
        Ok(Frame {
            index,
            t: sample.time_s,
            trajectory: sample.trajectory,
            stop: sample.stop,
            visible_markers: view.markers.len(),
            planes: view.planes,
            flipped_start,
            estimate,
            truth: self.rows.row_unchecked(&measured),
            rmse_px,
            missing,
        })
    }

    /// Every frame, in parallel on rayon's current pool.
    ///
    /// # Errors
    /// As [`Simulator::frame`] (not expected: every index is in range).
    pub fn simulate(&self) -> Result<Simulation> {
        self.simulate_with_progress(|_, _| {})
    }

    /// [`Simulator::simulate`], calling `progress(done, total)` on the calling thread after
    /// each chunk of frames (for a progress bar).
    ///
    /// # Errors
    /// As [`Simulator::frame`].
    pub fn simulate_with_progress(
        &self,
        mut progress: impl FnMut(usize, usize),
    ) -> Result<Simulation> {
        let total = self.len();
        let mut frames = Vec::with_capacity(total);
        for start in (0..total).step_by(CHUNK) {
            let end = (start + CHUNK).min(total);
            let chunk: Vec<Frame> = (start..end)
                .into_par_iter()
                .map(|i| self.frame(i))
                .collect::<Result<_>>()?;
            frames.extend(chunk);
            progress(end, total);
        }
        Ok(Simulation {
            seed: self.seed,
            rendered: self.renders_images(),
            frames,
        })
    }
}

/// `scenario` with `samples` synchronised samples, simulated with `seed`.
///
/// # Errors
/// As [`Simulator::new`], naming the scenario's field (`trajectory.samples` for fewer than 2).
pub fn simulate(scenario: &Scenario, samples: usize, seed: u64) -> Result<Simulation> {
    let mut scenario = scenario.clone();
    scenario.trajectory.samples = samples;
    Simulator::new(&scenario, seed)?.simulate()
}
