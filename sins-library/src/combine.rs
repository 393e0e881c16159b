//! Concatenation (`a + b`) and tensor product (`a * b`) of libraries.

use std::ops::{Add, Mul};

use sins_core::{CoreError, Library, Result, Term};

use crate::canonical::{check_count, finish};

/// The terms of every part, in order, each function once: `poly:2 + trig:1`.
#[derive(Debug)]
pub struct Sum {
    parts: Vec<Box<dyn Library>>,
}

/// Every product of one term of each factor, in canonical form and each function once:
/// `poly:1 * trig:1` holds `sin(x)`, `x*sin(x)`, `x*sin(y)`, ….
#[derive(Debug)]
pub struct Tensor {
    factors: Vec<Box<dyn Library>>,
}

/// Refuses an empty list of libraries for the field `what`.
fn non_empty(libs: Vec<Box<dyn Library>>, what: &'static str) -> Result<Vec<Box<dyn Library>>> {
    if libs.is_empty() {
        Err(CoreError::invalid(
            what,
            "none",
            "needs at least one library",
        ))
    } else {
        Ok(libs)
    }
}

impl Sum {
    /// The concatenation of `parts`.
    ///
    /// # Errors
    /// No parts.
    pub fn new(parts: Vec<Box<dyn Library>>) -> Result<Self> {
        Ok(Self {
            parts: non_empty(parts, "parts")?,
        })
    }
}

impl Tensor {
    /// The tensor product of `factors`.
    ///
    /// # Errors
    /// No factors.
    pub fn new(factors: Vec<Box<dyn Library>>) -> Result<Self> {
        Ok(Self {
            factors: non_empty(factors, "factors")?,
        })
    }
}

fn describe_all(libs: &[Box<dyn Library>], op: &str) -> String {
    let parts: Vec<String> = libs.iter().map(|l| format!("({})", l.describe())).collect();
    parts.join(op)
}

fn configs(libs: &[Box<dyn Library>]) -> serde_json::Value {
    libs.iter().map(|l| l.config()).collect()
}

impl Library for Sum {
    fn terms(&self, n_inputs: usize) -> Result<Vec<Term>> {
        let mut terms = Vec::new();
        for part in &self.parts {
            let t = part.terms(n_inputs)?;
            check_count(terms.len() as u128 + t.len() as u128, "sum")?;
            terms.extend(t);
        }
        finish(terms)
    }

    fn describe(&self) -> String {
        describe_all(&self.parts, " + ")
    }

    fn config(&self) -> serde_json::Value {
        serde_json::json!({ "kind": "sum", "parts": configs(&self.parts) })
    }
}

impl Library for Tensor {
    fn terms(&self, n_inputs: usize) -> Result<Vec<Term>> {
        let mut terms = vec![Term::Constant];
        for factor in &self.factors {
            let t = factor.terms(n_inputs)?;
            check_count(terms.len() as u128 * t.len() as u128, "tensor product")?;
            let mut next = Vec::with_capacity(terms.len() * t.len());
            for a in &terms {
                for b in &t {
                    next.push(Term::product(vec![a.clone(), b.clone()]));
                }
            }
            terms = finish(next)?;
        }
        Ok(terms)
    }

    fn describe(&self) -> String {
        describe_all(&self.factors, " * ")
    }

    fn config(&self) -> serde_json::Value {
        serde_json::json!({ "kind": "tensor", "factors": configs(&self.factors) })
    }
}

/// `a + b` and `a * b` for every library of this crate.
macro_rules! operators {
    ($($t:ty),*) => {$(
        impl<R: Library + 'static> Add<R> for $t {
            type Output = Sum;
            fn add(self, rhs: R) -> Sum {
                Sum { parts: vec![Box::new(self), Box::new(rhs)] }
            }
        }
        impl<R: Library + 'static> Mul<R> for $t {
            type Output = Tensor;
            fn mul(self, rhs: R) -> Tensor {
                Tensor { factors: vec![Box::new(self), Box::new(rhs)] }
            }
        }
    )*};
}

operators!(
    crate::Polynomial,
    crate::Trigonometric,
    crate::CustomTerms,
    crate::Restricted,
    crate::Selected,
    Sum,
    Tensor
);
