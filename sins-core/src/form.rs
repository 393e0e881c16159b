//! The form of a model — direct (`Y = Ψ(X)·Φ`) or residual (`Y = X_paired + Ψ(X)·Φ`) — and the
//! pairing of targets with the inputs that estimate them.
//!
//! A camera's pose estimate X is already a good estimate of the tracker's truth Y: `x_tz`
//! estimates `y_tz`. The **uncorrected baseline** takes each target's paired input as its
//! estimate; the **residual form** fits only the error `E = Y − X_paired` on Ψ(X) and adds the
//! paired input back when predicting. Thresholds and penalties then act on the correction alone,
//! so they shrink toward "no correction" instead of toward a constant.
//!
//! Targets pair with inputs by position (target t with input t) unless the pairs are given by
//! name ([`Pairs::Given`]).

use std::borrow::Cow;

use ndarray::{Array2, ArrayView2, ShapeBuilder};
use serde::{Deserialize, Serialize};

use crate::angles::wrap;
use crate::dataset::{Dataset, check_finite};
use crate::error::{CoreError, Result};

/// How targets are paired with the inputs that estimate them (the request, by name).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub enum Pairs {
    /// Target t with input t; needs at least as many inputs as targets.
    #[default]
    ByPosition,
    /// `(target, input)` name pairs, one per target, in any order.
    Given(Vec<(String, String)>),
}

impl Pairs {
    /// Resolves the pairs against the data's column names: the input index of every target.
    ///
    /// # Errors
    /// [`CoreError::BadPairs`] for a name that is not a target or not an input, a target paired
    /// twice, a target left without a pair, or (by position) more targets than inputs.
    pub fn resolve(&self, inputs: &[String], targets: &[String]) -> Result<Pairing> {
        let bad = |problem: String| Err(CoreError::BadPairs { problem });
        match self {
            Self::ByPosition if targets.len() > inputs.len() => bad(format!(
                "targets pair with inputs by position, but there are {} targets and only {} \
                 inputs; give the pairs by name (target=input, …)",
                targets.len(),
                inputs.len()
            )),
            Self::ByPosition => Ok(Pairing {
                input_of: (0..targets.len()).collect(),
            }),
            Self::Given(pairs) => {
                let mut input_of: Vec<Option<usize>> = vec![None; targets.len()];
                for (target, input) in pairs {
                    let Some(t) = targets.iter().position(|n| n == target) else {
                        return bad(format!(
                            "\"{target}\" is not a target; the targets are: {}",
                            targets.join(", ")
                        ));
                    };
                    let Some(i) = inputs.iter().position(|n| n == input) else {
                        return bad(format!(
                            "\"{input}\" (paired with \"{target}\") is not an input; the inputs \
                             are: {}",
                            inputs.join(", ")
                        ));
                    };
                    if let Some(previous) = input_of[t] {
                        return bad(format!(
                            "target \"{target}\" is paired twice (with \"{}\" and \"{input}\"); \
                             pair each target once",
                            inputs[previous]
                        ));
                    }
                    input_of[t] = Some(i);
                }
                let input_of = input_of
                    .iter()
                    .zip(targets)
                    .map(|(i, target)| {
                        i.ok_or_else(|| CoreError::BadPairs {
                            problem: format!(
                                "target \"{target}\" has no pair; pair every target with the \
                                 input that estimates it"
                            ),
                        })
                    })
                    .collect::<Result<Vec<_>>>()?;
                Ok(Pairing { input_of })
            }
        }
    }

    /// The pairing for the uncorrected baseline: as [`Pairs::resolve`], but `None` when the
    /// targets pair by position and there are fewer inputs than targets (no baseline to report,
    /// which is not an error for a report).
    ///
    /// # Errors
    /// As [`Pairs::resolve`] for given pairs.
    pub fn baseline(&self, inputs: &[String], targets: &[String]) -> Result<Option<Pairing>> {
        match self {
            Self::ByPosition if targets.len() > inputs.len() => Ok(None),
            _ => self.resolve(inputs, targets).map(Some),
        }
    }
}

/// How a fit is set up beyond its library and solver (see [`crate::SparseModel::fit_with`]).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct FitOptions {
    /// Fit the error `Y − X_paired` (the residual form) instead of Y.
    pub residual: bool,
    /// How targets pair with inputs: for the residual form and for the uncorrected baseline.
    pub pairs: Pairs,
    /// Solve from the triangular factor R of `[Ψ | Y]` instead of the Gram matrix
    /// ([`crate::LinearProblem::stable`]); without it the solvers still fall back to R where
    /// the Gram matrix cannot be trusted.
    pub stable: bool,
}

