//! A library's terms chosen or excluded by name.

use sins_core::{CoreError, Library, Result, Term};

/// The terms of `library` whose names (built from `input_names`) are in `include` (all when
/// `include` is `None`) and not in `exclude`, in the library's order.
#[derive(Debug)]
pub struct Selected {
    library: Box<dyn Library>,
    input_names: Vec<String>,
    include: Option<Vec<String>>,
    exclude: Vec<String>,
}

impl Selected {
    /// The chosen terms of `library` for the inputs `input_names`. Names are checked when the
    /// terms are listed.
    pub fn new(
        library: Box<dyn Library>,
        input_names: Vec<String>,
        include: Option<Vec<String>>,
        exclude: Vec<String>,
    ) -> Self {
        Self {
            library,
            input_names,
            include,
            exclude,
        }
    }
}

impl Library for Selected {
    fn terms(&self, n_inputs: usize) -> Result<Vec<Term>> {
        if self.input_names.len() != n_inputs {
            return Err(CoreError::invalid(
                "input_names",
                self.input_names.join(","),
                format!(
                    "a selection names its terms from the {n_inputs} input names, not {}",
                    self.input_names.len()
                ),
            ));
        }
        let terms = self.library.terms(n_inputs)?;
        let names: Vec<String> = terms.iter().map(|t| t.name(&self.input_names)).collect();
        let wanted = self.include.iter().flatten().chain(&self.exclude);
        if let Some(unknown) = wanted.into_iter().find(|w| !names.contains(w)) {
            let shown: Vec<&str> = names.iter().take(12).map(String::as_str).collect();
            return Err(CoreError::invalid(
                "terms",
                unknown,
                format!(
                    "no term of the library has this name; its terms are {}{}",
                    shown.join(", "),
                    if names.len() > shown.len() {
                        ", …"
                    } else {
                        ""
                    }
                ),
            ));
        }
        let kept: Vec<Term> = terms
            .into_iter()
            .zip(&names)
            .filter(|(_, n)| {
                self.include.as_ref().is_none_or(|inc| inc.contains(n)) && !self.exclude.contains(n)
            })
            .map(|(t, _)| t)
            .collect();
        if kept.is_empty() {
            return Err(CoreError::invalid(
                "terms",
                "none",
                "the selection leaves no term",
            ));
        }
        Ok(kept)
    }

    fn describe(&self) -> String {
        format!(
            "({}) including {:?} excluding {:?}",
            self.library.describe(),
            self.include,
            self.exclude
        )
    }

    fn config(&self) -> serde_json::Value {
        serde_json::json!({
            "kind": "selected",
            "library": self.library.config(),
            "input_names": self.input_names,
            "include": self.include,
            "exclude": self.exclude,
        })
    }
}
