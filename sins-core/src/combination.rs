//! `Ψ(X)·C` without Ψ whole: a model's predictions from its library's terms, a block of rows
//! at a time.
//!
//! Forming Ψ whole costs rows × terms of memory, which a model of many terms (a hand-made file,
//! a wide library) turns into gigabytes for a modest file, while its predictions need rows ×
//! targets. Each block is multiplied as the whole was (the same products, summed in the same
//! order for each row), and every term is evaluated: one that is not finite makes the row's
//! predictions NaN even where its coefficient is zero, as `0 · inf` does, so that the input
//! is refused (see [`Features::first_non_finite`]) rather than half used.

use ndarray::{Array2, ArrayView1, ArrayView2, Axis, ShapeBuilder, s};

use crate::error::{CoreError, Result};
use crate::library::Features;

/// The most memory a block of Ψ takes: the paper's 28 terms go 512 rows at a time (the cap),
/// 100 000 terms 5 at a time.
const BLOCK_BYTES: usize = 4 << 20;

/// The most rows in a block.
const MAX_BLOCK_ROWS: usize = 512;

impl Features {
    /// `Ψ(x)·coefficients` (one row per term, one column per target), a block of rows at a
    /// time, in the memory of the result and one block of Ψ of at most 4 MiB.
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
        let n = self.n_terms();
        if coefficients.nrows() != n {
            return Err(CoreError::Shape(format!(
                "the library has {n} terms, the coefficients {} rows",
                coefficients.nrows()
            )));
        }
        let m = x.nrows();
        let rows = (BLOCK_BYTES / (n * size_of::<f64>())).clamp(1, MAX_BLOCK_ROWS);
        let mut out = Array2::zeros((m, coefficients.ncols()));
        let mut evaluator = self.evaluator(x);
        let mut psi = Array2::<f64>::zeros((rows.min(m), n).f());
        for start in (0..m).step_by(rows) {
            let block = start..(start + rows).min(m);
            let mut psi = psi.slice_mut(s![..block.len(), ..]);
            for (j, mut column) in psi.axis_iter_mut(Axis(1)).enumerate() {
                if let Some(column) = column.as_slice_mut() {
                    evaluator.column_into(block.clone(), j, column);
                }
            }
            out.slice_mut(s![block, ..]).assign(&psi.dot(&coefficients));
        }
        Ok(out)
    }

    /// The first row where [`Features::combine`] of `coef` (one target's coefficients) is not
    /// finite, with that value and the term to blame (`"its term x_tx^3 evaluates to inf"`,
    /// `"its term … times the coefficient … overflows"`, or the sum), or `None` when every
    /// value is finite. Term names are built from `input_names`. Meant for error messages: it
    /// favours clarity over speed, in the memory of one block.
    ///
    /// It never panics: when `x` does not have [`Features::n_inputs`] columns or `coef` one
    /// entry per term, [`Features::combine`] refuses the shapes and nothing is found (`None`),
    /// so check them first where they can differ.
    pub fn first_non_finite(
        &self,
        x: ArrayView2<'_, f64>,
        coef: ArrayView1<'_, f64>,
        input_names: &[String],
    ) -> Option<(usize, f64, String)> {
        let m = x.nrows();
        let coefficients = coef.insert_axis(Axis(1));
        let (row, value) = (0..m).step_by(MAX_BLOCK_ROWS).find_map(|start| {
            let rows = start..(start + MAX_BLOCK_ROWS).min(m);
            let block = self.combine(x.slice(s![rows, ..]), coefficients).ok()?;
            let r = block.iter().position(|v| !v.is_finite())?;
            Some((start + r, block[(r, 0)]))
        })?;
        let mut evaluator = self.evaluator(x);
        let mut v = [0.0];
        let cause = (0..self.n_terms())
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

    /// Against Ψ formed whole times the coefficients, bit for bit, on a number of rows that
    /// ends in a partial block.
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
        assert_eq!(got, want);
        assert!(f.combine(x.view(), c.slice(s![..4, ..])).is_err());
        assert!(f.combine(x.slice(s![.., ..1]), c.view()).is_err());
    }

    /// The first non-finite value and its cause, a term of zero coefficients too (its
    /// `0 · inf` is NaN).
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
        // (a^2·b is inf too, times its zero coefficient: NaN.)
        assert!(row == 700 && value.is_nan());
        assert!(cause.contains("a^2 evaluates to inf"), "{cause}");
        // Without a^2's coefficient, a^2 is still the first term that is not finite there.
        let coef = array![0.0, 1.0, 1.0, 0.0, 0.0];
        let (row, value, cause) = f.first_non_finite(x.view(), coef.view(), &names).unwrap();
        assert!(row == 700 && value.is_nan());
        assert!(cause.contains("a^2 evaluates to inf"), "{cause}");
        // Past it, b's infinity at row 900.
        let (row, _, cause) = f
            .first_non_finite(x.slice(s![701.., ..]), coef.view(), &names)
            .unwrap();
        assert_eq!(row, 199);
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
