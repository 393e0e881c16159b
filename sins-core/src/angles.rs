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

use ndarray::{ArrayView1, ArrayView2, ArrayViewMut2, CowArray, Ix2};
use serde::{Deserialize, Serialize};

use crate::dataset::Dataset;
use crate::error::{CoreError, Result};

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

/// The whole turns n with `d − 360·n` in (−180, 180].
fn turns(d: f64) -> f64 {
    ((d - 180.0) / 360.0).ceil()
}

/// `degrees` wrapped to (−180, 180]: the value congruent to it modulo 360. Values already in
/// that interval are returned unchanged; NaN and infinities give NaN.
pub fn wrap(degrees: f64) -> f64 {
    if degrees > -180.0 && degrees <= 180.0 {
        return degrees;
    }
    let w = degrees - 360.0 * turns(degrees);
    // One rounding can land a hair outside (or, for huge values, anywhere): fall back on the
    // remainder, which is always within [0, 360].
    let w = if w > -180.0 && w <= 180.0 {
        w
    } else {
        (degrees + 180.0).rem_euclid(360.0) - 180.0
    };
    if w <= -180.0 { w + 360.0 } else { w }
}

/// The wrapped difference `a − b` in (−180, 180]: `angle_difference(179.0, -179.0)` is −2.
pub fn angle_difference(a: f64, b: f64) -> f64 {
    wrap(a - b)
}

/// `x` unwrapped about `centre`: the value congruent to `x` modulo 360 in
/// (centre − 180, centre + 180]. `x` itself when it is already there.
pub fn unwrap_about(x: f64, centre: f64) -> f64 {
    let d = x - centre;
    if d > -180.0 && d <= 180.0 {
        x
    } else {
        x - 360.0 * turns(d)
    }
}

/// The circular mean of angles in degrees, in (−180, 180]: the direction of the sum of their
/// unit vectors. `None` when there are no values or the vectors cancel (the mean resultant
/// length is below 1e-12, e.g. 0° and 180°), so that no direction is the mean.
///
/// ```
/// let m = sins_core::angles::circular_mean([179.0, -179.0]).unwrap();
/// assert!(sins_core::angles::angle_difference(m, 180.0).abs() < 1e-12);
/// ```
pub fn circular_mean(degrees: impl IntoIterator<Item = f64>) -> Option<f64> {
    let (mut s, mut c, mut n) = (0.0, 0.0, 0usize);
    for d in degrees {
        let (sin, cos) = d.to_radians().sin_cos();
        s += sin;
        c += cos;
        n += 1;
    }
    (n > 0 && s.hypot(c) >= 1e-12 * n as f64).then(|| wrap(s.atan2(c).to_degrees()))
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
        let centres = |m: ArrayView2<'_, f64>, names: &[String], angles: &[bool]| {
            m.columns()
                .into_iter()
                .zip(names.iter().zip(angles))
                .filter(|(_, (_, is_angle))| **is_angle)
                .map(|(col, (name, _))| AngleCentre {
                    column: name.clone(),
                    centre: circular_mean(col.iter().copied()).unwrap_or(0.0),
                })
                .collect()
        };
        Self {
            inputs: centres(data.inputs(), data.input_names(), data.input_angles()),
            targets: centres(data.targets(), data.target_names(), data.target_angles()),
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
        let mut out = Vec::new();
        for (centres, m, names) in [
            (&self.inputs, data.inputs(), data.input_names()),
            (&self.targets, data.targets(), data.target_names()),
        ] {
            for (j, centre) in positions(centres, names).unwrap_or_default() {
                out.extend(column_diagnostics(&names[j], centre, m.column(j)));
            }
        }
        out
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

fn unwrap_columns<'a>(
    centres: &[AngleCentre],
    m: ArrayView2<'a, f64>,
    names: &[String],
) -> CowArray<'a, f64, Ix2> {
    let moves = |(j, c): &(usize, f64)| m.column(*j).iter().any(|&x| unwrap_about(x, *c) != x);
    let columns = positions(centres, names).unwrap_or_default();
    if !columns.iter().any(moves) {
        return CowArray::from(m);
    }
    let mut out = crate::dataset::to_column_major(m.to_owned());
    for (j, c) in columns {
        out.column_mut(j).mapv_inplace(|x| unwrap_about(x, c));
    }
    CowArray::from(out)
}

