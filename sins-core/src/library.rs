//! Candidate libraries and their evaluated form.

use std::fmt;
use std::ops::Range;

use ndarray::{Array2, ArrayView2, ShapeBuilder, s};

use crate::custom::CustomRegistry;
use crate::error::{CoreError, Result};
use crate::problem::PlanCache;
use crate::term::Term;

/// Rows per block of [`Features::eval`]: the shared factors of a block stay in cache.
const EVAL_BLOCK_ROWS: usize = 1024;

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

    /// The configuration as JSON, stored in the model file as `library_config` so the library
    /// can be rebuilt (`sins_library::LibraryConfig` reads it back).
    fn config(&self) -> serde_json::Value;
}

/// How one column of Ψ is computed from a block of rows.
#[derive(Debug, Clone, PartialEq)]
enum Column {
    /// The term itself, evaluated directly.
    Direct,
    /// The product of these shared factors (indices into `Features::factors`).
    Product(Vec<usize>),
}

/// The terms of a library fixed for a number of inputs: evaluates Ψ(X) and names its columns.
///
/// The factors of product terms are collected once, each distinct factor once, so a block of
/// rows evaluates each factor column once however many products share it (see
/// [`BlockEvaluator`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Features {
    terms: Vec<Term>,
    n_inputs: usize,
    columns: Vec<Column>,
    factors: Vec<Term>,
    /// The Gram pass's column plans for these terms, built once.
    gram_plans: PlanCache,
}

impl Features {
    /// Wraps a list of terms for `n_inputs` inputs, binding their custom functions from
    /// `registry` first.
    ///
    /// # Errors
    /// As [`Features::new`], and a custom function the registry lacks.
    pub fn with_registry(
        mut terms: Vec<Term>,
        n_inputs: usize,
        registry: &CustomRegistry,
    ) -> Result<Self> {
        terms.iter_mut().try_for_each(|t| registry.bind(t))?;
        Self::new(terms, n_inputs)
    }

    /// Wraps a list of terms for `n_inputs` inputs.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] for an empty list, a term not in canonical form
    /// ([`Term::check`]), a term that reads an input index `≥ n_inputs`, or a custom term whose
    /// function is not bound (see [`Features::with_registry`]).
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
        if let Some((term, name)) = terms
            .iter()
            .find_map(|t| t.unbound_function().map(|name| (t, name)))
        {
            return Err(CoreError::invalid(
                "library",
                term.name(&[]),
                format!(
                    "the custom function \"{name}\" is not bound; give a registry that \
                     defines it"
                ),
            ));
        }
        let mut factors: Vec<Term> = Vec::new();
        let columns = terms
            .iter()
            .map(|t| match t {
                Term::Product { factors: fs } => Column::Product(
                    fs.iter()
                        .map(|f| match factors.iter().position(|g| g == f) {
                            Some(k) => k,
                            None => {
                                factors.push(f.clone());
                                factors.len() - 1
                            }
                        })
                        .collect(),
                ),
                _ => Column::Direct,
            })
            .collect();
        Ok(Self {
            terms,
            n_inputs,
            columns,
            factors,
            gram_plans: PlanCache::default(),
        })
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

