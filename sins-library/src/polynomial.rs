//! Polynomial libraries: all monomials of the inputs up to a degree.

use serde::{Deserialize, Serialize};
use sins_core::{CoreError, Library, Result, Term};

use crate::LibraryConfig;
use crate::canonical::check_count;

/// The largest degree accepted. Beyond it the number of terms and the conditioning of Ψ make
/// least squares meaningless in double precision for data in physical units.
pub const MAX_DEGREE: u32 = 6;

/// All monomials of the inputs up to `degree`, in graded lexicographic order — the paper's
/// order, and scikit-learn's `PolynomialFeatures`: 1, x1, …, xn, x1², x1x2, …, x1xn, x2², …,
/// xn², then the cubes in the same pattern.
///
/// For 6 inputs at degree 2 this is the paper's 28-term library:
/// ```
/// use sins_core::Library;
/// use sins_library::Polynomial;
/// let lib = Polynomial { degree: 2, include_bias: true, interaction_only: false };
/// let terms = lib.terms(6).unwrap();
/// assert_eq!(terms.len(), 28);
/// let names: Vec<String> = ["a", "b"].iter().map(|s| s.to_string()).collect();
/// let two = lib.terms(2).unwrap();
/// let shown: Vec<String> = two.iter().map(|t| t.name(&names)).collect();
/// assert_eq!(shown, ["1", "a", "b", "a^2", "a*b", "b^2"]);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Polynomial {
    /// Highest total degree, 1 ..= [`MAX_DEGREE`].
    pub degree: u32,
    /// Whether the constant term 1 comes first.
    pub include_bias: bool,
    /// Only products of distinct inputs (no powers above one).
    pub interaction_only: bool,
}

impl Default for Polynomial {
    /// The paper's library: degree 2 with the constant and all cross terms.
    fn default() -> Self {
        Self {
            degree: 2,
            include_bias: true,
            interaction_only: false,
        }
    }
}

impl Polynomial {
    /// A polynomial library of `degree` with the constant and all cross terms.
    ///
    /// # Errors
    /// A degree outside 1 ..= [`MAX_DEGREE`].
    pub fn new(degree: u32) -> Result<Self> {
        let p = Self {
            degree,
            ..Self::default()
        };
        p.check_degree()?;
        Ok(p)
    }

    pub(crate) fn check_degree(&self) -> Result<()> {
        if (1..=MAX_DEGREE).contains(&self.degree) {
            Ok(())
        } else {
            Err(CoreError::invalid(
                "degree",
                self.degree,
                format!("the polynomial degree must be between 1 and {MAX_DEGREE}"),
            ))
        }
    }
}

impl Polynomial {
    /// The number of terms for `n_inputs` inputs, by the closed form: Σ_{d ≤ degree} C(n+d−1, d)
    /// monomials of each degree d (C(n, d) when `interaction_only`), the constant included when
    /// `include_bias`.
    ///
    /// # Errors
    /// A degree out of range.
    pub(crate) fn count(&self, n_inputs: usize) -> Result<u128> {
        self.check_degree()?;
        let n = n_inputs as u128;
        // C(a, k) for the small k ≤ MAX_DEGREE, saturating.
        let binom = |a: u128, k: u128| {
            if k > a {
                return 0;
            }
            (0..k).fold(1u128, |acc, i| acc.saturating_mul(a - i) / (i + 1))
        };
        let per_degree = (1..=u128::from(self.degree)).map(|d| {
            if self.interaction_only {
                binom(n, d)
            } else {
                binom((n + d).saturating_sub(1), d)
            }
        });
        Ok(per_degree.fold(u128::from(self.include_bias), u128::saturating_add))
    }
}

impl Library for Polynomial {
    fn terms(&self, n_inputs: usize) -> Result<Vec<Term>> {
        check_count(self.count(n_inputs)?, "polynomial")?;
        if n_inputs == 0 {
            return Err(CoreError::invalid(
                "inputs",
                0,
                "a polynomial library needs at least one input",
            ));
        }
        let mut terms = Vec::new();
        if self.include_bias {
            terms.push(Term::Constant);
        }
        let mut combo: Vec<usize> = Vec::with_capacity(self.degree as usize);
        for d in 1..=self.degree as usize {
            combo.clear();
            self.push_combinations(n_inputs, d, 0, &mut combo, &mut terms);
        }
        Ok(terms)
    }

    fn describe(&self) -> String {
        format!(
            "polynomial(degree={}, include_bias={}, interaction_only={})",
            self.degree, self.include_bias, self.interaction_only
        )
    }

