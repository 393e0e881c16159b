//! Candidate functions of the inputs, as structured values.
//!
//! A [`Term`] knows how to evaluate itself and how to name itself from the input names, so a
//! library's column names and its columns come from one place and cannot disagree. Terms are
//! serialisable: a saved model carries its terms and can be applied without the library that
//! made them.

use std::cmp::Ordering;
use std::collections::BTreeMap;

use ndarray::ArrayView2;
use serde::{Deserialize, Serialize};

use crate::custom::{Binding, is_function_name};

/// The largest power of one input in a monomial: far beyond any library's degree, and small
/// enough that evaluating it stays exact integer arithmetic on the exponent.
pub const MAX_POWER: u32 = 64;

/// One candidate function ψ(x) of the input vector x.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum Term {
    /// The constant 1.
    Constant,
    /// ∏ x_i^p_i: `(input index, power)` pairs with distinct indices in increasing order and
    /// powers ≥ 1.
    Monomial {
        /// `(input index, power)` pairs.
        factors: Vec<(usize, u32)>,
    },
    /// sin(f·x_i), or sin(f·π/180·x_i) for an input in degrees.
    Sin {
        /// Input index.
        input: usize,
        /// Frequency f.
        frequency: f64,
        /// The input is an angle in degrees, converted to radians inside the term; the name
        /// stays `sin(x_roll)`.
        #[serde(default, skip_serializing_if = "is_false")]
        degrees: bool,
    },
    /// cos(f·x_i), or cos(f·π/180·x_i) for an input in degrees.
    Cos {
        /// Input index.
        input: usize,
        /// Frequency f.
        frequency: f64,
        /// As for [`Term::Sin`].
        #[serde(default, skip_serializing_if = "is_false")]
        degrees: bool,
    },
    /// A user function of some inputs, named `name(x_a,x_b)`, evaluated by the function a
    /// [`crate::CustomRegistry`] holds under `name` (see [`crate::CustomRegistry::bind`]).
    Custom {
        /// The function's registered name.
        name: String,
        /// The input indices it reads, in its argument order.
        inputs: Vec<usize>,
        /// The function, once bound; not stored in files.
        #[serde(skip)]
        function: Binding,
    },
    /// The product of other terms (a tensor-product library's columns). In canonical form
    /// ([`Term::canonical`]) it is flat, has at least two factors, no constant, at most one
    /// monomial, and its factors are sorted.
    Product {
        /// The factors, in order.
        factors: Vec<Term>,
    },
}