impl FitOptions {
    /// The residual form with targets paired by position.
    pub fn residual() -> Self {
        Self {
            residual: true,
            pairs: Pairs::ByPosition,
            stable: false,
        }
    }

    /// The pairing the residual form uses, resolved against the data; `None` for the direct
    /// form.
    ///
    /// # Errors
    /// As [`Pairs::resolve`].
    pub fn residual_pairing(&self, data: &Dataset) -> Result<Option<Pairing>> {
        self.residual_pairing_of(data.input_names(), data.target_names())
    }

    /// [`FitOptions::residual_pairing`] for data with the columns `inputs` and `targets`.
    ///
    /// # Errors
    /// As [`Pairs::resolve`].
    pub fn residual_pairing_of(
        &self,
        inputs: &[String],
        targets: &[String],
    ) -> Result<Option<Pairing>> {
        if !self.residual {
            return Ok(None);
        }
        self.pairs.resolve(inputs, targets).map(Some)
    }

    /// The pairing of the uncorrected baseline on `data` (see [`Pairs::baseline`]).
    ///
    /// # Errors
    /// As [`Pairs::resolve`]; by position, more targets than inputs is an error only in the
    /// residual form.
    pub fn baseline_pairing(&self, data: &Dataset) -> Result<Option<Pairing>> {
        self.baseline_pairing_of(data.input_names(), data.target_names())
    }

    /// [`FitOptions::baseline_pairing`] for data with the columns `inputs` and `targets`.
    ///
    /// # Errors
    /// As [`FitOptions::baseline_pairing`].
    pub fn baseline_pairing_of(
        &self,
        inputs: &[String],
        targets: &[String],
    ) -> Result<Option<Pairing>> {
        match self.residual_pairing_of(inputs, targets)? {
            Some(p) => Ok(Some(p)),
            None => self.pairs.baseline(inputs, targets),
        }
    }

    /// The data a solver sees: `data` itself for the direct form; for the residual form the
    /// same inputs with each target replaced by its error `y − x_paired` (same names and angle
    /// flags: an angle target's error is a wrapped difference, an angle itself), whose
    /// validation errors are those of the corrected prediction in the user's units.
    ///
    /// # Errors
    /// As [`Pairs::resolve`], and [`CoreError::NonFinite`] for an error that overflows.
    pub fn working_data<'a>(&self, data: &'a Dataset) -> Result<Cow<'a, Dataset>> {
        match self.residual_pairing(data)? {
            None => Ok(Cow::Borrowed(data)),
            Some(p) => {
                let residual = p.residual(data.inputs(), data.targets(), data.target_angles())?;
                check_finite(residual.view(), data.target_names(), "targets")?;
                Ok(Cow::Owned(
                    data.with_values(data.inputs().to_owned(), residual),
                ))
            }
        }
    }
}

/// Targets paired with inputs, resolved: the input index of every target.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Pairing {
    input_of: Vec<usize>,
}

impl Pairing {
    /// The input index paired with each target, in the targets' order.
    pub fn inputs(&self) -> &[usize] {
        &self.input_of
    }

    /// The `(target, input)` names of every pair, in the targets' order.
    ///
    /// # Panics
    /// If the names are not those the pairing was resolved against (an index out of range).
    pub fn names(&self, inputs: &[String], targets: &[String]) -> Vec<(String, String)> {
        targets
            .iter()
            .zip(&self.input_of)
            .map(|(t, &i)| (t.clone(), inputs[i].clone()))
            .collect()
    }

    /// The uncorrected estimate of the targets: the paired input columns of `x`, m × k.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when `x` lacks a paired column.
    pub fn estimate(&self, x: ArrayView2<'_, f64>) -> Result<Array2<f64>> {
        if let Some(&i) = self.input_of.iter().find(|&&i| i >= x.ncols()) {
            return Err(CoreError::Shape(format!(
                "the pairs read input column {i} of {}",
                x.ncols()
            )));
        }
        let mut out = Array2::zeros((x.nrows(), self.input_of.len()).f());
        for (t, &i) in self.input_of.iter().enumerate() {
            out.column_mut(t).assign(&x.column(i));
        }
        Ok(out)
    }

