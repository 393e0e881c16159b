//! Angle columns (degrees): recognition by name, wrapping to (−180°, 180°], circular means,
//! and the transform a model applies so that a series crossing ±180° is fitted as one
//! continuous series.
//!
//! A fit unwraps every angle column of its training rows about that column's circular mean c:
//! each value x becomes the representative of x (mod 360°) in (c − 180°, c + 180°], so roll
//! values 179°, −179°, 178° are fitted as 179°, 181°, 178°. The centres are stored in the model
//! ([`AngleTransform`]); a prediction unwraps its inputs about the same centres and wraps its
//! angle targets back to (−180°, 180°]. Errors on angle targets are wrapped differences
//! ([`angle_difference`]): 179° against −179° is 2°, not 358°.
//!
//! Values that are already within 180° of their centre are left bit for bit as they are, so
//! data that do not cross ±180° are fitted exactly as without the transform.

use std::borrow::Cow;
use std::ops::Range;

use ndarray::{
    Array2, ArrayView1, ArrayView2, ArrayViewMut2, Axis, CowArray, Ix2, ShapeBuilder, s,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::dataset::Dataset;
use crate::error::{CoreError, Result};

mod circular;
mod diagnostic;
mod pose_names;
mod sums;

pub use circular::{
    CircularSum, abs_error, angle_difference, circular_mean, sin_cos_degrees, unwrap_about, wrap,
};
use diagnostic::column_diagnostics;
pub use diagnostic::{AngleDiagnostic, ColumnSums};
pub use pose_names::{POSE_VALUES, pose_component};
pub use sums::AngleSums;

/// The name parts that mark an angle column.
const ANGLE_PARTS: [&str; 6] = ["roll", "pitch", "yaw", "rx", "ry", "rz"];

/// The name parts that mark a pitch column: the rotation about Y, the middle one of the Z-Y-X
/// Tait–Bryan angles, whose ±90° is gimbal lock.
const PITCH_PARTS: [&str; 2] = ["pitch", "ry"];

/// How close to ±90° (degrees) a pitch may come before a fit reports gimbal lock.
pub const GIMBAL_LOCK_MARGIN: f64 = 5.0;

/// Whether `name` has one of `parts` as a part: the name split at every character that is not
/// a letter or digit, compared without regard to ASCII case.
fn has_part(name: &str, parts: &[&str]) -> bool {
    name.split(|c: char| !c.is_alphanumeric())
        .any(|part| parts.iter().any(|p| part.eq_ignore_ascii_case(p)))
}

/// Whether a column of this name is an angle by its name: one of its parts (split at every
/// character that is not a letter or digit, case ignored) is `roll`, `pitch`, `yaw`, `rx`, `ry`
/// or `rz`. `x_roll`, `y_rz`, `Pitch` and `cam.yaw` are; `troll`, `x_tx` and `xroll` are not.
pub fn is_angle_name(name: &str) -> bool {
    has_part(name, &ANGLE_PARTS)
}

/// Whether an angle column of this name is a pitch (by name, as [`is_angle_name`]: a part
/// `pitch` or `ry`): the angle whose ±90° is the gimbal lock of Z-Y-X Tait–Bryan angles.
pub fn is_pitch_name(name: &str) -> bool {
    has_part(name, &PITCH_PARTS)
}

/// Which columns of a data set are angles (degrees).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum AngleColumns {
    /// Every input and target column whose name marks an angle ([`is_angle_name`]).
    ByName,
    /// No column is an angle: values are fitted and compared as plain numbers.
    None,
    /// Exactly these columns, each an input or a target.
    Named(Vec<String>),
}

impl AngleColumns {
    /// Whether the column `name` is an angle under this declaration.
    ///
    /// ```
    /// use sins_core::angles::AngleColumns;
    /// assert!(AngleColumns::ByName.is_angle("x_roll"));
    /// assert!(!AngleColumns::None.is_angle("x_roll"));
    /// assert!(AngleColumns::Named(vec!["theta".into()]).is_angle("theta"));
    /// ```
    pub fn is_angle(&self, name: &str) -> bool {
        match self {
            Self::ByName => is_angle_name(name),
            Self::None => false,
            Self::Named(names) => names.iter().any(|n| n == name),
        }
    }
}