    fn config(&self) -> serde_json::Value {
        LibraryConfig::Polynomial(*self).to_value()
    }
}

impl Polynomial {
    /// Appends, in lexicographic order, every non-decreasing (strictly increasing when
    /// `interaction_only`) index sequence of length `d` that extends `combo` with indices
    /// ≥ `from`.
    fn push_combinations(
        &self,
        n: usize,
        d: usize,
        from: usize,
        combo: &mut Vec<usize>,
        out: &mut Vec<Term>,
    ) {
        if combo.len() == d {
            out.push(monomial(combo));
            return;
        }
        for i in from..n {
            combo.push(i);
            let next = if self.interaction_only { i + 1 } else { i };
            self.push_combinations(n, d, next, combo, out);
            combo.pop();
        }
    }
}

/// The monomial of a sorted index sequence: runs of equal indices become powers.
fn monomial(indices: &[usize]) -> Term {
    let mut factors: Vec<(usize, u32)> = Vec::new();
    for &i in indices {
        match factors.last_mut() {
            Some((j, p)) if *j == i => *p += 1,
            _ => factors.push((i, 1)),
        }
    }
    Term::Monomial { factors }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(n: usize) -> Vec<String> {
        ["x_tx", "x_ty", "x_tz", "x_roll", "x_pitch", "x_yaw"][..n]
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    fn shown(p: Polynomial, n: usize) -> Vec<String> {
        let names = names(n);
        p.terms(n).unwrap().iter().map(|t| t.name(&names)).collect()
    }

    #[test]
    fn the_papers_28_terms_in_order() {
        let s = shown(Polynomial::default(), 6);
        assert_eq!(s.len(), 28);
        assert_eq!(
            &s[..8],
            [
                "1", "x_tx", "x_ty", "x_tz", "x_roll", "x_pitch", "x_yaw", "x_tx^2"
            ]
        );
        assert_eq!(
            &s[8..13],
            [
                "x_tx*x_ty",
                "x_tx*x_tz",
                "x_tx*x_roll",
                "x_tx*x_pitch",
                "x_tx*x_yaw"
            ]
        );
        assert_eq!(s[13], "x_ty^2");
        assert_eq!(&s[25..], ["x_pitch^2", "x_pitch*x_yaw", "x_yaw^2"]);
    }

    #[test]
    fn counts_match_binomials() {
        // C(n + d, d) monomials of degree ≤ d in n variables.
        fn binom(n: usize, k: usize) -> usize {
            (0..k).fold(1, |acc, i| acc * (n - i) / (i + 1))
        }
        for n in 1..=6 {
            for d in 1..=4u32 {
                let p = Polynomial {
                    degree: d,
                    include_bias: true,
                    interaction_only: false,
                };
                assert_eq!(p.terms(n).unwrap().len(), binom(n + d as usize, d as usize));
                let q = Polynomial {
                    degree: d,
                    include_bias: false,
                    interaction_only: true,
                };
                let expect: usize = (1..=d as usize)
                    .map(|k| if k <= n { binom(n, k) } else { 0 })
                    .sum();
                assert_eq!(q.terms(n).unwrap().len(), expect);
            }
        }
    }

    #[test]
    fn higher_powers_and_interaction_only() {
        let p = Polynomial {
            degree: 3,
            include_bias: false,
            interaction_only: false,
        };
        let s = shown(p, 2);
        assert_eq!(
            s,
            [
                "x_tx",
                "x_ty",
                "x_tx^2",
                "x_tx*x_ty",
                "x_ty^2",
                "x_tx^3",
                "x_tx^2*x_ty",
                "x_tx*x_ty^2",
                "x_ty^3"
            ]
        );
        let q = Polynomial {
            degree: 3,
            include_bias: true,
            interaction_only: true,
        };
        assert_eq!(
            shown(q, 3),
            [
                "1",
                "x_tx",
                "x_ty",
                "x_tz",
                "x_tx*x_ty",
                "x_tx*x_tz",
                "x_ty*x_tz",
                "x_tx*x_ty*x_tz"
            ]
        );
    }

    #[test]
    fn rejects_bad_degrees() {
        for d in [0, 7, 100] {
            let e = Polynomial {
                degree: d,
                ..Polynomial::default()
            }
            .terms(6)
            .unwrap_err();
            assert!(e.to_string().contains("degree"), "{e}");
            assert!(!e.to_string().contains("--degree"), "{e}");
            assert!(Polynomial::new(d).is_err());
        }
        assert!(Polynomial::default().terms(0).is_err());
    }
}
