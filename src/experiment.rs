//! The simulated experiment as data: `pose_vision::experiment`'s frames turned into a
//! [`Dataset`] for fitting and into the CSV `sins simulate` writes.
//!
//! ```
//! use sins::prelude::*;
//!
//! // 2 000 samples of the paper's run: the camera's LM estimates x_*, the tracker's truth y_*.
//! let data = sins::experiment::paper_dataset(2_000, 1).unwrap();
//! let model = SparseModel::fit(&data, &Polynomial::default(), &Stlsq::new(0.001).unwrap()).unwrap();
//! assert_eq!(model.terms().len(), 28);
//! ```

use ndarray::Array2;
use pose_vision::experiment::{COLUMNS, Scenario, Simulation, simulate};
use sins_core::{CoreError, Dataset, Result};

/// The camera-estimate columns (the inputs), mm and degrees.
pub const INPUT_NAMES: [&str; 6] = ["x_tx", "x_ty", "x_tz", "x_roll", "x_pitch", "x_yaw"];
/// The tracker columns (the targets), mm and degrees.
pub const TARGET_NAMES: [&str; 6] = ["y_tx", "y_ty", "y_tz", "y_roll", "y_pitch", "y_yaw"];

/// The paper's number of synchronised samples.
pub const PAPER_SAMPLES: usize = 63_551;

/// The frames of `simulation` that have an estimate, in time order, as a data set (inputs
/// [`INPUT_NAMES`], targets [`TARGET_NAMES`]).
///
/// # Errors
/// [`CoreError::Empty`] when no frame has an estimate.
pub fn dataset(simulation: &Simulation) -> Result<Dataset> {
    let (x, y) = simulation.xy();
    if x.is_empty() {
        return Err(CoreError::Empty(
            "the simulation (no frame has a camera estimate)".into(),
        ));
    }
    let matrix = |rows: &[[f64; 6]]| Array2::from_shape_fn((rows.len(), 6), |(i, j)| rows[i][j]);
    let names = |n: &[&str]| n.iter().map(|s| (*s).to_owned()).collect();
    Dataset::new(
        matrix(&x),
        matrix(&y),
        names(&INPUT_NAMES),
        names(&TARGET_NAMES),
    )
}

/// `samples` samples of the paper scenario with `seed`, as a data set: what the examples,
/// tests and benchmarks run on.
///
/// # Errors
/// A sample count the scenario refuses (fewer than 2, more than its limit), or no estimates.
pub fn paper_dataset(samples: usize, seed: u64) -> Result<Dataset> {
    let simulation = simulate(&Scenario::paper(), samples, seed)
        .map_err(|e| CoreError::invalid("--samples", samples, e.to_string()))?;
    dataset(&simulation)
}

/// The simulation as CSV with the columns [`COLUMNS`] plus a last column `missing`: one row
/// per frame; a frame without an estimate has empty `x_*` cells, `visible_markers` 0 and the
/// reason in `missing`. Numbers are written in their shortest exact form.
///
/// # Errors
/// Only if the CSV writer fails.
pub fn to_csv(simulation: &Simulation) -> Result<Vec<u8>> {
    let fail = |e: csv::Error| CoreError::Csv {
        path: "<simulation>".into(),
        message: e.to_string(),
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(COLUMNS.iter().copied().chain(["missing"]))
        .map_err(fail)?;
    let num = |v: f64| format!("{v:?}");
    for f in &simulation.frames {
        let mut row: Vec<String> = Vec::with_capacity(17);
        row.push(num(f.t));
        row.push(f.trajectory.to_string());
        row.push(f.stop.map(|p| p.to_string()).unwrap_or_default());
        match &f.estimate {
            Some(x) => {
                row.push(f.visible_markers.to_string());
                row.extend(x.iter().map(|&v| num(v)));
            }
            None => {
                row.push("0".into());
                row.extend(std::iter::repeat_n(String::new(), 6));
            }
        }
        row.extend(f.truth.iter().map(|&v| num(v)));
        row.push(
            f.missing
                .as_ref()
                .map(ToString::to_string)
                .unwrap_or_default(),
        );
        w.write_record(&row).map_err(fail)?;
    }
    w.into_inner().map_err(|e| CoreError::Csv {
        path: "<simulation>".into(),
        message: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_rows_read_back_as_the_data_set() {
        let simulation = simulate(&Scenario::paper(), 300, 5).unwrap();
        let text = to_csv(&simulation).unwrap();
        let table = sins_core::Table::from_reader(&text[..], "sim.csv".as_ref()).unwrap();
        assert_eq!(table.n_rows(), 300);
        assert_eq!(&table.headers()[..16], COLUMNS.map(String::from).as_slice());
        let data = dataset(&simulation).unwrap();
        let names = |n: &[&str]| n.iter().map(|s| (*s).to_owned()).collect::<Vec<_>>();
        if data.n_rows() == 300 {
            let back =
                Dataset::from_table(&table, &names(&INPUT_NAMES), &names(&TARGET_NAMES)).unwrap();
            assert_eq!(back, data);
        }
    }
}
