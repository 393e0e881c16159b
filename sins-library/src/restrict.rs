//! A library on chosen inputs only.

use sins_core::{CoreError, Library, Result, Term};

/// `library` built on the chosen inputs alone and placed among all of them: `poly:2` on
/// inputs 3 and 5 gives `1, x3, x5, x3^2, x3*x5, x5^2`. The inner library sees the chosen
/// inputs as its inputs 0, 1, … in the order given (so a custom term's or an angle input's
/// index within it counts among the chosen inputs).
#[derive(Debug)]
pub struct Restricted {
    library: Box<dyn Library>,
    inputs: Vec<usize>,
}

impl Restricted {
    /// `library` on the inputs of indices `inputs`.
    ///
    /// # Errors
    /// No inputs, or an input chosen twice.
    pub fn new(library: Box<dyn Library>, inputs: Vec<usize>) -> Result<Self> {
        if inputs.is_empty() {
            return Err(CoreError::invalid(
                "inputs",
                "none",
                "a restricted library needs at least one input",
            ));
        }
        if let Some((k, &i)) = inputs
            .iter()
            .enumerate()
            .find(|&(k, i)| inputs[..k].contains(i))
        {
            return Err(CoreError::invalid(
                "inputs",
                i,
                format!("input {i} is chosen twice (the {k}th time)"),
            ));
        }
        Ok(Self { library, inputs })
    }

    /// `library` on the inputs named `chosen` among `input_names`.
    ///
    /// # Errors
    /// A name that is not an input, and as [`Restricted::new`].
    pub fn by_name(
        library: Box<dyn Library>,
        chosen: &[&str],
        input_names: &[String],
    ) -> Result<Self> {
        let inputs = chosen
            .iter()
            .map(|name| {
                input_names.iter().position(|n| n == name).ok_or_else(|| {
                    CoreError::invalid(
                        "inputs",
                        name,
                        format!("not an input; the inputs are {}", input_names.join(", ")),
                    )
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Self::new(library, inputs)
    }

    /// The chosen input indices.
    pub fn inputs(&self) -> &[usize] {
        &self.inputs
    }
}

impl Library for Restricted {
    fn terms(&self, n_inputs: usize) -> Result<Vec<Term>> {
        if let Some(&i) = self.inputs.iter().find(|&&i| i >= n_inputs) {
            return Err(CoreError::invalid(
                "inputs",
                i,
                format!("a chosen input must be one of the {n_inputs} inputs"),
            ));
        }
        let inner = self.library.terms(self.inputs.len())?;
        crate::canonical::finish(inner.iter().map(|t| t.map_inputs(&self.inputs)).collect())
    }

    fn describe(&self) -> String {
        format!("({}) on inputs {:?}", self.library.describe(), self.inputs)
    }

    fn config(&self) -> serde_json::Value {
        serde_json::json!({
            "kind": "restricted",
            "library": self.library.config(),
            "inputs": self.inputs,
        })
    }
}
