//! The angle statistics of a fit's training rows, summed over rows that arrive in runs (the
//! chunks of a streamed file): the circular means the columns are unwrapped about, their
//! ranges, and the [`AngleDiagnostic`]s.

use ndarray::ArrayView2;

use super::{AngleCentre, AngleDiagnostic, AngleTransform, CircularSum, ColumnSums};

/// One angle column's sums.
#[derive(Debug, Clone)]
struct Column {
    /// Its index among the inputs (or the targets).
    index: usize,
    name: String,
    sum: CircularSum,
    min: f64,
    max: f64,
    diagnostics: ColumnSums,
}

impl Column {
    fn push(&mut self, m: ArrayView2<'_, f64>) {
        let values = m.column(self.index);
        for &x in values {
            self.sum.add(x);
            (self.min, self.max) = (self.min.min(x), self.max.max(x));
        }
        self.diagnostics.push(values);
    }

    fn centre(&self) -> AngleCentre {
        AngleCentre {
            column: self.name.clone(),
            centre: self.sum.mean().unwrap_or(0.0),
        }
    }

    /// Whether unwrapping about `centre` leaves every value pushed as it is: all of them lie in
    /// (centre − 180, centre + 180], which the smallest and largest decide (a difference of
    /// floats is monotonic in each).
    fn stays(&self, centre: f64) -> bool {
        // No value pushed leaves min > max.
        self.min > self.max || (self.min - centre > -180.0 && self.max - centre <= 180.0)
    }
}

/// The circular sums, ranges and diagnostics of the angle columns of the inputs and targets,
/// over rows pushed in order a run at a time.
///
/// Pushed the training rows in order, [`AngleSums::transform`] is the transform an in-memory
/// fit of those rows finds (the same sums in the same order, bit for bit). A streamed fit sums
/// its rows raw while it accumulates their normal equations; when
/// [`AngleSums::unwraps_nothing`] then holds, those sums are the unwrapped rows' and no second
/// pass is needed.
#[derive(Debug, Clone)]
pub struct AngleSums {
    inputs: Vec<Column>,
    targets: Vec<Column>,
}

impl AngleSums {
    /// Empty sums for the inputs and targets named `inputs` and `targets`, flagged as angles by
    /// `input_angles` and `target_angles`. With `centres` (a transform found on the same rows),
    /// the diagnostics count the values those centres move; without, only gimbal lock is
    /// checked (right when no value moves, see [`AngleSums::unwraps_nothing`]).
    pub fn new(
        inputs: &[String],
        input_angles: &[bool],
        targets: &[String],
        target_angles: &[bool],
        centres: Option<&AngleTransform>,
    ) -> Self {
        let columns = |names: &[String], flags: &[bool], known: Option<&[AngleCentre]>| {
            names
                .iter()
                .zip(flags)
                .enumerate()
                .filter(|(_, (_, is_angle))| **is_angle)
                .map(|(index, (name, _))| {
                    let centre = known
                        .and_then(|k| k.iter().find(|c| c.column == *name))
                        .map(|c| c.centre);
                    Column {
                        index,
                        name: name.clone(),
                        sum: CircularSum::default(),
                        min: f64::INFINITY,
                        max: f64::NEG_INFINITY,
                        diagnostics: ColumnSums::new(name, centre),
                    }
                })
                .collect()
        };
        Self {
            inputs: columns(inputs, input_angles, centres.map(|t| t.inputs.as_slice())),
            targets: columns(
                targets,
                target_angles,
                centres.map(|t| t.targets.as_slice()),
            ),
        }
    }

    /// Whether there is no angle column.
    pub fn is_empty(&self) -> bool {
        self.inputs.is_empty() && self.targets.is_empty()
    }

    /// Adds the next rows: inputs `x` and targets `y`, raw (as read).
    pub fn push(&mut self, x: ArrayView2<'_, f64>, y: ArrayView2<'_, f64>) {
        for c in &mut self.inputs {
            c.push(x);
        }
        for c in &mut self.targets {
            c.push(y);
        }
    }

