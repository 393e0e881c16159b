//! The simulated data set and its summaries.

use std::collections::BTreeMap;

use serde::Serialize;

use super::Frame;
use crate::error::{Result, VisionError};
use crate::experiment::stats::AxisErrors;

/// The simulated data set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Simulation {
    /// The seed it was made with.
    pub seed: u64,
    /// Whether the markers were found in rendered images (the image path) rather than
    /// projected.
    pub rendered: bool,
    /// One frame per synchronised sample, in time order.
    pub frames: Vec<Frame>,
}

impl Simulation {
    /// The frames with an estimate and their rows `(frame, x, y)`: the data set.
    pub fn rows(&self) -> impl Iterator<Item = (&Frame, &[f64; 6], &[f64; 6])> {
        self.frames
            .iter()
            .filter_map(|f| f.estimate.as_ref().map(|x| (f, x, &f.truth)))
    }

    /// The data set as two arrays, x and y, one entry per frame with an estimate.
    pub fn xy(&self) -> (Vec<[f64; 6]>, Vec<[f64; 6]>) {
        self.rows().map(|(_, x, y)| (*x, *y)).unzip()
    }

    /// Frames without an estimate, counted by [`Missing::kind`](super::Missing::kind).
    pub fn missing_counts(&self) -> BTreeMap<&'static str, usize> {
        let mut counts = BTreeMap::new();
        for m in self.frames.iter().filter_map(|f| f.missing.as_ref()) {
            *counts.entry(m.kind()).or_insert(0) += 1;
        }
        counts
    }

    /// The camera's error `|x − y|` per axis over every row.
    pub fn errors(&self) -> AxisErrors {
        AxisErrors::between(self.rows().map(|(_, x, y)| (x, y)))
    }

    /// The camera's error over the validation rows of a time-series split that trains on the
    /// first `floor(train_fraction · m)` of the `m` rows (as the paper's tables do).
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] (`train_fraction`) outside (0, 1).
    pub fn validation_errors(&self, train_fraction: f64) -> Result<AxisErrors> {
        if !(train_fraction > 0.0 && train_fraction < 1.0) {
            return Err(VisionError::invalid(
                "train_fraction",
                train_fraction,
                "a fraction in (0, 1)",
            ));
        }
        let m = self.rows().count();
        let train = (train_fraction * m as f64).floor() as usize;
        Ok(AxisErrors::between(
            self.rows().skip(train).map(|(_, x, y)| (x, y)),
        ))
    }
}