/// One angle column and the centre its values are unwrapped about.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AngleCentre {
    /// The column's name.
    pub column: String,
    /// The circular mean of the column's training values, degrees in (−180, 180] (0 when the
    /// values have no mean direction).
    pub centre: f64,
}

/// The centres a model unwraps its angle inputs and targets about, as stored in the model file
/// (`"angles": {"inputs": [{"column": "x_roll", "centre": 179.2}], "targets": […]}`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct AngleTransform {
    #[serde(default)]
    inputs: Vec<AngleCentre>,
    #[serde(default)]
    targets: Vec<AngleCentre>,
}

impl AngleTransform {
    /// Centres at the circular means of the angle columns of `data` (all its rows).
    pub fn fit(data: &Dataset) -> Self {
        Self::fit_rows(data, 0..data.n_rows())
    }

    /// Centres at the circular means of the angle columns over `rows` of `data`, read in place.
    /// The columns' means are independent, so they are taken in parallel (each one's sum in row
    /// order, as [`circular_mean`]): the sines and cosines of the paper's six angle columns were
    /// most of a fit's preparation, on one core.
    fn fit_rows(data: &Dataset, rows: Range<usize>) -> Self {
        let inputs = angle_columns(data.inputs(), data.input_names(), data.input_angles());
        let n_inputs = inputs.len();
        let columns: Vec<_> = inputs
            .into_iter()
            .chain(angle_columns(
                data.targets(),
                data.target_names(),
                data.target_angles(),
            ))
            .collect();
        let mut centres: Vec<AngleCentre> = columns
            .into_par_iter()
            .map(|(col, name)| AngleCentre {
                column: name.clone(),
                centre: {
                    let values = col.slice_move(s![rows.clone()]);
                    let mut sum = CircularSum::default();
                    match values.as_slice() {
                        Some(contiguous) => sum.add_all(contiguous),
                        None => values.iter().for_each(|&x| sum.add(x)),
                    }
                    sum.mean().unwrap_or(0.0)
                },
            })
            .collect();
        let targets = centres.split_off(n_inputs);
        Self {
            inputs: centres,
            targets,
        }
    }

    /// Whether no column is an angle (the transform changes nothing).
    pub fn is_empty(&self) -> bool {
        self.inputs.is_empty() && self.targets.is_empty()
    }

    /// The angle inputs and their centres, in input order.
    pub fn inputs(&self) -> &[AngleCentre] {
        &self.inputs
    }

    /// The angle targets and their centres, in target order.
    pub fn targets(&self) -> &[AngleCentre] {
        &self.targets
    }

    /// Checks the transform against a model's columns: every column named once, in the order
    /// of `inputs` (or `targets`), and every centre finite.
    ///
    /// # Errors
    /// A message naming the column at fault.
    pub fn check(&self, inputs: &[String], targets: &[String]) -> Result<(), String> {
        for (centres, names, what) in [
            (&self.inputs, inputs, "inputs"),
            (&self.targets, targets, "targets"),
        ] {
            if positions(centres, names).is_none() {
                return Err(format!(
                    "every column of angles.{what} must be one of the model's {what}, named \
                     once, in their order"
                ));
            }
            if let Some(c) = centres.iter().find(|c| !c.centre.is_finite()) {
                return Err(format!(
                    "the centre of angle column \"{}\" is {}, not a finite number of degrees",
                    c.column, c.centre
                ));
            }
        }
        Ok(())
    }

