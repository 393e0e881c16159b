//! A batch of PnP cases: one camera, one object-point set, many views of it — the `sins pnp`
//! input file, parsed and validated here so that the command line, tests and fuzz harnesses
//! share one reader.
//!
//! ```json
//! {"camera": {"fx": 1500, "fy": 1500, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480,
//!             "distortion": [0, 0, 0, 0, 0]},
//!  "object_points": [[x, y, z], ...],
//!  "cases": [{"image_points": [[u, v], ...]}, ...]}
//! ```
//!
//! What is wrong with the file as a whole — malformed JSON, unknown fields, an invalid camera,
//! object points that no view can solve (fewer than 4, coincident, collinear, out of range) — is
//! an error of [`PnpBatch::from_json`]. What is wrong with one view — its point count, a
//! non-finite coordinate, a degenerate or inconsistent image — is that case's
//! [`CaseOutcome`], and the other cases are solved regardless.
//!
//! Neither reading nor solving panics on any input: the reader is meant to sit under a fuzzer.

use std::path::Path;

use nalgebra::{Vector2, Vector3};
use serde::Deserialize;

use super::{PnpError, PnpResult, PnpSolver, init};
use crate::camera::Camera;
use crate::error::{Result, VisionError};

/// The outcome of one case: its pose, or why it has none.
pub type CaseOutcome = std::result::Result<PnpResult, PnpError>;

/// A validated batch of PnP cases (see the module docs for the file format).
#[derive(Debug, Clone, PartialEq)]
pub struct PnpBatch {
    camera: Camera,
    object_points: Vec<Vector3<f64>>,
    cases: Vec<Vec<Vector2<f64>>>,
}

/// The file shape.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BatchJson {
    camera: Camera,
    object_points: Vec<[f64; 3]>,
    cases: Vec<CaseJson>,
}

/// One view of the object points.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CaseJson {
    image_points: Vec<[f64; 2]>,
}

impl PnpBatch {
    /// A batch from its parts, with the object points checked as [`PnpBatch::from_json`] checks
    /// them.
    ///
    /// # Errors
    /// [`VisionError::InvalidInput`] naming `object_points` and what is wrong with them.
    pub fn new(
        camera: Camera,
        object_points: Vec<Vector3<f64>>,
        cases: Vec<Vec<Vector2<f64>>>,
    ) -> Result<Self> {
        Self::checked(camera, object_points, cases, "object_points")
    }

    /// The batch, once its object points pass the checks; `what` names them in the error.
    fn checked(
        camera: Camera,
        object_points: Vec<Vector3<f64>>,
        cases: Vec<Vec<Vector2<f64>>>,
        what: &str,
    ) -> Result<Self> {
        init::check_object(&object_points)
            .map_err(|e| VisionError::InvalidInput(format!("{what}: {e}")))?;
        Ok(Self {
            camera,
            object_points,
            cases,
        })
    }

    /// Parses and validates the JSON text of a batch; a leading UTF-8 byte-order mark (which
    /// some Windows editors write) is skipped.
    ///
    /// # Errors
    /// [`VisionError::Json`] for malformed JSON, unknown or missing fields and invalid camera
    /// values (the message names the line and column), [`VisionError::InvalidInput`] for object
    /// points that no case can solve.
    pub fn from_json(text: &str) -> Result<Self> {
        Self::parse(text, "PnP input")
    }

