//! Candidate functions of the inputs, as structured values.
//!
//! A [`Term`] knows how to evaluate itself and how to name itself from the input names, so a
//! library's column names and its columns come from one place and cannot disagree. Terms are
//! serialisable: a saved model carries its terms and can be applied without the library that
//! made them.

use ndarray::ArrayView2;
use serde::{Deserialize, Serialize};

/// The largest power of one input in a monomial: far beyond any library's degree, and small
/// enough that evaluating it stays exact integer arithmetic on the exponent.
pub const MAX_POWER: u32 = 64;

/// One candidate function ψ(x) of the input vector x.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Term {
    /// The constant 1.
    Constant,
    /// ∏ x_i^p_i: `(input index, power)` pairs with distinct indices in increasing order and
    /// powers ≥ 1.
    Monomial {
        /// `(input index, power)` pairs.
        factors: Vec<(usize, u32)>,
    },
    /// sin(f·x_i).
    Sin {
        /// Input index.
        input: usize,
        /// Frequency f.
        frequency: f64,
    },
    /// cos(f·x_i).
    Cos {
        /// Input index.
        input: usize,
        /// Frequency f.
        frequency: f64,
    },
    /// The product of other terms (a tensor-product library's columns).
    Product {
        /// The factors, in order.
        factors: Vec<Term>,
    },
}

impl Term {
    /// x_i: the monomial of degree one in input `i`.
    pub fn linear(input: usize) -> Self {
        Self::Monomial {
            factors: vec![(input, 1)],
        }
    }

    /// Checks that the term is in the one form the toolkit writes, so a model file edited by
    /// hand cannot mean something its name does not say: a monomial has at least one factor,
    /// its inputs strictly increasing (each input once) and powers in `1..=`[`MAX_POWER`]; a
    /// trigonometric term has a finite frequency; a product has factors, each valid.
    ///
    /// # Errors
    /// A sentence saying what is wrong.
    pub fn check(&self) -> Result<(), String> {
        match self {
            Self::Constant => Ok(()),
            Self::Monomial { factors } => {
                if factors.is_empty() {
                    return Err(
                        "a monomial needs at least one factor (the constant is {\"kind\": \"constant\"})"
                            .into(),
                    );
                }
                if let Some(w) = factors.windows(2).find(|w| w[0].0 >= w[1].0) {
                    return Err(format!(
                        "a monomial lists each input once, in increasing order; input {} follows \
                         input {} (write x*x as the power x^2)",
                        w[1].0, w[0].0
                    ));
                }
                match factors
                    .iter()
                    .find(|&&(_, p)| !(1..=MAX_POWER).contains(&p))
                {
                    Some(&(i, p)) => Err(format!(
                        "the power {p} of input {i} is outside 1..={MAX_POWER}"
                    )),
                    None => Ok(()),
                }
            }
            Self::Sin { frequency, .. } | Self::Cos { frequency, .. } if !frequency.is_finite() => {
                Err(format!("the frequency {frequency} is not finite"))
            }
            Self::Sin { .. } | Self::Cos { .. } => Ok(()),
            Self::Product { factors } if factors.is_empty() => {
                Err("a product needs at least one factor".into())
            }
            Self::Product { factors } => factors.iter().try_for_each(Self::check),
        }
    }

    /// The largest input index the term reads, if any.
    pub fn max_input(&self) -> Option<usize> {
        match self {
            Self::Constant => None,
            Self::Monomial { factors } => factors.iter().map(|&(i, _)| i).max(),
            Self::Sin { input, .. } | Self::Cos { input, .. } => Some(*input),
            Self::Product { factors } => factors.iter().filter_map(Self::max_input).max(),
        }
    }

    /// Whether the term is the constant 1 (the unpenalised intercept for solvers that care).
    pub fn is_constant(&self) -> bool {
        match self {
            Self::Constant => true,
            Self::Monomial { factors } => factors.is_empty(),
            Self::Product { factors } => factors.iter().all(Self::is_constant),
            Self::Sin { .. } | Self::Cos { .. } => false,
        }
    }

    /// The term's display name built from the input names: `1`, `x`, `x*y`, `x^2`,
    /// `sin(x)`, `cos(2*x)`.
    ///
    /// Input indices beyond `names` are shown as `x<i>` rather than failing, so a name can
    /// always be printed.
    pub fn name(&self, names: &[String]) -> String {
        let input = |i: usize| names.get(i).cloned().unwrap_or_else(|| format!("x{i}"));
        match self {
            Self::Constant => "1".to_owned(),
            Self::Monomial { factors } if factors.is_empty() => "1".to_owned(),
            Self::Monomial { factors } => factors
                .iter()
                .map(|&(i, p)| {
                    if p == 1 {
                        input(i)
                    } else {
                        format!("{}^{p}", input(i))
                    }
                })
                .collect::<Vec<_>>()
                .join("*"),
            Self::Sin {
                input: i,
                frequency,
            } => format!("sin({})", scaled(*frequency, &input(*i))),
            Self::Cos {
                input: i,
                frequency,
            } => format!("cos({})", scaled(*frequency, &input(*i))),
            Self::Product { factors } => {
                let parts: Vec<String> = factors
                    .iter()
                    .filter(|f| !f.is_constant())
                    .map(|f| f.name(names))
                    .collect();
                if parts.is_empty() {
                    "1".to_owned()
                } else {
                    parts.join("*")
                }
            }
        }
    }

