//! Libraries of user functions registered in a [`CustomRegistry`].

use serde::{Deserialize, Serialize};
use sins_core::{CoreError, CustomRegistry, Library, Result, Term};

use crate::LibraryConfig;

/// One custom term: the registered function `function` applied to `inputs`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct CustomTerm {
    /// The function's name in the registry.
    pub function: String,
    /// The input indices it reads, in its argument order.
    pub inputs: Vec<usize>,
}

/// A library of custom terms, each a registered function of chosen inputs. Its terms are
/// bound to the registry's functions; a model that uses them is read back with
/// `SparseModel::load_with` and the same registry.
///
/// ```
/// use std::sync::Arc;
/// use sins_core::{CustomRegistry, Library};
/// use sins_library::{CustomTerm, CustomTerms};
/// let mut registry = CustomRegistry::new();
/// registry.register("exp", 1, Arc::new(|a: &[f64]| a[0].exp())).unwrap();
/// let lib = CustomTerms::new(vec![CustomTerm { function: "exp".into(), inputs: vec![1] }], &registry).unwrap();
/// let names: Vec<String> = ["a", "b"].iter().map(|s| s.to_string()).collect();
/// assert_eq!(lib.terms(2).unwrap()[0].name(&names), "exp(b)");
/// ```
#[derive(Debug, Clone)]
pub struct CustomTerms {
    terms: Vec<CustomTerm>,
    registry: CustomRegistry,
}

impl CustomTerms {
    /// The library of `terms`, their functions taken from `registry`.
    ///
    /// # Errors
    /// No terms, or a function the registry lacks or that takes another number of inputs.
    pub fn new(terms: Vec<CustomTerm>, registry: &CustomRegistry) -> Result<Self> {
        if terms.is_empty() {
            return Err(CoreError::invalid(
                "terms",
                "none",
                "a custom library needs at least one term",
            ));
        }
        for t in &terms {
            registry.term(&t.function, t.inputs.clone())?;
        }
        Ok(Self {
            terms,
            registry: registry.clone(),
        })
    }

    /// The terms' specifications.
    pub fn specs(&self) -> &[CustomTerm] {
        &self.terms
    }
}

impl Library for CustomTerms {
    fn terms(&self, n_inputs: usize) -> Result<Vec<Term>> {
        let terms = self
            .terms
            .iter()
            .map(|t| {
                if let Some(&i) = t.inputs.iter().find(|&&i| i >= n_inputs) {
                    return Err(CoreError::invalid(
                        "inputs",
                        i,
                        format!(
                            "the custom term {} reads input {i}, but there are {n_inputs} inputs",
                            t.function
                        ),
                    ));
                }
                self.registry.term(&t.function, t.inputs.clone())
            })
            .collect::<Result<Vec<_>>>()?;
        crate::canonical::finish(terms)
    }

    fn describe(&self) -> String {
        let terms: Vec<String> = self
            .terms
            .iter()
            .map(|t| format!("{}{:?}", t.function, t.inputs))
            .collect();
        format!("custom({})", terms.join(", "))
    }

    fn config(&self) -> serde_json::Value {
        LibraryConfig::Custom {
            terms: self.terms.clone(),
        }
        .to_value()
    }
}