fn column_diagnostics(
    name: &str,
    centre: f64,
    values: ArrayView1<'_, f64>,
) -> Vec<AngleDiagnostic> {
    let mut out = Vec::new();
    let n_rows = values.len();
    let shifted = values
        .iter()
        .filter(|&&x| unwrap_about(x, centre) != x)
        .count();
    if shifted > 0 {
        let (low, high) = values
            .iter()
            .map(|&x| unwrap_about(x, centre))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), u| {
                (lo.min(u), hi.max(u))
            });
        out.push(AngleDiagnostic::CrossesWrap {
            column: name.to_owned(),
            centre,
            shifted,
            n_rows,
            low,
            high,
        });
    }
    if is_pitch_name(name) {
        let distance = |x: f64| (wrap(x).abs() - 90.0).abs();
        let near = values
            .iter()
            .filter(|&&x| distance(x) <= GIMBAL_LOCK_MARGIN)
            .count();
        let closest = values
            .iter()
            .copied()
            .min_by(|a, b| distance(*a).total_cmp(&distance(*b)));
        if let (true, Some(closest)) = (near > 0, closest) {
            out.push(AngleDiagnostic::NearGimbalLock {
                column: name.to_owned(),
                closest: wrap(closest),
                near,
                n_rows,
            });
        }
    }
    out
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
    let fit_data = if fit_rows == (0..data.n_rows()) {
        Cow::Borrowed(data)
    } else {
        Cow::Owned(data.rows(fit_rows)?)
    };
    let transform = AngleTransform::fit(&fit_data);
    let diagnostics = transform.diagnostics(&fit_data);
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

/// A condition of the angle columns of a fit's data (not of its solver), reported beside the
/// fit's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum AngleDiagnostic {
    /// Some values lie more than 180° from the column's circular mean: the series crosses ±180°
    /// (or is given outside (−180°, 180°]). The fit uses them unwrapped about the mean.
    CrossesWrap {
        /// The column.
        column: String,
        /// Its circular mean, degrees.
        centre: f64,
        /// How many values were unwrapped (moved by a multiple of 360°).
        shifted: usize,
        /// The rows looked at.
        n_rows: usize,
        /// The smallest unwrapped value.
        low: f64,
        /// The largest unwrapped value.
        high: f64,
    },
    /// A pitch column (by name, [`is_pitch_name`]) comes within [`GIMBAL_LOCK_MARGIN`] of ±90°,
    /// where roll and yaw are not determined.
    NearGimbalLock {
        /// The column.
        column: String,
        /// The value closest to ±90°, degrees.
        closest: f64,
        /// How many values are within the margin.
        near: usize,
        /// The rows looked at.
        n_rows: usize,
    },
}

impl AngleDiagnostic {
    /// The column the diagnostic is about.
    pub fn column(&self) -> &str {
        match self {
            Self::CrossesWrap { column, .. } | Self::NearGimbalLock { column, .. } => column,
        }
    }

    /// The kind, as in the JSON's `"kind"`: `"crosses_wrap"` or `"near_gimbal_lock"`.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::CrossesWrap { .. } => "crosses_wrap",
            Self::NearGimbalLock { .. } => "near_gimbal_lock",
        }
    }

    /// A sentence for the user, naming the column.
    pub fn describe(&self) -> String {
        let deg = |v: f64| format!("{}°", crate::numbers::fixed(v, 3));
        match self {
            Self::CrossesWrap {
                column,
                centre,
                shifted,
                n_rows,
                low,
                high,
            } => format!(
                "{column}: {shifted} of {n_rows} values lie more than 180° from the column's \
                 circular mean {}: the angles cross ±180° (or are given outside (−180°, 180°]); \
                 the fit uses them unwrapped to {} … {} and wraps predictions back to \
                 (−180°, 180°]",
                deg(*centre),
                deg(*low),
                deg(*high)
            ),
            Self::NearGimbalLock {
                column,
                closest,
                near,
                n_rows,
            } => format!(
                "{column}: {near} of {n_rows} pitch values (a pitch by the column's name) are \
                 within {} of gimbal lock at ±90° (closest {}); there roll and yaw are not \
                 determined, and a model of them is unreliable",
                deg(GIMBAL_LOCK_MARGIN),
                deg(*closest)
            ),
        }
    }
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

