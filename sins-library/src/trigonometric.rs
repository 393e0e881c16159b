//! Trigonometric libraries: sin(k·x) and cos(k·x) of every input, k = 1..K.

use serde::{Deserialize, Serialize};
use sins_core::angles::is_angle_name;
use sins_core::{CoreError, Library, Result, Term};

use crate::LibraryConfig;

/// The largest number of harmonics accepted.
pub const MAX_HARMONICS: u32 = 100;

/// sin(k·x_i) and cos(k·x_i) for every input i and k = 1..=`harmonics`, input by input:
/// `sin(a), cos(a), sin(2*a), cos(2*a), sin(b), …`.
///
/// Inputs listed in `angle_inputs` are angles in degrees: their terms convert to radians
/// inside (`sin(x_roll)` is the sine of the roll angle); the other inputs are taken as radians.
///
/// ```
/// use sins_core::Library;
/// use sins_library::Trigonometric;
/// let names: Vec<String> = ["x_tx", "x_roll"].iter().map(|s| s.to_string()).collect();
/// let lib = Trigonometric::with_angle_names(2, &names).unwrap();
/// assert_eq!(lib.angle_inputs, [1]);
/// let shown: Vec<String> = lib.terms(2).unwrap().iter().map(|t| t.name(&names)).collect();
/// assert_eq!(shown[4..], ["sin(x_roll)", "cos(x_roll)", "sin(2*x_roll)", "cos(2*x_roll)"]);
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Trigonometric {
    /// The highest harmonic K, 1 ..= [`MAX_HARMONICS`].
    pub harmonics: u32,
    /// Indices of the inputs that are angles in degrees, increasing.
    #[serde(default)]
    pub angle_inputs: Vec<usize>,
}

impl Trigonometric {
    /// Harmonics 1..=`harmonics` of inputs all taken as radians.
    ///
    /// # Errors
    /// `harmonics` outside 1 ..= [`MAX_HARMONICS`].
    pub fn new(harmonics: u32) -> Result<Self> {
        let t = Self {
            harmonics,
            angle_inputs: Vec::new(),
        };
        t.check(None)?;
        Ok(t)
    }

    /// Harmonics 1..=`harmonics`, the inputs whose names [`is_angle_name`] recognises taken as
    /// degrees.
    ///
    /// # Errors
    /// As [`Trigonometric::new`].
    pub fn with_angle_names(harmonics: u32, input_names: &[String]) -> Result<Self> {
        Ok(Self::new(harmonics)?.angles(
            (0..input_names.len())
                .filter(|&i| is_angle_name(&input_names[i]))
                .collect(),
        ))
    }

    /// The same library with `angle_inputs` as the inputs in degrees.
    #[must_use]
    pub fn angles(mut self, mut angle_inputs: Vec<usize>) -> Self {
        angle_inputs.sort_unstable();
        angle_inputs.dedup();
        self.angle_inputs = angle_inputs;
        self
    }

    /// The number of terms for `n_inputs` inputs.
    pub(crate) fn count(&self, n_inputs: usize) -> u128 {
        2 * u128::from(self.harmonics) * n_inputs as u128
    }

    pub(crate) fn check(&self, n_inputs: Option<usize>) -> Result<()> {
        if !(1..=MAX_HARMONICS).contains(&self.harmonics) {
            return Err(CoreError::invalid(
                "harmonics",
                self.harmonics,
                format!("the number of harmonics must be between 1 and {MAX_HARMONICS}"),
            ));
        }
        match (
            n_inputs,
            self.angle_inputs.iter().find(|&&i| Some(i) >= n_inputs),
        ) {
            (Some(n), Some(i)) => Err(CoreError::invalid(
                "angle_inputs",
                i,
                format!(
                    "an angle input must be one of the {n} inputs (0 to {})",
                    n.saturating_sub(1)
                ),
            )),
            _ => Ok(()),
        }
    }
}

impl Library for Trigonometric {
    fn terms(&self, n_inputs: usize) -> Result<Vec<Term>> {
        self.check(Some(n_inputs))?;
        crate::canonical::check_count(self.count(n_inputs), "trigonometric")?;
        let mut terms = Vec::new();
        for input in 0..n_inputs {
            let degrees = self.angle_inputs.binary_search(&input).is_ok();
            for k in 1..=self.harmonics {
                let frequency = f64::from(k);
                terms.push(Term::Sin {
                    input,
                    frequency,
                    degrees,
                });
                terms.push(Term::Cos {
                    input,
                    frequency,
                    degrees,
                });
            }
        }
        Ok(terms)
    }

    fn describe(&self) -> String {
        format!(
            "trigonometric(harmonics={}, angle_inputs={:?})",
            self.harmonics, self.angle_inputs
        )
    }

    fn config(&self) -> serde_json::Value {
        LibraryConfig::Trigonometric(self.clone()).to_value()
    }
}