fn is_false(b: &bool) -> bool {
    !*b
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
            Self::Custom { name, .. } if !is_function_name(name) => Err(format!(
                "the custom function name \"{name}\" must be a letter or '_' followed by \
                 letters, digits or '_', and not sin or cos"
            )),
            Self::Custom { name, inputs, .. } if inputs.is_empty() => {
                Err(format!("the custom term {name} needs at least one input"))
            }
            Self::Custom { .. } => Ok(()),
            Self::Product { factors } if factors.is_empty() => {
                Err("a product needs at least one factor".into())
            }
            Self::Product { factors } => {
                factors.iter().try_for_each(Self::check)?;
                let canonical = self.canonical();
                if *self == canonical {
                    Ok(())
                } else {
                    Err(format!(
                        "a product must be in canonical form (flat, no constant factor, one \
                         monomial at most, factors sorted); this one is {}",
                        canonical.name(&[])
                    ))
                }
            }
        }
    }

    /// The one canonical form of the function: a monomial's factors sorted by input with equal
    /// inputs merged into one power (`x*x` is `x^2`) and zero powers dropped; a product
    /// flattened, its constant factors dropped, its monomial factors multiplied into one
    /// monomial and its factors sorted ([`Term::canonical_cmp`]); a product of nothing is the
    /// constant and a product of one factor that factor. Powers that overflow saturate, and
    /// [`Term::check`] then refuses them.
    pub fn canonical(&self) -> Self {
        match self {
            Self::Monomial { factors } => monomial_of(factors.iter().copied()),
            Self::Product { factors } => {
                let mut leaves = Vec::new();
                flatten_into(factors, &mut leaves);
                let mut powers = Vec::new();
                let mut others = Vec::new();
                for leaf in leaves {
                    match leaf {
                        Self::Constant => {}
                        Self::Monomial { factors } => powers.extend(factors),
                        other => others.push(other),
                    }
                }
                let monomial = monomial_of(powers);
                if !monomial.is_constant() {
                    others.push(monomial);
                }
                others.sort_by(Self::canonical_cmp);
                match others.len() {
                    0 => Self::Constant,
                    1 => others.remove(0),
                    _ => Self::Product { factors: others },
                }
            }
            other => other.clone(),
        }
    }

    /// The order of factors in a canonical product: constant, monomials, sines, cosines,
    /// custom terms, products; within a kind by input, then frequency (unit, name).
    pub fn canonical_cmp(&self, other: &Self) -> Ordering {
        fn rank(t: &Term) -> u8 {
            match t {
                Term::Constant => 0,
                Term::Monomial { .. } => 1,
                Term::Sin { .. } => 2,
                Term::Cos { .. } => 3,
                Term::Custom { .. } => 4,
                Term::Product { .. } => 5,
            }
        }
        match (self, other) {
            (Self::Monomial { factors: a }, Self::Monomial { factors: b }) => a.cmp(b),
            (
                Self::Sin {
                    input: i,
                    frequency: f,
                    degrees: d,
                },
                Self::Sin {
                    input: j,
                    frequency: g,
                    degrees: e,
                },
            )
            | (
                Self::Cos {
                    input: i,
                    frequency: f,
                    degrees: d,
                },
                Self::Cos {
                    input: j,
                    frequency: g,
                    degrees: e,
                },
            ) => i.cmp(j).then(f.total_cmp(g)).then(d.cmp(e)),
            (
                Self::Custom {
                    name: a, inputs: i, ..
                },
                Self::Custom {
                    name: b, inputs: j, ..
                },
            ) => i.cmp(j).then_with(|| a.cmp(b)),
            (Self::Product { factors: a }, Self::Product { factors: b }) => a
                .iter()
                .zip(b)
                .map(|(x, y)| x.canonical_cmp(y))
                .find(|o| o.is_ne())
                .unwrap_or_else(|| a.len().cmp(&b.len())),
            _ => rank(self).cmp(&rank(other)),
        }
    }

    /// The same function of other inputs: input `i` becomes `map[i]`, in canonical form (a
    /// sub-library on chosen inputs placed among all of them).
    ///
    /// # Panics
    /// If the term reads an input `≥ map.len()`.
    pub fn map_inputs(&self, map: &[usize]) -> Self {
        match self {
            Self::Constant => Self::Constant,
            Self::Monomial { factors } => monomial_of(factors.iter().map(|&(i, p)| (map[i], p))),
            Self::Sin {
                input,
                frequency,
                degrees,
            } => Self::Sin {
                input: map[*input],
                frequency: *frequency,
                degrees: *degrees,
            },
            Self::Cos {
                input,
                frequency,
                degrees,
            } => Self::Cos {
                input: map[*input],
                frequency: *frequency,
                degrees: *degrees,
            },
            Self::Custom {
                name,
                inputs,
                function,
            } => Self::Custom {
                name: name.clone(),
                inputs: inputs.iter().map(|&i| map[i]).collect(),
                function: function.clone(),
            },
            Self::Product { factors } => {
                Self::product(factors.iter().map(|f| f.map_inputs(map)).collect())
            }
        }
    }

    /// The product of `factors` in canonical form (see [`Term::canonical`]).
    pub fn product(factors: Vec<Self>) -> Self {
        Self::Product { factors }.canonical()
    }

    /// Whether evaluating the term needs a function bound from a registry that is not bound:
    /// the first such custom function's name.
    pub fn unbound_function(&self) -> Option<&str> {
        match self {
            Self::Custom { name, function, .. } if function.get().is_none() => Some(name),
            Self::Product { factors } => factors.iter().find_map(Self::unbound_function),
            _ => None,
        }
    }

    /// The largest input index the term reads, if any.
    pub fn max_input(&self) -> Option<usize> {
        match self {
            Self::Constant => None,
            Self::Monomial { factors } => factors.iter().map(|&(i, _)| i).max(),
            Self::Sin { input, .. } | Self::Cos { input, .. } => Some(*input),
            Self::Custom { inputs, .. } => inputs.iter().copied().max(),
            Self::Product { factors } => factors.iter().filter_map(Self::max_input).max(),
        }
    }

    /// Whether the term is the constant 1 (the unpenalised intercept for solvers that care).
    pub fn is_constant(&self) -> bool {
        match self {
            Self::Constant => true,
            Self::Monomial { factors } => factors.is_empty(),
            Self::Product { factors } => factors.iter().all(Self::is_constant),
            Self::Sin { .. } | Self::Cos { .. } | Self::Custom { .. } => false,
        }
    }

    /// The term's display name built from the input names: `1`, `x`, `x*y`, `x^2`,
    /// `sin(x)`, `cos(2*x)`, `f(x,y)` for a custom function `f`. An input in degrees is named
    /// as it is (`sin(x_roll)` is the sine of the roll angle).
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
                ..
            } => format!("sin({})", scaled(*frequency, &input(*i))),
            Self::Cos {
                input: i,
                frequency,
                ..
            } => format!("cos({})", scaled(*frequency, &input(*i))),
            Self::Custom { name, inputs, .. } => format!(
                "{name}({})",
                inputs
                    .iter()
                    .map(|&i| input(i))
                    .collect::<Vec<_>>()
                    .join(",")
            ),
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
    /// A custom term whose function is not bound evaluates to NaN ([`crate::Features::new`]
    /// refuses such terms, so a model never meets one).
    ///
    /// # Panics
    /// If `out` is shorter than `x.nrows()` or the term reads an input column `x` lacks; callers
    /// check both once ([`crate::Features::new`] checks the inputs).
    pub fn eval_into(&self, x: ArrayView2<'_, f64>, out: &mut [f64]) {
        let out = &mut out[..x.nrows()];
        match self {
            Self::Constant => out.fill(1.0),
            Self::Monomial { factors } => {
                // The first factor writes and the others multiply, in one pass when there are
                // two: no pass filling ones first (1·v = v exactly, so the values are those of
                // multiplying into ones), which made the degree-2 library a third cheaper.
                // A contiguous column (column-major data) takes the slice path, which the
                // compiler vectorises; ndarray's general iterator does not (it made this
                // several times slower: about half of the whole Gram pass).
                let column = |i: usize| x.column(i);
                match factors.as_slice() {
                    [] => out.fill(1.0),
                    &[(i, 1), (j, 1)] => match (column(i).as_slice(), column(j).as_slice()) {
                        (Some(a), Some(b)) => {
                            product_into(out, a.iter().copied(), b.iter().copied())
                        }
                        _ => {
                            product_into(out, column(i).iter().copied(), column(j).iter().copied())
                        }
                    },
                    [(i, p), rest @ ..] => {
                        match column(*i).as_slice() {
                            Some(col) => power_into(out, col.iter().copied(), *p),
                            None => power_into(out, column(*i).iter().copied(), *p),
                        }
                        for &(i, p) in rest {
                            match column(i).as_slice() {
                                Some(col) => mul_power(out, col.iter().copied(), p),
                                None => mul_power(out, column(i).iter().copied(), p),
                            }
                        }
                    }
                }
            }
            Self::Sin {
                input,
                frequency,
                degrees,
            } => {
                let f = angular(*frequency, *degrees);
                for (o, &v) in out.iter_mut().zip(x.column(*input).iter()) {
                    *o = (f * v).sin();
                }
            }
            Self::Cos {
                input,
                frequency,
                degrees,
            } => {
                let f = angular(*frequency, *degrees);
                for (o, &v) in out.iter_mut().zip(x.column(*input).iter()) {
                    *o = (f * v).cos();
                }
            }
            Self::Custom {
                inputs, function, ..
            } => match function.get() {
                Some(f) => {
                    let mut args = vec![0.0; inputs.len()];
                    for (r, o) in out.iter_mut().enumerate() {
                        for (a, &i) in args.iter_mut().zip(inputs) {
                            *a = x[(r, i)];
                        }
                        *o = f(&args);
                    }
                }
                None => out.fill(f64::NAN),
            },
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

/// The factor applied to an input: the frequency, times π/180 for an input in degrees.
fn angular(frequency: f64, degrees: bool) -> f64 {
    if degrees {
        frequency.to_radians()
    } else {
        frequency
    }
}

/// The canonical monomial of `(input, power)` pairs in any order: sorted, equal inputs merged,
/// zero powers dropped; no factor left is the constant.
fn monomial_of(pairs: impl IntoIterator<Item = (usize, u32)>) -> Term {
    let mut powers = BTreeMap::<usize, u32>::new();
    for (i, p) in pairs {
        let e = powers.entry(i).or_insert(0);
        *e = e.saturating_add(p);
    }
    let factors: Vec<(usize, u32)> = powers.into_iter().filter(|&(_, p)| p > 0).collect();
    if factors.is_empty() {
        Term::Constant
    } else {
        Term::Monomial { factors }
    }
}

/// The canonical leaves of nested products, in order.
fn flatten_into(factors: &[Term], out: &mut Vec<Term>) {
    for f in factors {
        match f {
            Term::Product { factors } => flatten_into(factors, out),
            leaf => out.push(leaf.canonical()),
        }
    }
}

/// `out[r] = col[r]^p`, with the power chosen once outside the loop.
#[inline(always)]
fn power_into(out: &mut [f64], col: impl Iterator<Item = f64>, p: u32) {
    match p {
        1 => out.iter_mut().zip(col).for_each(|(o, v)| *o = v),
        2 => out.iter_mut().zip(col).for_each(|(o, v)| *o = v * v),
        _ => out.iter_mut().zip(col).for_each(|(o, v)| *o = powi(v, p)),
    }
}

/// `out[r] = a[r]·b[r]`.
#[inline(always)]
fn product_into(out: &mut [f64], a: impl Iterator<Item = f64>, b: impl Iterator<Item = f64>) {
    out.iter_mut()
        .zip(a.zip(b))
        .for_each(|(o, (a, b))| *o = a * b);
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
mod tests;
