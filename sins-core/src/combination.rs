//! `Ψ(X)·C` without Ψ: a model's predictions from its library's terms, a block of rows at a
//! time, each term it uses evaluated once per block.
//!
//! Forming Ψ whole costs rows × terms of memory, which a model of many terms (a hand-made file,
//! a wide library) turns into gigabytes for a modest file, while its predictions need rows ×
//! targets. A term whose coefficients are all zero is not evaluated at all: the model does not
//! use it, so it cannot make a prediction non-finite either.

use ndarray::{Array2, ArrayView1, ArrayView2};

use crate::error::{CoreError, Result};
use crate::library::Features;

/// Rows per block: a block's term column and its targets' sums stay in the first-level cache.
const BLOCK_ROWS: usize = 512;

impl Features {
    /// `Ψ(x)·coefficients` (one row per term, one column per target), a block of rows at a
    /// time: each term with a nonzero coefficient for some target is evaluated once per block
    /// and `coefficient × value` added to those targets' sums, in term order. Memory: the
    /// result and one block.
    ///
    /// ```
    /// use ndarray::array;
    /// use sins_core::{Features, Term};
    /// let f = Features::new(vec![Term::Constant, Term::linear(0)], 1).unwrap();
    /// let y = f.combine(array![[1.0], [2.0]].view(), array![[3.0], [0.5]].view()).unwrap();
    /// assert_eq!(y, array![[3.5], [4.0]]);
    /// ```
    ///
    /// # Errors
    /// [`CoreError::Shape`] when `x` does not have [`Features::n_inputs`] columns or
    /// `coefficients` not [`Features::n_terms`] rows.
    pub fn combine(
        &self,
        x: ArrayView2<'_, f64>,
        coefficients: ArrayView2<'_, f64>,
    ) -> Result<Array2<f64>> {
        self.check_inputs(x)?;
        if coefficients.nrows() != self.n_terms() {
            return Err(CoreError::Shape(format!(
                "the library has {} terms, the coefficients {} rows",
                self.n_terms(),
                coefficients.nrows()
            )));
        }
        let (m, k) = (x.nrows(), coefficients.ncols());
        let used: Vec<usize> = (0..self.n_terms())
            .filter(|&j| coefficients.row(j).iter().any(|&c| c != 0.0))
            .collect();
        let mut out = Array2::zeros((m, k));
        let mut evaluator = self.evaluator(x);
        let mut column = vec![0.0; BLOCK_ROWS];
        // The block's sums, target by target (each contiguous).
        let mut sums = vec![0.0; BLOCK_ROWS * k];
        for start in (0..m).step_by(BLOCK_ROWS) {
            let n = BLOCK_ROWS.min(m - start);
            sums[..n * k].fill(0.0);
            for &j in &used {
                evaluator.column_into(start..start + n, j, &mut column[..n]);
                for (t, &c) in coefficients.row(j).iter().enumerate() {
                    if c != 0.0 {
                        let target = &mut sums[t * n..(t + 1) * n];
                        target
                            .iter_mut()
                            .zip(&column[..n])
                            .for_each(|(s, &v)| *s += c * v);
                    }
                }
            }
            for (t, target) in sums[..n * k].chunks_exact(n.max(1)).enumerate() {
                for (r, &s) in target.iter().enumerate() {
                    out[(start + r, t)] = s;
                }
            }
        }
        Ok(out)
    }