    /// The error of the uncorrected estimate, `E = Y − X_paired`, m × k, in the data's units.
    /// The errors of the targets flagged in `angles` (degrees) are wrapped to (−180°, 180°]: a
    /// pose at 179° against a truth at −179° is 2° off, not −358°, whichever way the two
    /// columns were unwrapped.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when `x` and `y` differ in rows, `y` or `angles` has another number
    /// of targets, or `x` lacks a paired column.
    pub fn residual(
        &self,
        x: ArrayView2<'_, f64>,
        y: ArrayView2<'_, f64>,
        angles: &[bool],
    ) -> Result<Array2<f64>> {
        let k = self.input_of.len();
        if y.dim() != (x.nrows(), k) || angles.len() != k {
            return Err(CoreError::Shape(format!(
                "targets are {:?} with {} angle flags, expected {} rows × {k} paired targets",
                y.dim(),
                angles.len(),
                x.nrows(),
            )));
        }
        let mut e = self.estimate(x)?;
        e.zip_mut_with(&y, |e, &y| *e = y - *e);
        for (mut column, _) in e.columns_mut().into_iter().zip(angles).filter(|(_, a)| **a) {
            column.mapv_inplace(wrap);
        }
        Ok(e)
    }
}

/// The form of a fitted model, as stored in its file (`"form"`; absent for the direct form).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ModelForm {
    /// `Y = Ψ(X)·Φ`.
    #[default]
    Direct,
    /// `Y = X_paired + Ψ(X)·Φ`: Φ is the correction of the paired inputs.
    Residual {
        /// `(target, input)` names, one per target, in the targets' order.
        pairs: Vec<(String, String)>,
    },
}

impl ModelForm {
    /// Whether this is the direct form.
    pub fn is_direct(&self) -> bool {
        matches!(self, Self::Direct)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn pairs_resolve_by_position_and_by_name() {
        let (x, y) = (names(&["a", "b", "c"]), names(&["ya", "yb"]));
        assert_eq!(Pairs::ByPosition.resolve(&x, &y).unwrap().inputs(), [0, 1]);
        let given = Pairs::Given(vec![("yb".into(), "a".into()), ("ya".into(), "c".into())]);
        let p = given.resolve(&x, &y).unwrap();
        assert_eq!(p.inputs(), [2, 0]);
        assert_eq!(
            p.names(&x, &y),
            [("ya".into(), "c".into()), ("yb".into(), "a".into())]
        );
        let e = p
            .residual(
                array![[1.0, 2.0, 3.0]].view(),
                array![[10.0, 20.0]].view(),
                &[false, false],
            )
            .unwrap();
        assert_eq!(e, array![[7.0, 19.0]]);
    }

    #[test]
    fn angle_errors_are_wrapped() {
        let p = Pairs::ByPosition
            .resolve(&names(&["x_roll", "x_tx"]), &names(&["y_roll", "y_tx"]))
            .unwrap();
        let (x, y) = (
            array![[179.0, 179.0], [-1.0, 0.0]],
            array![[-179.0, -179.0], [358.5, 1.0]],
        );
        let e = p.residual(x.view(), y.view(), &[true, false]).unwrap();
        // The roll pair is 2° and −0.5° off, whichever way its columns were unwrapped; the plain
        // pair is differenced as numbers.
        assert_eq!(e, array![[2.0, -358.0], [-0.5, 1.0]]);
        assert!(p.residual(x.view(), y.view(), &[true]).is_err());
    }

    #[test]
    fn pairs_errors_name_the_problem() {
        let (x, y) = (names(&["a"]), names(&["ya", "yb"]));
        let err = |p: Pairs| p.resolve(&x, &y).unwrap_err().to_string();
        assert!(err(Pairs::ByPosition).contains("2 targets and only 1 inputs"));
        assert_eq!(Pairs::ByPosition.baseline(&x, &y).unwrap(), None);
        let pair = |t: &str, i: &str| (t.to_string(), i.to_string());
        assert!(err(Pairs::Given(vec![pair("yz", "a")])).contains("\"yz\" is not a target"));
        assert!(err(Pairs::Given(vec![pair("ya", "q")])).contains("\"q\""));
        let twice = err(Pairs::Given(vec![pair("ya", "a"), pair("ya", "a")]));
        assert!(twice.contains("paired twice"), "{twice}");
        let missing = err(Pairs::Given(vec![pair("ya", "a")]));
        assert!(missing.contains("\"yb\" has no pair"), "{missing}");
        // Two targets may share one input.
        let shared = Pairs::Given(vec![pair("ya", "a"), pair("yb", "a")]);
        assert_eq!(shared.resolve(&x, &y).unwrap().inputs(), [0, 0]);
    }
}
