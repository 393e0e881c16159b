//! The study's frames: seeded poses of the target and the three imaging conditions.

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::MAX_FRAMES;
use crate::error::{Result, VisionError};
use crate::pose::Pose;
use crate::render::RenderParams;

/// What the study renders.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyParams {
    /// Frames rendered (1 to [`MAX_FRAMES`]).
    pub frames: usize,
    /// Seed of the poses and of each frame's noise.
    pub seed: u64,
    /// Range of the target's distance from the camera along the optical axis, mm.
    pub distance_mm: [f64; 2],
}

impl Default for StudyParams {
    fn default() -> Self {
        Self {
            frames: 150,
            seed: 7,
            distance_mm: [500.0, 2000.0],
        }
    }
}

impl StudyParams {
    /// Checks the parameters.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] naming `frames` or `distance_mm`.
    pub fn check(&self) -> Result<()> {
        if !(1..=MAX_FRAMES).contains(&self.frames) {
            return Err(VisionError::invalid(
                "frames",
                self.frames,
                format!("1 to {MAX_FRAMES}"),
            ));
        }
        let [near, far] = self.distance_mm;
        if !(near.is_finite() && far.is_finite() && 0.0 < near && near <= far) {
            return Err(VisionError::invalid(
                "distance_mm",
                format!("{near}–{far} mm"),
                "a finite range 0 < near ≤ far, e.g. 500–2000 mm",
            ));
        }
        Ok(())
    }
}

/// The imaging condition of a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Condition {
    /// The renderer's defaults: 4 × 4 supersampling, no blur, no noise.
    Clean,
    /// Gaussian noise of σ = 3 gray levels.
    Noisy,
    /// A blur of σ = 0.6 px, then noise of σ = 2 gray levels.
    Blurred,
}

impl Condition {
    /// The three conditions, in the order frames cycle through them.
    pub const ALL: [Condition; 3] = [Condition::Clean, Condition::Noisy, Condition::Blurred];

    /// The render parameters of this condition, the noise seeded by `seed`.
    pub fn render_params(self, seed: u64) -> RenderParams {
        let (blur_sigma_px, noise_sigma) = match self {
            Condition::Clean => (0.0, 0.0),
            Condition::Noisy => (0.0, 3.0),
            Condition::Blurred => (0.6, 2.0),
        };
        RenderParams {
            blur_sigma_px,
            noise_sigma,
            seed,
            ..RenderParams::default()
        }
    }
}

/// One frame of a study.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyFrame {
    /// The target's pose in the camera frame.
    pub pose: Pose,
    /// How it is imaged.
    pub condition: Condition,
    /// The seed of its noise.
    pub noise_seed: u64,
}

/// The frames of `study`, in order (deterministic for its seed).
///
/// # Errors
/// As [`StudyParams::check`].
pub fn study_frames(study: &StudyParams) -> Result<Vec<StudyFrame>> {
    study.check()?;
    let mut rng = ChaCha8Rng::seed_from_u64(study.seed);
    let [near, far] = study.distance_mm;
    Ok((0..study.frames)
        .map(|k| {
            let roll = 180.0 + rng.random_range(-30.0..=30.0);
            let pitch = rng.random_range(-30.0..=30.0);
            let yaw = rng.random_range(0.0..360.0);
            let position = Vector3::new(
                rng.random_range(-100.0..=100.0),
                rng.random_range(-75.0..=75.0),
                rng.random_range(near..=far),
            );
            StudyFrame {
                pose: Pose::from_rpy_deg(roll, pitch, yaw, &position),
                condition: Condition::ALL[k % 3],
                noise_seed: rng.random(),
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_follow_the_seed_and_cycle_through_the_conditions() {
        let study = StudyParams {
            frames: 7,
            ..StudyParams::default()
        };
        let a = study_frames(&study).unwrap();
        assert_eq!(a, study_frames(&study).unwrap());
        let other = study_frames(&StudyParams {
            seed: 8,
            ..study.clone()
        })
        .unwrap();
        assert_ne!(a[0].pose, other[0].pose);
        let conditions: Vec<Condition> = a.iter().map(|f| f.condition).collect();
        assert_eq!(
            conditions[..4],
            [
                Condition::Clean,
                Condition::Noisy,
                Condition::Blurred,
                Condition::Clean
            ]
        );
        for f in &a {
            let z = f.pose.translation.z;
            assert!((500.0..=2000.0).contains(&z), "{z}");
        }
    }

    #[test]
    fn bad_study_parameters_are_named() {
        for (study, name) in [
            (
                StudyParams {
                    frames: 0,
                    ..StudyParams::default()
                },
                "frames",
            ),
            (
                StudyParams {
                    frames: MAX_FRAMES + 1,
                    ..StudyParams::default()
                },
                "frames",
            ),
            (
                StudyParams {
                    distance_mm: [0.0, 10.0],
                    ..StudyParams::default()
                },
                "distance_mm",
            ),
            (
                StudyParams {
                    distance_mm: [900.0, 800.0],
                    ..StudyParams::default()
                },
                "distance_mm",
            ),
            (
                StudyParams {
                    distance_mm: [1.0, f64::INFINITY],
                    ..StudyParams::default()
                },
                "distance_mm",
            ),
        ] {
            let err = study_frames(&study).unwrap_err().to_string();
            assert!(err.contains(name), "{err}");
        }
    }
}