/// `|wrap(a − b)|` when `angle`, else `|a − b|`: the absolute error of one value.
pub fn abs_error(a: f64, b: f64, angle: bool) -> f64 {
    if angle {
        angle_difference(a, b).abs()
    } else {
        (a - b).abs()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array2, array};
    use proptest::prelude::*;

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

    #[test]
    fn wrap_closed_forms() {
        for (x, w) in [
            (180.0, 180.0),
            (-180.0, 180.0),
            (190.0, -170.0),
            (-190.0, 170.0),
            (359.0, -1.0),
            (540.0, 180.0),
            (-540.0, 180.0),
            (720.0, 0.0),
            (-1e3, 80.0),
        ] {
            assert_eq!(wrap(x), w, "wrap({x})");
        }
        // In range: unchanged, bit for bit.
        for x in [0.1, -179.999_999, 180.0, -0.0, 1e-300] {
            assert_eq!(wrap(x).to_bits(), x.to_bits());
        }
        assert!(wrap(f64::NAN).is_nan() && wrap(f64::INFINITY).is_nan());
        assert_eq!(angle_difference(179.0, -179.0), -2.0);
        assert_eq!(angle_difference(-179.0, 179.0), 2.0);
        assert_eq!(abs_error(179.0, -179.0, true), 2.0);
        assert_eq!(abs_error(179.0, -179.0, false), 358.0);
    }

    #[test]
    fn circular_mean_closed_forms() {
        let mean = |v: &[f64]| circular_mean(v.iter().copied());
        assert!(same_angle(mean(&[179.0, -179.0]).unwrap(), 180.0, 1e-12));
        assert!(same_angle(mean(&[350.0, 10.0]).unwrap(), 0.0, 1e-12));
        assert!(same_angle(mean(&[10.0, 20.0]).unwrap(), 15.0, 1e-12));
        assert!(same_angle(
            mean(&[-100.0, -80.0, -90.0]).unwrap(),
            -90.0,
            1e-12
        ));
        // atan2(1 + 1 + 0, 0 + 0 + 1): the mean of 90°, 90° and 0°.
        let want = 2.0f64.atan2(1.0).to_degrees();
        assert!((mean(&[90.0, 90.0, 0.0]).unwrap() - want).abs() < 1e-12);
        // No direction: nothing, or opposite vectors.
        assert_eq!(mean(&[]), None);
        assert_eq!(mean(&[0.0, 180.0]), None);
        assert_eq!(mean(&[0.0, 120.0, 240.0]), None);
        let m = mean(&[179.0, -179.0]).unwrap();
        assert!(m > -180.0 && m <= 180.0);
    }

    #[test]
    fn unwrap_closed_forms() {
        assert_eq!(unwrap_about(-179.0, 179.0), 181.0);
        assert_eq!(unwrap_about(179.0, 179.0), 179.0);
        assert_eq!(unwrap_about(0.0, 179.0), 0.0);
        assert_eq!(unwrap_about(-1.0, 179.0), 359.0);
        assert_eq!(unwrap_about(179.0, -179.0), -181.0);
        assert_eq!(unwrap_about(350.0, 0.0), -10.0);
        assert_eq!(unwrap_about(-0.5, 0.0).to_bits(), (-0.5f64).to_bits());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]
        #[test]
        fn wrap_is_in_range_and_congruent(x in -1e6..1e6f64) {
            let w = wrap(x);
            prop_assert!(w > -180.0 && w <= 180.0, "wrap({}) = {}", x, w);
            let turns = (x - w) / 360.0;
            prop_assert!((turns - turns.round()).abs() < 1e-9, "{} vs {}", x, w);
        }

        #[test]
        fn transform_round_trips(centre in -180.0..180.0f64, x in -720.0..720.0f64) {
            let u = unwrap_about(x, centre);
            prop_assert!(u - centre > -180.0 && u - centre <= 180.0 + 1e-12);
            // Unwrap then wrap back is the identity modulo 360°.
            prop_assert!(same_angle(wrap(u), x, 1e-12), "{} -> {}", x, u);
            // And the unwrapped value is a whole number of turns from x.
            let turns = (x - u) / 360.0;
            prop_assert!((turns - turns.round()).abs() < 1e-12);
        }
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