    /// The Gram pass's plans of these terms' columns, built on first use.
    pub(crate) fn gram_plans(&self) -> &PlanCache {
        &self.gram_plans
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

    /// Ψ(X) as an m × n_terms column-major matrix, evaluated a block of rows at a time.
    ///
    /// # Errors
    /// [`CoreError::Shape`] when `x` does not have `n_inputs` columns.
    pub fn eval(&self, x: ArrayView2<'_, f64>) -> Result<Array2<f64>> {
        self.check_inputs(x)?;
        let m = x.nrows();
        let mut out = Array2::<f64>::zeros((m, self.n_terms()).f());
        let mut evaluator = self.evaluator(x);
        for start in (0..m).step_by(EVAL_BLOCK_ROWS) {
            let rows = start..(start + EVAL_BLOCK_ROWS).min(m);
            for j in 0..self.n_terms() {
                let mut col = out.column_mut(j);
                // Column-major: every column is one contiguous slice.
                if let Some(slice) = col.as_slice_mut() {
                    evaluator.column_into(rows.clone(), j, &mut slice[rows.clone()]);
                }
            }
        }
        Ok(out)
    }

    /// An evaluator of Ψ's columns on blocks of the rows of `x`, which evaluates each shared
    /// product factor once per block.
    ///
    /// # Panics
    /// Its methods panic if `x` does not have [`Features::n_inputs`] columns; check with
    /// [`Features::check_inputs`] first.
    pub fn evaluator<'a>(&'a self, x: ArrayView2<'a, f64>) -> BlockEvaluator<'a> {
        BlockEvaluator {
            features: self,
            x,
            rows: 0..0,
            cache: Vec::new(),
            filled: vec![false; self.factors.len()],
        }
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

/// Evaluates the columns of [`Features`] on blocks of rows (from [`Features::evaluator`]).
///
/// A term that is not a product is evaluated straight into its column; a product multiplies
/// its factors' columns, each distinct factor evaluated once per block of rows and kept until
/// another block is asked for — so `x^2*sin(y)` and `x^2*cos(y)` evaluate `x^2` once.
#[derive(Debug)]
pub struct BlockEvaluator<'a> {
    features: &'a Features,
    x: ArrayView2<'a, f64>,
    rows: Range<usize>,
    /// Factor columns of the current block, one after another (`rows.len()` each).
    cache: Vec<f64>,
    filled: Vec<bool>,
}

impl BlockEvaluator<'_> {
    /// Writes column `j` of Ψ for the rows `rows` of the inputs into `out`
    /// (`out.len() == rows.len()`).
    ///
    /// # Panics
    /// If `j` is not a column, `rows` is not within the inputs' rows or `out` is shorter.
    pub fn column_into(&mut self, rows: Range<usize>, j: usize, out: &mut [f64]) {
        let x = self.x.slice(s![rows.clone(), ..]);
        let n = rows.len();
        match &self.features.columns[j] {
            Column::Direct => self.features.terms[j].eval_into(x, out),
            Column::Product(factors) => {
                if self.rows != rows {
                    self.rows = rows;
                    self.cache.resize(self.features.factors.len() * n, 0.0);
                    self.filled.fill(false);
                }
                let out = &mut out[..n];
                for (i, &k) in factors.iter().enumerate() {
                    let col = &mut self.cache[k * n..(k + 1) * n];
                    if !self.filled[k] {
                        self.features.factors[k].eval_into(x, col);
                        self.filled[k] = true;
                    }
                    if i == 0 {
                        out.copy_from_slice(col);
                    } else {
                        out.iter_mut().zip(col.iter()).for_each(|(o, v)| *o *= v);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn block_evaluation_equals_each_term_alone() {
        let mut registry = CustomRegistry::new();
        registry
            .register("hyp", 2, Arc::new(|a: &[f64]| a[0].hypot(a[1])))
            .unwrap();
        let sin = |input, frequency| Term::Sin {
            input,
            frequency,
            degrees: input == 1,
        };
        let sq = Term::Monomial {
            factors: vec![(0, 2)],
        };
        let terms = vec![
            Term::Constant,
            Term::linear(0),
            sin(1, 1.0),
            Term::product(vec![sq.clone(), sin(1, 1.0)]),
            Term::product(vec![sq.clone(), sin(1, 2.0)]),
            Term::product(vec![
                registry.term("hyp", vec![0, 1]).unwrap(),
                Term::linear(1),
            ]),
            registry.term("hyp", vec![1, 0]).unwrap(),
        ];
        let f = Features::new(terms.clone(), 2).unwrap();
        // x^2, sin(x1), sin(2*x1), x1, hyp(x0,x1): each shared factor once.
        assert_eq!(f.factors.len(), 5);
        let m = 2500;
        let x = Array2::from_shape_fn((m, 2), |(r, c)| (r as f64 * 0.37 + c as f64).sin() * 40.0);
        let psi = f.eval(x.view()).unwrap();
        let mut col = vec![0.0; m];
        for (j, t) in terms.iter().enumerate() {
            t.eval_into(x.view(), &mut col);
            for r in 0..m {
                assert_eq!(psi[(r, j)].to_bits(), col[r].to_bits(), "{j} {r}");
            }
        }
        // The same columns through an evaluator on odd blocks.
        let mut ev = f.evaluator(x.view());
        let mut out = vec![0.0; 7];
        for j in (0..terms.len()).rev() {
            ev.column_into(3..10, j, &mut out);
            assert_eq!(out, psi.slice(s![3..10, j]).to_vec());
        }
    }

    #[test]
    fn unbound_custom_terms_are_refused() {
        let t = Term::Custom {
            name: "g".into(),
            inputs: vec![0],
            function: Default::default(),
        };
        let e = Features::new(vec![t.clone()], 1).unwrap_err().to_string();
        assert!(e.contains("\"g\" is not bound"), "{e}");
        let e = Features::with_registry(vec![t], 1, &CustomRegistry::new())
            .unwrap_err()
            .to_string();
        assert!(e.contains("registered: none"), "{e}");
    }
}