    /// The inputs `x` (columns named `names`) with the angle columns unwrapped about their
    /// centres; borrowed when no value moves.
    pub fn unwrap_inputs<'a>(
        &self,
        x: ArrayView2<'a, f64>,
        names: &[String],
    ) -> CowArray<'a, f64, Ix2> {
        unwrap_columns(&self.inputs, x, names)
    }

    /// The targets `y` (columns named `names`) with the angle columns unwrapped about their
    /// centres; borrowed when no value moves.
    pub fn unwrap_targets<'a>(
        &self,
        y: ArrayView2<'a, f64>,
        names: &[String],
    ) -> CowArray<'a, f64, Ix2> {
        unwrap_columns(&self.targets, y, names)
    }

    /// Wraps the angle target columns of `y` (predictions, columns named `names`) back to
    /// (−180°, 180°].
    pub fn wrap_back(&self, mut y: ArrayViewMut2<'_, f64>, names: &[String]) {
        for (j, _) in positions(&self.targets, names).unwrap_or_default() {
            y.column_mut(j).mapv_inplace(wrap);
        }
    }

    /// `data` with its angle columns unwrapped about these centres (names and angle flags
    /// kept); borrowed when no value moves.
    pub fn unwrap_dataset<'a>(&self, data: &'a Dataset) -> Cow<'a, Dataset> {
        let x = self.unwrap_inputs(data.inputs(), data.input_names());
        let y = self.unwrap_targets(data.targets(), data.target_names());
        if x.is_view() && y.is_view() {
            Cow::Borrowed(data)
        } else {
            Cow::Owned(data.with_values(x.into_owned(), y.into_owned()))
        }
    }

    /// What a fit on `data` with these centres should tell its user: angle columns whose values
    /// lie more than 180° from their centre (the data cross ±180°), and pitch columns (by name,
    /// [`is_pitch_name`]) within [`GIMBAL_LOCK_MARGIN`] of ±90°. Inputs first, then targets,
    /// each in column order.
    pub fn diagnostics(&self, data: &Dataset) -> Vec<AngleDiagnostic> {
        self.diagnostics_rows(data, 0..data.n_rows())
    }

    /// [`AngleTransform::diagnostics`] of `rows` of `data`, read in place.
    /// The columns are independent, so they are checked in parallel (like their centres).
    fn diagnostics_rows(&self, data: &Dataset, rows: Range<usize>) -> Vec<AngleDiagnostic> {
        let mut columns = Vec::new();
        for (centres, m, names) in [
            (&self.inputs, data.inputs(), data.input_names()),
            (&self.targets, data.targets(), data.target_names()),
        ] {
            for (j, centre) in positions(centres, names).unwrap_or_default() {
                columns.push((&names[j], centre, m.slice_move(s![rows.clone(), j])));
            }
        }
        let per_column: Vec<Vec<AngleDiagnostic>> = columns
            .into_par_iter()
            .map(|(name, centre, values)| column_diagnostics(name, centre, values))
            .collect();
        per_column.into_iter().flatten().collect()
    }
}

/// The column index and centre of every entry of `centres`, or `None` when one is not in
/// `names`, is repeated, or is out of order.
fn positions(centres: &[AngleCentre], names: &[String]) -> Option<Vec<(usize, f64)>> {
    let mut next = 0;
    centres
        .iter()
        .map(|c| {
            let j = next + names.get(next..)?.iter().position(|n| *n == c.column)?;
            next = j + 1;
            Some((j, c.centre))
        })
        .collect()
}

/// The angle columns of `m` (those flagged in `angles`) with their names, in column order.
fn angle_columns<'a>(
    m: ArrayView2<'a, f64>,
    names: &'a [String],
    angles: &[bool],
) -> Vec<(ArrayView1<'a, f64>, &'a String)> {
    names
        .iter()
        .zip(angles)
        .enumerate()
        .filter(|(_, (_, is_angle))| **is_angle)
        .map(|(j, (name, _))| (m.index_axis_move(Axis(1), j), name))
        .collect()
}