    /// The first row where [`Features::combine`] of `coef` (one target's coefficients) is not
    /// finite, with that value and the term to blame (`"its term x_tx^3 evaluates to inf"`,
    /// `"its term … times the coefficient … overflows"`, or the sum), or `None` when every
    /// value is finite. Term names are built from `input_names`. Meant for error messages: it
    /// favours clarity over speed, in the memory of one block.
    ///
    /// # Panics
    /// If `x` does not have [`Features::n_inputs`] columns or `coef` one entry per term.
    pub fn first_non_finite(
        &self,
        x: ArrayView2<'_, f64>,
        coef: ArrayView1<'_, f64>,
        input_names: &[String],
    ) -> Option<(usize, f64, String)> {
        let m = x.nrows();
        let coefficients = coef.insert_axis(ndarray::Axis(1));
        let (row, value) = (0..m).step_by(BLOCK_ROWS).find_map(|start| {
            let rows = start..BLOCK_ROWS.min(m - start) + start;
            let block = self
                .combine(x.slice(ndarray::s![rows, ..]), coefficients)
                .ok()?;
            let r = block.iter().position(|v| !v.is_finite())?;
            Some((start + r, block[(r, 0)]))
        })?;
        let mut evaluator = self.evaluator(x);
        let mut v = [0.0];
        let cause = (0..self.n_terms())
            .filter(|&j| coef[j] != 0.0)
            .find_map(|j| {
                evaluator.column_into(row..row + 1, j, &mut v);
                let (v, c) = (v[0], coef[j]);
                let name = self.terms()[j].name(input_names);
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
        Some((row, value, cause))
    }
}

#[cfg(test)]
mod tests {
    use ndarray::{Array2, array, s};

    use crate::library::Features;
    use crate::term::Term;

    fn features() -> Features {
        let square = Term::Monomial {
            factors: vec![(0, 2)],
        };
        let terms = vec![
            Term::Constant,
            Term::linear(0),
            Term::linear(1),
            square.clone(),
            Term::product(vec![square, Term::linear(1)]),
        ];
        Features::new(terms, 2).unwrap()
    }

    /// Against Ψ formed whole times the coefficients, on a number of rows that ends in a
    /// partial block; a term with only zero coefficients makes no difference.
    #[test]
    fn equals_psi_times_the_coefficients() {
        let f = features();
        let m = 1300;
        let x = Array2::from_shape_fn((m, 2), |(r, c)| ((r * 7 + c * 3) as f64 * 0.37).sin() * 9.0);
        let c = array![
            [0.5, -1.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [-0.25, 3.0, 0.0],
            [1e-3, 0.0, 7.0]
        ];
        let got = f.combine(x.view(), c.view()).unwrap();
        let want = f.eval(x.view()).unwrap().dot(&c);
        assert_eq!(got.dim(), (m, 3));
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() <= 1e-12 * w.abs().max(1.0), "{g} {w}");
        }
        assert!(f.combine(x.view(), c.slice(s![..4, ..])).is_err());
        assert!(f.combine(x.slice(s![.., ..1]), c.view()).is_err());
    }

    /// The first non-finite value and its cause; a term the coefficients do not use is not
    /// blamed.
    #[test]
    fn names_the_first_non_finite_row_and_its_term() {
        let f = features();
        let mut x = Array2::from_elem((1200, 2), 1.0);
        x[(700, 0)] = 1e200;
        x[(900, 1)] = f64::INFINITY;
        let names = vec!["a".to_string(), "b".to_string()];
        // a^2 overflows at row 700.
        let coef = array![0.0, 1.0, 0.0, 1.0, 0.0];
        let (row, value, cause) = f.first_non_finite(x.view(), coef.view(), &names).unwrap();
        assert_eq!((row, value), (700, f64::INFINITY));
        assert!(cause.contains("a^2 evaluates to inf"), "{cause}");
        // Without a^2 the first one is b's infinity at row 900.
        let coef = array![0.0, 1.0, 1.0, 0.0, 0.0];
        let (row, _, cause) = f.first_non_finite(x.view(), coef.view(), &names).unwrap();
        assert_eq!(row, 900);
        assert!(cause.contains("term b evaluates to inf"), "{cause}");
        // A huge coefficient times a finite value.
        let x = Array2::from_elem((3, 2), 10.0);
        let coef = array![0.0, f64::MAX, 0.0, 0.0, 0.0];
        let (row, _, cause) = f.first_non_finite(x.view(), coef.view(), &names).unwrap();
        assert_eq!(row, 0);
        assert!(cause.contains("times the coefficient"), "{cause}");
        let coef = array![1.0, 0.0, 0.0, 0.0, 0.0];
        assert!(f.first_non_finite(x.view(), coef.view(), &names).is_none());
    }
}
