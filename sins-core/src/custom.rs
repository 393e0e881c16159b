//! User functions as library terms: a registry of named functions, and the binding of a
//! [`Term::Custom`] to its function.
//!
//! A custom term is stored by name and inputs only (a function cannot be written to a file), so
//! a model that uses one is applied where the same registry is given: loading binds each custom
//! term to the registry's function of that name ([`crate::SparseModel::from_json_with`]) and
//! refuses the model, naming the function, where the registry lacks it.

use std::collections::BTreeMap;
use std::fmt;
use std::sync::Arc;

use crate::error::{CoreError, Result};
use crate::term::Term;

/// A custom term's function: its arguments are the values of the term's inputs in one row, in
/// the term's order.
pub type CustomFn = Arc<dyn Fn(&[f64]) -> f64 + Send + Sync>;

/// The function a [`Term::Custom`] evaluates, once bound from a registry. Two bindings always
/// compare equal: a custom term is identified by its name and inputs.
#[derive(Clone, Default)]
pub struct Binding(Option<CustomFn>);

impl Binding {
    /// The bound function, if any.
    pub fn get(&self) -> Option<&CustomFn> {
        self.0.as_ref()
    }
}

impl fmt::Debug for Binding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(if self.0.is_some() { "bound" } else { "unbound" })
    }
}

impl PartialEq for Binding {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// Whether `name` can name a custom function: a letter or `_`, then letters, digits or `_`, and
/// not `sin` or `cos` (so a term's name `f(x,y)` reads back one way).
pub fn is_function_name(name: &str) -> bool {
    let mut chars = name.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
        && name != "sin"
        && name != "cos"
}

/// Named user functions, each with its number of arguments.
///
/// ```
/// use std::sync::Arc;
/// use sins_core::CustomRegistry;
/// let mut registry = CustomRegistry::new();
/// registry.register("sinc", 1, Arc::new(|a: &[f64]| if a[0] == 0.0 { 1.0 } else { a[0].sin() / a[0] })).unwrap();
/// let term = registry.term("sinc", vec![3]).unwrap();
/// assert_eq!(term.name(&[]), "sinc(x3)");
/// ```
#[derive(Clone, Default)]
pub struct CustomRegistry {
    functions: BTreeMap<String, (usize, CustomFn)>,
}

impl fmt::Debug for CustomRegistry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_set().entries(self.functions.keys()).finish()
    }
}

impl CustomRegistry {
    /// An empty registry.
    pub fn new() -> Self {
        Self::default()
    }

    /// Registers `function` of `arity` arguments under `name`.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] for a name that [`is_function_name`] refuses, a name
    /// already registered, or an arity of 0.
    pub fn register(&mut self, name: &str, arity: usize, function: CustomFn) -> Result<()> {
        if !is_function_name(name) {
            return Err(CoreError::invalid(
                "name",
                name,
                "a custom function's name is a letter or '_' followed by letters, digits or \
                 '_', and not sin or cos",
            ));
        }
        if self.functions.contains_key(name) {
            return Err(CoreError::invalid(
                "name",
                name,
                "each custom function is registered once",
            ));
        }
        if arity == 0 {
            return Err(CoreError::invalid(
                "arity",
                0,
                "a custom function takes at least one input",
            ));
        }
        self.functions.insert(name.to_owned(), (arity, function));
        Ok(())
    }

    /// The registered names, in order.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.functions.keys().map(String::as_str)
    }

    /// The term applying the function `name` to `inputs`, bound.
    ///
    /// # Errors
    /// An unregistered name, or as many inputs as the function's arity.
    pub fn term(&self, name: &str, inputs: Vec<usize>) -> Result<Term> {
        let mut term = Term::Custom {
            name: name.to_owned(),
            inputs,
            function: Binding::default(),
        };
        self.bind(&mut term)?;
        Ok(term)
    }

    /// Binds every custom function in `term` (also inside products) to this registry's.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] naming the function when it is not registered or takes
    /// another number of inputs.
    pub fn bind(&self, term: &mut Term) -> Result<()> {
        match term {
            Term::Custom {
                name,
                inputs,
                function,
            } => {
                let Some((arity, f)) = self.functions.get(name.as_str()) else {
                    let known = self.names().collect::<Vec<_>>().join(", ");
                    return Err(CoreError::invalid(
                        "custom function",
                        name,
                        format!(
                            "it is not in the registry (registered: {}); give the registry \
                             that defines it",
                            if known.is_empty() { "none" } else { &known }
                        ),
                    ));
                };
                if *arity != inputs.len() {
                    return Err(CoreError::invalid(
                        "custom function",
                        name,
                        format!(
                            "it takes {arity} inputs, the term gives it {}",
                            inputs.len()
                        ),
                    ));
                }
                *function = Binding(Some(Arc::clone(f)));
                Ok(())
            }
            Term::Product { factors } => factors.iter_mut().try_for_each(|f| self.bind(f)),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registers_binds_and_refuses() {
        let mut r = CustomRegistry::new();
        r.register("f", 2, Arc::new(|a: &[f64]| a[0] - a[1]))
            .unwrap();
        for bad in ["", "1f", "sin", "a-b", "f(x)"] {
            assert!(
                r.register(bad, 1, Arc::new(|_: &[f64]| 0.0)).is_err(),
                "{bad}"
            );
        }
        assert!(r.register("f", 2, Arc::new(|_: &[f64]| 0.0)).is_err());
        assert!(r.register("g", 0, Arc::new(|_: &[f64]| 0.0)).is_err());
        let t = r.term("f", vec![1, 0]).unwrap();
        assert!(t.unbound_function().is_none());
        let x = ndarray::array![[1.0, 5.0], [2.0, 3.0]];
        let mut out = [0.0; 2];
        t.eval_into(x.view(), &mut out);
        assert_eq!(out, [4.0, 1.0]);
        let e = r.term("f", vec![0]).unwrap_err().to_string();
        assert!(e.contains("takes 2 inputs"), "{e}");
        let e = CustomRegistry::new()
            .term("f", vec![0])
            .unwrap_err()
            .to_string();
        assert!(e.contains("\"f\"") || e.contains("= f"), "{e}");
        assert!(e.contains("registered: none"), "{e}");
    }
}