/// `m` with the columns of `centres` unwrapped about them, as a column-major copy; `m` itself
/// when no value moves. The columns are checked and copied in parallel: one pass over the
/// data, and the fit's helper threads kept busy up to its normal equations (a helper left idle
/// that long was often woken late for them, on a virtual machine by milliseconds).
fn unwrap_columns<'a>(
    centres: &[AngleCentre],
    m: ArrayView2<'a, f64>,
    names: &[String],
) -> CowArray<'a, f64, Ix2> {
    let columns = positions(centres, names).unwrap_or_default();
    let moves = |&(j, c): &(usize, f64)| m.column(j).iter().any(|&x| unwrap_about(x, c) != x);
    if !columns.par_iter().any(moves) {
        return CowArray::from(m);
    }
    let mut out = Array2::zeros(m.dim().f());
    let Some(slice) = out.as_slice_memory_order_mut() else {
        unreachable!("a new column-major array is contiguous")
    };
    slice
        .par_chunks_mut(m.nrows().max(1))
        .enumerate()
        .for_each(|(j, to)| {
            let from = m.column(j);
            match columns.iter().find(|(k, _)| *k == j) {
                Some(&(_, c)) => to
                    .iter_mut()
                    .zip(from)
                    .for_each(|(t, &x)| *t = unwrap_about(x, c)),
                None => to.iter_mut().zip(from).for_each(|(t, &x)| *t = x),
            }
        });
    CowArray::from(out)
}

/// Unwraps the angle columns of `data` about the circular means of its rows `fit_rows` (the
/// training rows of a split), with what those rows should tell the user.
///
/// # Errors
/// [`CoreError::Shape`] when `fit_rows` is empty or reaches past the last row.
pub fn unwrap_angles(data: &Dataset, fit_rows: Range<usize>) -> Result<Unwrapped<'_>> {
    if !data.has_angles() {
        return Ok(Unwrapped {
            transform: AngleTransform::default(),
            data: Cow::Borrowed(data),
            diagnostics: Vec::new(),
        });
    }
    data.check_rows(&fit_rows)?;
    let transform = AngleTransform::fit_rows(data, fit_rows.clone());
    let diagnostics = transform.diagnostics_rows(data, fit_rows);
    Ok(Unwrapped {
        data: transform.unwrap_dataset(data),
        transform,
        diagnostics,
    })
}

/// A data set with its angle columns unwrapped ([`unwrap_angles`]).
#[derive(Debug, Clone)]
pub struct Unwrapped<'a> {
    /// The centres, from the fitting rows.
    pub transform: AngleTransform,
    /// All rows, unwrapped about those centres (the input itself when nothing moved).
    pub data: Cow<'a, Dataset>,
    /// What the fitting rows should tell the user.
    pub diagnostics: Vec<AngleDiagnostic>,
}