    /// Reads and validates a batch file (see [`PnpBatch::from_json`]).
    ///
    /// # Errors
    /// [`VisionError::Io`] if the file cannot be read; otherwise as [`PnpBatch::from_json`],
    /// with the path in the message.
    pub fn from_path(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| VisionError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, &format!("PnP input file {}", path.display()))
    }

    fn parse(text: &str, context: &str) -> Result<Self> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let file: BatchJson = serde_json::from_str(text).map_err(|source| VisionError::Json {
            context: context.to_owned(),
            source,
        })?;
        Self::checked(
            file.camera,
            file.object_points.into_iter().map(Vector3::from).collect(),
            file.cases
                .into_iter()
                .map(|c| c.image_points.into_iter().map(Vector2::from).collect())
                .collect(),
            &format!("{context}: object_points"),
        )
    }

    /// The camera all cases share.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The object points all cases share.
    pub fn object_points(&self) -> &[Vector3<f64>] {
        &self.object_points
    }

    /// The image points of each case, in case order.
    pub fn cases(&self) -> &[Vec<Vector2<f64>>] {
        &self.cases
    }

    /// Solves every case in order, one outcome per case; a failing case does not stop the
    /// others.
    pub fn solve(&self, solver: &PnpSolver) -> Vec<CaseOutcome> {
        self.cases
            .iter()
            .map(|image| solver.solve(&self.camera, &self.object_points, image))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;
    use proptest::test_runner::{Config, RngSeed};

    use super::*;
    use crate::pnp::PnpParams;
    use crate::pose::Pose;

    /// Twelve non-coplanar points and an exact view of them, as batch JSON with the given cases.
    fn batch_json(cases: &[serde_json::Value]) -> String {
        serde_json::json!({
            "camera": Camera::telephoto_640x480(),
            "object_points": object(),
            "cases": cases,
        })
        .to_string()
    }

    fn object() -> Vec<[f64; 3]> {
        (0..12)
            .map(|i| {
                let f = f64::from(i);
                [
                    (f * 37.0) % 200.0 - 100.0,
                    (f * 53.0) % 160.0 - 80.0,
                    (f * 29.0) % 120.0 - 60.0,
                ]
            })
            .collect()
    }

    fn exact_image() -> Vec<[f64; 2]> {
        let pose = Pose::from_rpy_deg(170.0, 10.0, 5.0, &[20.0, -10.0, 1500.0].into());
        object()
            .iter()
            .map(|&p| {
                Camera::telephoto_640x480()
                    .project(&pose, &p.into())
                    .unwrap()
                    .into()
            })
            .collect()
    }

    #[test]
    fn failing_cases_are_outcomes_in_place_and_the_rest_are_solved() {
        let image = exact_image();
        let text = batch_json(&[
            serde_json::json!({"image_points": image}),
            serde_json::json!({"image_points": &image[..5]}),
            serde_json::json!({"image_points": vec![[320.0, 240.0]; 12]}),
            serde_json::json!({"image_points": image}),
        ]);
        let batch = PnpBatch::from_json(&text).unwrap();
        assert_eq!(batch.cases().len(), 4);
        let solver = PnpParams::default().check().unwrap();
        let outcomes = batch.solve(&solver);
        assert_eq!(outcomes.len(), 4);
        let direct = solver
            .solve(batch.camera(), batch.object_points(), &batch.cases()[0])
            .unwrap();
        assert_eq!(outcomes[0].as_ref().unwrap(), &direct);
        assert_eq!(outcomes[3].as_ref().unwrap(), &direct);
        assert!(
            matches!(
                outcomes[1],
                Err(PnpError::CountMismatch {
                    object: 12,
                    image: 5
                })
            ),
            "{:?}",
            outcomes[1]
        );
        assert!(
            matches!(&outcomes[2], Err(PnpError::Degenerate(m)) if m.contains("image points")),
            "{:?}",
            outcomes[2]
        );
    }

    #[test]
    fn a_utf8_byte_order_mark_is_skipped() {
        let text = batch_json(&[serde_json::json!({"image_points": exact_image()})]);
        let with_bom = format!("\u{feff}{text}");
        assert_eq!(
            PnpBatch::from_json(&with_bom).unwrap(),
            PnpBatch::from_json(&text).unwrap()
        );
    }

    #[test]
    fn object_points_no_case_can_solve_are_refused_at_load() {
        let with_object = |object: serde_json::Value| {
            serde_json::json!({
                "camera": Camera::telephoto_640x480(),
                "object_points": object,
                "cases": [],
            })
            .to_string()
        };
        for (object, needle) in [
            (
                serde_json::json!([[1, 2, 3], [1, 2, 3], [1, 2, 3], [1, 2, 3]]),
                "coincide",
            ),
            (
                serde_json::json!([[0, 0, 0], [1, 1, 1], [2, 2, 2], [3, 3, 3]]),
                "collinear",
            ),
            (
                serde_json::json!([[0, 0, 0], [1, 0, 0], [0, 1, 0]]),
                "at least 4",
            ),
            (
                serde_json::json!([[0, 0, 0], [1e200, 0, 0], [0, 1, 0], [0, 0, 1]]),
                "supported range",
            ),
        ] {
            let err = PnpBatch::from_json(&with_object(object)).unwrap_err();
            let message = err.to_string();
            assert!(matches!(err, VisionError::InvalidInput(_)), "{message}");
            assert!(message.contains("PnP input: object_points: "), "{message}");
            assert!(message.contains(needle), "{message}");
        }
    }

    #[test]
    fn malformed_files_name_what_is_wrong() {
        let image = exact_image();
        for (text, needle) in [
            ("{\"camera\": ".to_owned(), "EOF"),
            (
                batch_json(&[serde_json::json!({"image_points": image, "ids": [1]})]),
                "unknown field `ids`",
            ),
            (
                batch_json(&[]).replace("\"cases\":[]", "\"case\":[]"),
                "unknown field `case`",
            ),
            (
                batch_json(&[]).replace(
                    "\"distortion\":[0.0,0.0,0.0,0.0,0.0]",
                    "\"distortion\":[0,0,0,0,0,0,0,0]",
                ),
                "takes 5 values",
            ),
        ] {
            let message = PnpBatch::from_json(&text).unwrap_err().to_string();
            assert!(message.starts_with("PnP input is not valid: "), "{message}");
            assert!(message.contains(needle), "{message}");
        }
    }

    proptest! {
        #![proptest_config(Config {
            cases: 512,
            rng_seed: RngSeed::Fixed(41),
            failure_persistence: None,
            ..Config::default()
        })]
        /// The reader under arbitrary edits of a valid file: a batch or an error, never a panic;
        /// a batch solves to one outcome per case.
        #[test]
        fn edited_files_give_a_batch_or_an_error(
            edits in prop::collection::vec((any::<prop::sample::Index>(), 0..4usize, any::<char>()), 1..8),
        ) {
            let image = exact_image();
            let mut text: Vec<char> = batch_json(&[
                serde_json::json!({"image_points": image}),
                serde_json::json!({"image_points": &image[..6]}),
            ])
            .chars()
            .collect();
            for (at, op, c) in edits {
                let i = at.index(text.len());
                match op {
                    0 => { text.remove(i); }
                    1 => text.insert(i, c),
                    2 => text[i] = c,
                    _ => text.insert(i, "0123456789e-.,[]{}\"".chars().nth(usize::from(c as u8) % 19).unwrap_or('0')),
                }
            }
            let text: String = text.into_iter().collect();
            if let Ok(batch) = PnpBatch::from_json(&text) {
                let outcomes = batch.solve(&PnpParams::default().check().unwrap());
                prop_assert_eq!(outcomes.len(), batch.cases().len());
            }
        }

        #[test]
        fn arbitrary_text_gives_a_batch_or_an_error(text in any::<String>()) {
            let _ = PnpBatch::from_json(&text);
        }
    }
}
