//! The SINS model `sins pose --model` applies: its inputs and targets matched to the six pose
//! values `[tx, ty, tz, roll, pitch, yaw]` by name where the names say which is which, else in
//! order.

use std::path::Path;

use ndarray::Array2;
use serde::Serialize;
use sins_core::SparseModel;
use sins_core::angles::{POSE_VALUES, pose_component};

use super::CliError;

/// A model checked to map the 6-vector pose to a 6-vector pose.
pub struct PoseCorrection {
    model: SparseModel,
    /// The pose value each model input takes (an index into `[tx, ty, tz, roll, pitch, yaw]`).
    input_values: [usize; 6],
    /// The pose value each model target predicts.
    target_values: [usize; 6],
}

/// The corrected pose of one frame.
#[derive(Debug, Serialize)]
pub struct Corrected {
    pub position_mm: [f64; 3],
    pub rpy_deg: [f64; 3],
}

impl PoseCorrection {
    /// Reads the model at `path` and matches its columns to the pose values.
    ///
    /// # Errors
    /// An unreadable model, one without 6 inputs and 6 targets, or one whose names mark the
    /// pose values but not each of them once.
    pub fn load(path: &Path) -> Result<Self, CliError> {
        let model = SparseModel::load(path)?;
        let (n, k) = (model.inputs().len(), model.targets().len());
        if (n, k) != (6, 6) {
            return Err(CliError::Invalid(format!(
                "--model {} maps {n} inputs to {k} targets; a pose correction maps the 6 values \
                 [tx, ty, tz, roll, pitch, yaw] to 6",
                path.display()
            )));
        }
        let input_values = matched("inputs", model.inputs(), path)?;
        let target_values = matched("targets", model.targets(), path)?;
        Ok(Self {
            model,
            input_values,
            target_values,
        })
    }

    /// The model's prediction for the pose `[tx, ty, tz, roll, pitch, yaw]`.
    pub fn correct(&self, pose: [f64; 6]) -> Result<Corrected, String> {
        let x = Array2::from_shape_fn((1, 6), |(_, i)| pose[self.input_values[i]]);
        let y = self.model.predict(x.view()).map_err(|e| e.to_string())?;
        let mut out = [0.0; 6];
        for (j, &value) in self.target_values.iter().enumerate() {
            out[value] = y[(0, j)];
        }
        Ok(Corrected {
            position_mm: [out[0], out[1], out[2]],
            rpy_deg: [out[3], out[4], out[5]],
        })
    }
}

/// Which pose value each of the six `names` holds: by name when every name marks one
/// ([`pose_component`]: `x_tx`, `y_yaw`), each once; in order when none does.
fn matched(what: &str, names: &[String], path: &Path) -> Result<[usize; 6], CliError> {
    let marked: Vec<Option<usize>> = names.iter().map(|n| pose_component(n)).collect();
    if marked.iter().all(Option::is_none) {
        return Ok([0, 1, 2, 3, 4, 5]);
    }
    let mut values = [0; 6];
    let mut seen = [false; 6];
    for (i, (name, value)) in names.iter().zip(&marked).enumerate() {
        let problem = match value {
            None => format!("{name:?} names none of them"),
            Some(v) if seen[*v] => format!("{} is named twice", POSE_VALUES[*v]),
            Some(v) => {
                seen[*v] = true;
                values[i] = *v;
                continue;
            }
        };
        return Err(CliError::Invalid(format!(
            "--model {}: its {what} ({}) must name the pose values tx, ty, tz, roll, pitch and \
             yaw once each (as x_tx … x_yaw do), or none of them to be taken in that order; \
             {problem}",
            path.display(),
            names.join(", ")
        )));
    }
    Ok(values)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(list: &str) -> Vec<String> {
        list.split(',').map(String::from).collect()
    }

    #[test]
    fn columns_are_matched_by_name_or_in_order() {
        let path = Path::new("m.json");
        let reversed = matched(
            "inputs",
            &names("x_yaw,x_pitch,x_roll,x_tz,x_ty,x_tx"),
            path,
        );
        assert_eq!(reversed.unwrap(), [5, 4, 3, 2, 1, 0]);
        let plain = matched("inputs", &names("a,b,c,d,e,f"), path).unwrap();
        assert_eq!(plain, [0, 1, 2, 3, 4, 5]);
        let e = matched(
            "targets",
            &names("y_tx,y_tx,y_tz,y_roll,y_pitch,y_yaw"),
            path,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("its targets") && e.contains("tx is named twice"),
            "{e}"
        );
        let e = matched(
            "inputs",
            &names("x_tx,x_ty,x_tz,x_roll,x_pitch,speed"),
            path,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("\"speed\" names none of them"), "{e}");
    }
}