/// The angle flags of the inputs and targets named `inputs` and `targets` under a declaration.
///
/// # Errors
/// [`CoreError::UnknownAngleColumn`] for a declared name that is neither an input nor a target.
pub(crate) fn resolve(
    angles: &AngleColumns,
    inputs: &[String],
    targets: &[String],
) -> Result<(Vec<bool>, Vec<bool>)> {
    let flags = |names: &[String], is: &dyn Fn(&String) -> bool| names.iter().map(is).collect();
    match angles {
        AngleColumns::None => Ok((vec![false; inputs.len()], vec![false; targets.len()])),
        AngleColumns::ByName => Ok((
            flags(inputs, &|n| is_angle_name(n)),
            flags(targets, &|n| is_angle_name(n)),
        )),
        AngleColumns::Named(named) => {
            if let Some(missing) = named
                .iter()
                .find(|n| !inputs.contains(n) && !targets.contains(n))
            {
                return Err(CoreError::UnknownAngleColumn {
                    column: missing.clone(),
                    available: inputs
                        .iter()
                        .chain(targets)
                        .cloned()
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            }
            Ok((
                flags(inputs, &|n| named.contains(n)),
                flags(targets, &|n| named.contains(n)),
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array2, array};

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    /// Whether two angles are the same modulo 360° to `tol`.
    fn same_angle(a: f64, b: f64, tol: f64) -> bool {
        angle_difference(a, b).abs() <= tol
    }

    #[test]
    fn angle_names_by_parts() {
        for yes in [
            "roll", "x_roll", "y_rz", "Pitch", "cam.yaw", "rx", "x-RY", "yaw_2",
        ] {
            assert!(is_angle_name(yes), "{yes}");
        }
        for no in ["troll", "xroll", "x_tx", "y_tz", "", "rollover", "r_x"] {
            assert!(!is_angle_name(no), "{no}");
        }
        assert!(is_pitch_name("x_pitch") && is_pitch_name("y_ry"));
        assert!(!is_pitch_name("x_roll") && !is_pitch_name("x_rz"));
    }

    /// A roll column centred at `centre` (±3°, wrapped), a plain column and a pitch column.
    fn data(centre: f64, pitch: f64) -> Dataset {
        let m = 40;
        let x = Array2::from_shape_fn((m, 3), |(i, j)| match j {
            0 => wrap(centre + 3.0 * (i as f64 * 0.7).sin()),
            1 => i as f64,
            _ => pitch - (i % 4) as f64,
        });
        let y = x.column(0).to_owned().insert_axis(ndarray::Axis(1));
        Dataset::new(
            x,
            y,
            names(&["x_roll", "x_tx", "x_pitch"]),
            names(&["y_roll"]),
        )
        .unwrap()
    }

    #[test]
    fn declarations_resolve_and_unknown_columns_are_refused() {
        let d = data(0.0, 0.0);
        assert!(!d.has_angles());
        let by_name = d.clone().with_angles(&AngleColumns::ByName).unwrap();
        assert_eq!(by_name.input_angles(), [true, false, true]);
        assert_eq!(by_name.target_angles(), [true]);
        let named = d
            .clone()
            .with_angles(&AngleColumns::Named(names(&["x_tx"])))
            .unwrap();
        assert_eq!(named.input_angles(), [false, true, false]);
        assert_eq!(named.target_angles(), [false]);
        let none = by_name.with_angles(&AngleColumns::None).unwrap();
        assert!(!none.has_angles());
        let e = d
            .with_angles(&AngleColumns::Named(names(&["y_roll", "z_yaw"])))
            .unwrap_err();
        assert!(matches!(&e, CoreError::UnknownAngleColumn { column, .. } if column == "z_yaw"));
        assert!(
            e.to_string().contains("x_roll, x_tx, x_pitch, y_roll"),
            "{e}"
        );
    }

    #[test]
    fn transform_unwraps_about_the_circular_mean_and_wraps_back() {
        let d = data(179.0, 0.0).with_angles(&AngleColumns::ByName).unwrap();
        let t = AngleTransform::fit(&d);
        assert_eq!(t.inputs().len(), 2);
        assert_eq!(t.targets()[0].column, "y_roll");
        assert!(same_angle(t.inputs()[0].centre, 179.0, 0.5));
        let u = t.unwrap_dataset(&d);
        assert!(matches!(u, Cow::Owned(_)));
        let roll = u.inputs().column(0).to_owned();
        // Continuous: every value within 4° of 179°, none wrapped to the far side.
        assert!(roll.iter().all(|r| (r - 179.0).abs() < 4.0), "{roll}");
        assert_eq!(u.targets().column(0), roll);
        assert_eq!(u.inputs().column(1), d.inputs().column(1));
        let mut back = u.targets().to_owned();
        t.wrap_back(back.view_mut(), d.target_names());
        assert_eq!(back, d.targets());
        // Away from ±180° nothing moves, and the data are borrowed.
        let calm = data(10.0, 0.0).with_angles(&AngleColumns::ByName).unwrap();
        assert!(matches!(
            AngleTransform::fit(&calm).unwrap_dataset(&calm),
            Cow::Borrowed(_)
        ));
        assert!(AngleTransform::fit(&calm).diagnostics(&calm).is_empty());
    }

    #[test]
    fn crossing_and_gimbal_lock_diagnostics() {
        let kinds = |d: &Dataset| -> Vec<(String, &'static str)> {
            let u = unwrap_angles(d, 0..d.n_rows()).unwrap();
            u.diagnostics
                .iter()
                .map(|g| (g.column().to_owned(), g.kind()))
                .collect()
        };
        let by_name = |d: Dataset| d.with_angles(&AngleColumns::ByName).unwrap();
        // Across ±180°: the roll input and target say so; pitch 0° is far from gimbal lock.
        let crossing = by_name(data(179.0, 0.0));
        assert_eq!(
            kinds(&crossing),
            [
                ("x_roll".to_owned(), "crosses_wrap"),
                ("y_roll".to_owned(), "crosses_wrap")
            ]
        );
        let u = unwrap_angles(&crossing, 0..crossing.n_rows()).unwrap();
        let AngleDiagnostic::CrossesWrap {
            shifted, low, high, ..
        } = &u.diagnostics[0]
        else {
            panic!("{:?}", u.diagnostics)
        };
        let wrapped = crossing
            .inputs()
            .column(0)
            .iter()
            .filter(|&&r| r < 0.0)
            .count();
        assert_eq!(*shifted, wrapped);
        assert!(
            *low > 175.0 && *high < 183.0 && *high > 180.0,
            "{low} {high}"
        );
        assert!(u.diagnostics[0].describe().contains("x_roll"));
        // Pitch 84.9° … 81.9° stays more than 5° from 90°; 85.5° does not.
        assert!(kinds(&by_name(data(0.0, 84.9))).is_empty());
        let near = by_name(data(0.0, 85.5));
        assert_eq!(kinds(&near), [("x_pitch".to_owned(), "near_gimbal_lock")]);
        let u = unwrap_angles(&near, 0..near.n_rows()).unwrap();
        assert!(matches!(
            &u.diagnostics[0],
            AngleDiagnostic::NearGimbalLock { closest, near: 10, n_rows: 40, .. } if *closest == 85.5
        ));
        assert!(kinds(&by_name(data(0.0, -87.0))).len() == 1);
        // Only a pitch (by name) is checked, only an angle column, and none with no angles.
        let tilt = data(0.0, 89.0)
            .with_angles(&AngleColumns::Named(names(&["x_tx"])))
            .unwrap();
        assert!(kinds(&tilt).is_empty());
        assert!(kinds(&data(179.0, 89.0)).is_empty());
        // Only the fitting rows are looked at.
        let u = unwrap_angles(&near, 0..1).unwrap();
        assert_eq!(u.diagnostics.len(), 1);
        assert!(unwrap_angles(&near, 3..3).is_err());
    }

    #[test]
    fn check_refuses_what_does_not_fit_the_model() {
        let d = data(179.0, 0.0).with_angles(&AngleColumns::ByName).unwrap();
        let t = AngleTransform::fit(&d);
        let (i, o) = (d.input_names(), d.target_names());
        assert!(t.check(i, o).is_ok());
        assert!(t.check(&names(&["x_roll", "x_tx"]), o).is_err());
        assert!(t.check(i, &names(&["y_pitch"])).is_err());
        let mut bad = t.clone();
        bad.inputs.swap(0, 1);
        assert!(bad.check(i, o).unwrap_err().contains("order"));
        let mut bad = t.clone();
        bad.targets[0].centre = f64::NAN;
        assert!(bad.check(i, o).unwrap_err().contains("y_roll"));
        let json = serde_json::to_value(&t).unwrap();
        assert_eq!(json["inputs"][1]["column"], "x_pitch");
        assert_eq!(serde_json::from_value::<AngleTransform>(json).unwrap(), t);
    }

    #[test]
    fn unwrap_of_a_prediction_matrix() {
        let t = AngleTransform {
            inputs: vec![AngleCentre {
                column: "a".into(),
                centre: 170.0,
            }],
            targets: vec![],
        };
        let x = array![[-175.0, -175.0], [160.0, 160.0]];
        let u = t.unwrap_inputs(x.view(), &names(&["b", "a"]));
        assert_eq!(u, array![[-175.0, 185.0], [160.0, 160.0]]);
    }
}