    /// The centres at the circular means of the rows pushed.
    pub fn transform(&self) -> AngleTransform {
        AngleTransform {
            inputs: self.inputs.iter().map(Column::centre).collect(),
            targets: self.targets.iter().map(Column::centre).collect(),
        }
    }

    /// Whether unwrapping the rows pushed about `transform`'s centres leaves every value as it
    /// is.
    pub fn unwraps_nothing(&self, transform: &AngleTransform) -> bool {
        let stays = |columns: &[Column], centres: &[AngleCentre]| {
            columns
                .iter()
                .zip(centres)
                .all(|(c, centre)| c.stays(centre.centre))
        };
        stays(&self.inputs, &transform.inputs) && stays(&self.targets, &transform.targets)
    }

    /// What the rows pushed tell the user, as [`AngleTransform::diagnostics`] orders them:
    /// inputs first, then targets, each in column order.
    pub fn diagnostics(&self) -> Vec<AngleDiagnostic> {
        self.inputs
            .iter()
            .chain(&self.targets)
            .flat_map(|c| c.diagnostics.finish())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Dataset;
    use crate::angles::{AngleColumns, unwrap_angles, wrap};
    use ndarray::{Array2, Axis, s};

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    /// The sums of `x` and `y` pushed in runs of `run` rows.
    fn sums(d: &Dataset, run: usize, centres: Option<&AngleTransform>) -> AngleSums {
        let mut sums = AngleSums::new(
            d.input_names(),
            d.input_angles(),
            d.target_names(),
            d.target_angles(),
            centres,
        );
        for start in (0..d.n_rows()).step_by(run) {
            let end = (start + run).min(d.n_rows());
            sums.push(
                d.inputs().slice(s![start..end, ..]),
                d.targets().slice(s![start..end, ..]),
            );
        }
        sums
    }

    #[test]
    fn sums_in_runs_give_the_centres_and_diagnostics_of_all_rows() {
        let m = 1000;
        // A roll circling 180° (it crosses), a pitch near gimbal lock, a plain column.
        let x = Array2::from_shape_fn((m, 3), |(i, j)| match j {
            0 => wrap(178.0 + 5.0 * (i as f64 * 0.1).sin()),
            1 => 88.0 - (i % 7) as f64,
            _ => i as f64,
        });
        let y = x.column(0).to_owned().insert_axis(Axis(1));
        let d = Dataset::new(
            x,
            y,
            names(&["x_roll", "x_pitch", "x_tx"]),
            names(&["y_roll"]),
        )
        .unwrap()
        .with_angles(&AngleColumns::ByName)
        .unwrap();
        let whole = unwrap_angles(&d, 0..m).unwrap();
        let raw = sums(&d, 333, None);
        assert_eq!(raw.transform(), whole.transform);
        assert!(!raw.unwraps_nothing(&raw.transform()));
        let again = sums(&d, 333, Some(&whole.transform));
        assert_eq!(again.diagnostics(), whole.diagnostics);
        // Values that do not cross: nothing moves, and the raw pass's gimbal lock is the same.
        let x = Array2::from_shape_fn((m, 2), |(i, j)| match j {
            0 => 5.0 * (i as f64 * 0.1).sin(),
            _ => -88.0 + (i % 7) as f64,
        });
        let y = x.column(0).to_owned().insert_axis(Axis(1));
        let calm = Dataset::new(x, y, names(&["x_roll", "x_pitch"]), names(&["y_roll"]))
            .unwrap()
            .with_angles(&AngleColumns::ByName)
            .unwrap();
        let whole = unwrap_angles(&calm, 0..m).unwrap();
        let raw = sums(&calm, 100, None);
        assert!(raw.unwraps_nothing(&raw.transform()));
        assert_eq!(raw.diagnostics(), whole.diagnostics);
    }
}
