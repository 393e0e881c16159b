//! The one error type of `pose-vision`.
//!
//! Every message says what is wrong and how to fix it, so the CLI can print it as is.

use std::path::PathBuf;

/// Everything `pose-vision` can fail with.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum VisionError {
    /// Camera intrinsics that cannot describe a real camera.
    #[error("invalid camera: {0}")]
    InvalidCamera(String),

    /// A camera-target design that cannot be built.
    #[error("invalid target design: {0}")]
    InvalidTarget(String),

    /// Roll and yaw are not separable because pitch is (almost) ±90°.
    #[error(
        "gimbal lock: pitch {pitch_deg:.6}° is within {tolerance_deg}° of ±90°, so roll and yaw \
         are not separable; use the rotation matrix, quaternion or Rodrigues vector instead"
    )]
    GimbalLock {
        /// The pitch angle found, in degrees.
        pitch_deg: f64,
        /// The tolerance used, in degrees.
        tolerance_deg: f64,
    },

    /// A point at or behind the camera's image plane cannot be projected.
    #[error(
        "point is not in front of the camera (depth z = {z} in the camera frame); only points \
         with z > 0 can be projected — check the pose convention p_cam = R·p_obj + t"
    )]
    BehindCamera {
        /// Depth of the point in the camera frame (units of the object points).
        z: f64,
    },

    /// Iterative undistortion did not reach its tolerance.
    #[error(
        "undistortion did not converge for normalised point ({x}, {y}): residual {residual:e} \
         after {iterations} iterations; the point is probably outside the region where the \
         distortion model is invertible (check the distortion coefficients)"
    )]
    UndistortNotConverged {
        /// Distorted normalised x coordinate.
        x: f64,
        /// Distorted normalised y coordinate.
        y: f64,
        /// Remaining residual ‖distort(x̂) − x_d‖.
        residual: f64,
        /// Iterations performed.
        iterations: usize,
    },

    /// A parameter or argument outside its valid range.
    #[error("invalid input: {0}")]
    InvalidInput(String),

    /// A named parameter outside its valid range; `name` is the field as a scenario file spells
    /// it (`duration_s`, `orientation.amplitude_deg[1]`), so a caller can point at it.
    #[error("invalid parameter {name} = {value}: {expected}")]
    InvalidParameter {
        /// The parameter's field path.
        name: String,
        /// The value given.
        value: String,
        /// What is allowed.
        expected: String,
    },

    /// A field of a scenario (a path such as `detection` or `target`) that another part of the
    /// crate rejected, with that part's own error.
    #[error("invalid scenario field {field}: {source}")]
    Field {
        /// The field's path in the scenario file.
        field: String,
        /// Why it was rejected.
        source: Box<VisionError>,
    },

    /// Input whose geometry does not determine the answer (e.g. collinear points).
    #[error("degenerate configuration: {0}")]
    Degenerate(String),

    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },

    /// JSON that does not have the expected shape or values.
    #[error("{context} is not valid: {}", plain_json_error(source))]
    Json {
        /// What was being parsed (a path or a description).
        context: String,
        /// The parser's error, which names the line and column.
        source: serde_json::Error,
    },
}

/// The JSON parser's message with Rust's type names in the words of a file's author:
/// `expected usize` reads `expected a whole number (0 or more)`, `expected struct ErrorSources`
/// `expected an object`.
fn plain_json_error(source: &serde_json::Error) -> String {
    const WORDS: [(&str, &str); 8] = [
        ("expected usize", "expected a whole number (0 or more)"),
        ("expected u64", "expected a whole number (0 or more)"),
        ("expected u32", "expected a whole number (0 or more)"),
        ("expected u8", "expected a whole number from 0 to 255"),
        ("expected i64", "expected a whole number"),
        ("expected i32", "expected a whole number"),
        ("expected f64", "expected a number"),
        ("expected f32", "expected a number"),
    ];
    let text = source.to_string();
    let text = WORDS
        .iter()
        .fold(text, |t, (rust, plain)| replace_word(&t, rust, plain));
    match text.find("expected struct ") {
        Some(at) => {
            let rest = &text[at + "expected struct ".len()..];
            let end = rest
                .find(|c: char| !c.is_alphanumeric() && c != '_')
                .unwrap_or(rest.len());
            format!("{}expected an object{}", &text[..at], &rest[end..])
        }
        None => text,
    }
}

/// `text` with `word` replaced where it is not the start of a longer word (`u8` in `u80`).
fn replace_word(text: &str, word: &str, by: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(at) = rest.find(word) {
        let after = &rest[at + word.len()..];
        out.push_str(&rest[..at]);
        if after.starts_with(|c: char| c.is_alphanumeric()) {
            out.push_str(word);
        } else {
            out.push_str(by);
        }
        rest = after;
    }
    out.push_str(rest);
    out
}

impl VisionError {
    /// Shorthand for [`VisionError::InvalidParameter`].
    pub fn invalid(
        name: impl Into<String>,
        value: impl ToString,
        expected: impl Into<String>,
    ) -> Self {
        Self::InvalidParameter {
            name: name.into(),
            value: sins_core::numbers::brief_text(value.to_string()),
            expected: expected.into(),
        }
    }
}

impl VisionError {
    /// The error as seen from the enclosing structure `parent`: an
    /// [`InvalidParameter`](VisionError::InvalidParameter) or [`Field`](VisionError::Field)
    /// gets `parent.` in front of its field path (`box_min_mm[0]` →
    /// `trajectory.box_min_mm[0]`), any other error becomes a [`Field`](VisionError::Field)
    /// error of `parent`, so every scenario error names where in the file it is.
    pub fn within(self, parent: &str) -> Self {
        match self {
            Self::InvalidParameter {
                name,
                value,
                expected,
            } => Self::InvalidParameter {
                name: format!("{parent}.{name}"),
                value,
                expected,
            },
            Self::Field { field, source } => Self::Field {
                field: format!("{parent}.{field}"),
                source,
            },
            other => Self::Field {
                field: parent.to_owned(),
                source: Box::new(other),
            },
        }
    }
}

/// `Result` with [`VisionError`].
pub type Result<T, E = VisionError> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_errors_speak_of_numbers_and_objects_not_rust_types() {
        #[derive(Debug, serde::Deserialize)]
        #[allow(dead_code)]
        struct Inner {
            a: usize,
        }
        #[derive(Debug, serde::Deserialize)]
        #[allow(dead_code)]
        struct Outer {
            inner: Inner,
            x: f64,
        }
        let message = |text: &str| {
            let source = serde_json::from_str::<Outer>(text).unwrap_err();
            VisionError::Json {
                context: "f.json".into(),
                source,
            }
            .to_string()
        };
        let e = message(r#"{"inner": null, "x": 1}"#);
        assert!(e.contains("invalid type: null, expected an object"), "{e}");
        let e = message(r#"{"inner": {"a": "100"}, "x": 1}"#);
        assert!(e.contains("expected a whole number (0 or more)"), "{e}");
        let e = message(r#"{"inner": {"a": 1}, "x": "one"}"#);
        assert!(e.contains("expected a number"), "{e}");
    }
}
