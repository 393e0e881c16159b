//! Candidate libraries and their evaluated form.

use std::fmt;

use ndarray::{Array2, ArrayView1, ArrayView2, ShapeBuilder};

use crate::error::{CoreError, Result};
use crate::term::Term;

/// A configurable set of candidate functions Ψ.
///
/// A library depends only on its configuration and the number of inputs: [`Library::terms`] lists
/// the candidate functions in the library's order. Evaluation, naming and the model's stored form
/// all come from these [`Term`]s.
pub trait Library: fmt::Debug + Send + Sync {
    /// The terms for `n_inputs` inputs, in the library's order.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] when the configuration does not suit `n_inputs`.
    fn terms(&self, n_inputs: usize) -> Result<Vec<Term>>;

    /// A one-line description of the configuration, stored in the model file.
    fn describe(&self) -> String;
}

/// The terms of a library fixed for a number of inputs: evaluates Ψ(X) and names its columns.
#[derive(Debug, Clone, PartialEq)]
pub struct Features {
    terms: Vec<Term>,
    n_inputs: usize,
}

impl Features {
    /// Wraps a list of terms for `n_inputs` inputs.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] for an empty list, a term not in canonical form
    /// ([`Term::check`]) or a term that reads an input index `≥ n_inputs`.
    pub fn new(terms: Vec<Term>, n_inputs: usize) -> Result<Self> {
        if terms.is_empty() {
            return Err(CoreError::invalid(
                "library",
                "no terms",
                "a library must produce at least one term",
            ));
        }
        for (j, term) in terms.iter().enumerate() {
            term.check().map_err(|problem| {
                CoreError::invalid("library", term.name(&[]), format!("term {j}: {problem}"))
            })?;
        }
        if let Some(bad) = terms
            .iter()
            .find(|t| t.max_input().is_some_and(|i| i >= n_inputs))
        {
            return Err(CoreError::invalid(
                "library",
                bad.name(&[]),
                format!("every term must read only the {n_inputs} inputs"),
            ));
        }
        Ok(Self { terms, n_inputs })
    }

    /// Evaluates a library's terms for `n_inputs` inputs.
    ///
    /// # Errors
    /// As [`Library::terms`] and [`Features::new`].
    pub fn from_library(library: &dyn Library, n_inputs: usize) -> Result<Self> {
        Self::new(library.terms(n_inputs)?, n_inputs)
    }

    /// The terms, in column order.
    pub fn terms(&self) -> &[Term] {
        &self.terms
    }

    /// Number of terms (columns of Ψ).
    pub fn n_terms(&self) -> usize {
        self.terms.len()
    }

    /// Number of inputs the terms read.
    pub fn n_inputs(&self) -> usize {
        self.n_inputs
    }

    /// The column names, built from the input names.
    pub fn names(&self, input_names: &[String]) -> Vec<String> {
        self.terms.iter().map(|t| t.name(input_names)).collect()
    }

    /// The indices of the terms named `names` (as [`Features::names`] builds them from
    /// `input_names`), in the order given; `parameter` is the field the names were given for
    /// (e.g. `"keep"`), for the error.
    ///
    /// # Errors
    /// [`CoreError::UnknownTerm`] for a name that is no term's, with the nearest term names.
    pub fn indices_of(
        &self,
        parameter: &'static str,
        names: &[String],
        input_names: &[String],
    ) -> Result<Vec<usize>> {
        let all = self.names(input_names);
        names
            .iter()
            .map(|name| {
                all.iter()
                    .position(|n| n == name)
                    .ok_or_else(|| CoreError::UnknownTerm {
                        parameter,
                        name: name.clone(),
                        nearest: nearest_names(name, &all, 5).join(", "),
                    })
            })
            .collect()
    }

    /// Ψ(X) as an m × n_terms column-major matrix.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when `x` does not have `n_inputs` columns.
    pub fn eval(&self, x: ArrayView2<'_, f64>) -> Result<Array2<f64>> {
        self.check_inputs(x)?;
        let mut out = Array2::<f64>::zeros((x.nrows(), self.n_terms()).f());
        for (j, term) in self.terms.iter().enumerate() {
            let mut col = out.column_mut(j);
            // Column-major: every column is one contiguous slice.
            if let Some(slice) = col.as_slice_mut() {
                term.eval_into(x, slice);
            }
        }
        Ok(out)
    }

    /// The first row where `Ψ(x)·coef` is not finite, with that prediction and the term to
    /// blame (`"its term x_tx^3 evaluates to inf"`, `"its term … times the coefficient …
    /// overflows"`, or the sum), or `None` when every prediction is finite. Term names are
    /// built from `input_names`. Meant for error messages, so it favours clarity over speed.
    ///
    /// # Panics
    /// If `x` does not have [`Features::n_inputs`] columns or `coef` one entry per term.
    pub fn first_non_finite(
        &self,
        x: ArrayView2<'_, f64>,
        coef: ArrayView1<'_, f64>,
        input_names: &[String],
    ) -> Option<(usize, f64, String)> {
        let psi = self.eval(x).ok()?;
        let predicted = psi.dot(&coef);
        let row = predicted.iter().position(|v| !v.is_finite())?;
        let cause = psi
            .row(row)
            .iter()
            .zip(coef)
            .zip(&self.terms)
            .find_map(|((&v, &c), term)| {
                let name = term.name(input_names);
                if !v.is_finite() {
                    Some(format!("its term {name} evaluates to {v}"))
                } else if !(c * v).is_finite() {
                    Some(format!(
                        "its term {name} = {v:e} times the coefficient {c:e} overflows"
                    ))
                } else {
                    None
                }
            })
            .unwrap_or_else(|| "the sum of its terms overflows".into());
        Some((row, predicted[row], cause))
    }

    /// Checks that `x` has one column per input.
    ///
    /// # Errors
    /// [`CoreError::Shape`].
    pub fn check_inputs(&self, x: ArrayView2<'_, f64>) -> Result<()> {
        if x.ncols() == self.n_inputs {
            Ok(())
        } else {
            Err(CoreError::Shape(format!(
                "the library expects {} input columns, the data have {}",
                self.n_inputs,
                x.ncols()
            )))
        }
    }
}

/// Up to `n` of `candidates` nearest to `name` by edit distance (ties in the candidates' order).
fn nearest_names(name: &str, candidates: &[String], n: usize) -> Vec<String> {
    let mut ranked: Vec<(usize, usize)> = candidates
        .iter()
        .enumerate()
        .map(|(i, c)| (edit_distance(name, c), i))
        .collect();
    ranked.sort_unstable();
    ranked
        .into_iter()
        .take(n)
        .map(|(_, i)| candidates[i].clone())
        .collect()
}

/// Levenshtein distance between `a` and `b`, by characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let substitute = diagonal + usize::from(ca != cb);
            diagonal = row[j + 1];
            row[j + 1] = substitute.min(row[j] + 1).min(row[j + 1] + 1);
        }
    }
    row[b.len()]
}