    /// Evaluates the term on every row of `x` (rows = samples), writing into `out`
    /// (`out.len() == x.nrows()`).
    ///
    /// # Panics
    /// If `out` is shorter than `x.nrows()` or the term reads an input column `x` lacks; callers
    /// check both once ([`crate::Features::new`] checks the inputs).
    pub fn eval_into(&self, x: ArrayView2<'_, f64>, out: &mut [f64]) {
        let out = &mut out[..x.nrows()];
        match self {
            Self::Constant => out.fill(1.0),
            Self::Monomial { factors } => {
                out.fill(1.0);
                for &(i, p) in factors {
                    let col = x.column(i);
                    // A contiguous column (column-major data) takes the slice path, which the
                    // compiler vectorises; ndarray's general iterator does not (it made this
                    // several times slower: about half of the whole Gram pass).
                    match col.as_slice() {
                        Some(col) => mul_power(out, col.iter().copied(), p),
                        None => mul_power(out, col.iter().copied(), p),
                    }
                }
            }
            Self::Sin { input, frequency } => {
                for (o, &v) in out.iter_mut().zip(x.column(*input).iter()) {
                    *o = (frequency * v).sin();
                }
            }
            Self::Cos { input, frequency } => {
                for (o, &v) in out.iter_mut().zip(x.column(*input).iter()) {
                    *o = (frequency * v).cos();
                }
            }
            Self::Product { factors } => {
                out.fill(1.0);
                let mut buf = vec![0.0; out.len()];
                for f in factors {
                    f.eval_into(x, &mut buf);
                    for (o, b) in out.iter_mut().zip(&buf) {
                        *o *= b;
                    }
                }
            }
        }
    }
}

/// `out[r] *= col[r]^p`, with the power chosen once outside the loop.
#[inline(always)]
fn mul_power(out: &mut [f64], col: impl Iterator<Item = f64>, p: u32) {
    match p {
        1 => out.iter_mut().zip(col).for_each(|(o, v)| *o *= v),
        2 => out.iter_mut().zip(col).for_each(|(o, v)| *o *= v * v),
        _ => out.iter_mut().zip(col).for_each(|(o, v)| *o *= powi(v, p)),
    }
}

/// x^p by repeated multiplication: exact for the small integer powers of a library and faster
/// than `powi`'s general path in the inner loop.
#[inline]
fn powi(v: f64, p: u32) -> f64 {
    match p {
        1 => v,
        2 => v * v,
        3 => v * v * v,
        _ => v.powi(p as i32),
    }
}

fn scaled(frequency: f64, name: &str) -> String {
    if frequency == 1.0 {
        name.to_owned()
    } else {
        format!("{frequency}*{name}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    fn names() -> Vec<String> {
        vec!["x_tx".into(), "x_ty".into()]
    }

    #[test]
    fn names_follow_the_convention() {
        let n = names();
        assert_eq!(Term::Constant.name(&n), "1");
        assert_eq!(Term::linear(0).name(&n), "x_tx");
        let m = Term::Monomial {
            factors: vec![(0, 1), (1, 1)],
        };
        assert_eq!(m.name(&n), "x_tx*x_ty");
        let sq = Term::Monomial {
            factors: vec![(0, 2)],
        };
        assert_eq!(sq.name(&n), "x_tx^2");
        assert_eq!(
            Term::Monomial {
                factors: vec![(1, 3)]
            }
            .name(&n),
            "x_ty^3"
        );
        assert_eq!(
            Term::Sin {
                input: 1,
                frequency: 2.0
            }
            .name(&n),
            "sin(2*x_ty)"
        );
        let p = Term::Product {
            factors: vec![
                Term::Constant,
                sq.clone(),
                Term::Cos {
                    input: 1,
                    frequency: 1.0,
                },
            ],
        };
        assert_eq!(p.name(&n), "x_tx^2*cos(x_ty)");
    }

    #[test]
    fn evaluates_columns() {
        let x = array![[2.0, 3.0], [-1.0, 0.5]];
        let mut out = [0.0; 2];
        Term::Monomial {
            factors: vec![(0, 2), (1, 1)],
        }
        .eval_into(x.view(), &mut out);
        assert_eq!(out, [12.0, 0.5]);
        Term::Monomial {
            factors: vec![(0, 5)],
        }
        .eval_into(x.view(), &mut out);
        assert_eq!(out, [32.0, -1.0]);
        Term::Product {
            factors: vec![
                Term::linear(0),
                Term::Sin {
                    input: 1,
                    frequency: 0.0,
                },
            ],
        }
        .eval_into(x.view(), &mut out);
        assert_eq!(out, [0.0, 0.0]);
    }

    #[test]
    fn only_canonical_terms_pass_the_check() {
        let mono = |factors: Vec<(usize, u32)>| Term::Monomial { factors };
        assert!(mono(vec![(0, 1), (2, 3)]).check().is_ok());
        for bad in [
            mono(vec![]),
            mono(vec![(1, 1), (1, 1)]),
            mono(vec![(2, 1), (0, 1)]),
            mono(vec![(0, 0)]),
            mono(vec![(0, MAX_POWER + 1)]),
            Term::Sin {
                input: 0,
                frequency: f64::NAN,
            },
            Term::Product { factors: vec![] },
            Term::Product {
                factors: vec![Term::linear(0), mono(vec![])],
            },
        ] {
            assert!(bad.check().is_err(), "{bad:?}");
        }
        let e = mono(vec![(1, 1), (1, 1)]).check().unwrap_err();
        assert!(e.contains("x^2"), "{e}");
    }

    #[test]
    fn json_round_trip() {
        let t = Term::Product {
            factors: vec![
                Term::Monomial {
                    factors: vec![(0, 2)],
                },
                Term::Sin {
                    input: 1,
                    frequency: 0.5,
                },
            ],
        };
        let s = serde_json::to_string(&t).unwrap();
        assert_eq!(serde_json::from_str::<Term>(&s).unwrap(), t);
    }
}
