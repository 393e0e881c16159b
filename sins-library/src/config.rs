//! A library's configuration as data: stored in a model file (`library_config`), read back and
//! rebuilt into the library.

use serde::{Deserialize, Serialize};
use sins_core::{CoreError, CustomRegistry, Library, Result};

use crate::canonical::check_count;
use crate::{
    CustomTerm, CustomTerms, Polynomial, Restricted, Selected, Sum, Tensor, Trigonometric,
};

/// The configuration of a library of this crate, as [`Library::config`] writes it: JSON tagged
/// by `kind`, nested for sums, products, restrictions and selections.
///
/// ```
/// use sins_core::{CustomRegistry, Library};
/// use sins_library::{LibraryConfig, Polynomial, Trigonometric};
/// let lib = Polynomial::default() + Trigonometric::new(1).unwrap();
/// let config = LibraryConfig::from_value(&lib.config()).unwrap();
/// let rebuilt = config.build(&CustomRegistry::new()).unwrap();
/// assert_eq!(rebuilt.terms(6).unwrap(), lib.terms(6).unwrap());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum LibraryConfig {
    /// [`Polynomial`].
    Polynomial(Polynomial),
    /// [`Trigonometric`].
    Trigonometric(Trigonometric),
    /// [`CustomTerms`]; rebuilding needs a registry holding the functions.
    Custom {
        /// The terms.
        terms: Vec<CustomTerm>,
    },
    /// [`Sum`].
    Sum {
        /// The concatenated libraries.
        parts: Vec<LibraryConfig>,
    },
    /// [`Tensor`].
    Tensor {
        /// The multiplied libraries.
        factors: Vec<LibraryConfig>,
    },
    /// [`Restricted`].
    Restricted {
        /// The library on the chosen inputs.
        library: Box<LibraryConfig>,
        /// The chosen input indices.
        inputs: Vec<usize>,
    },
    /// [`Selected`].
    Selected {
        /// The library chosen from.
        library: Box<LibraryConfig>,
        /// The input names the term names are built from.
        input_names: Vec<String>,
        /// The names kept (all when absent).
        include: Option<Vec<String>>,
        /// The names dropped.
        #[serde(default)]
        exclude: Vec<String>,
    },
}

impl LibraryConfig {
    /// The configuration as JSON.
    pub fn to_value(&self) -> serde_json::Value {
        // A tagged enum of plain data always serialises.
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }

    /// Reads a configuration (a model file's `library_config`).
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] for JSON that is not a configuration of this crate.
    pub fn from_value(value: &serde_json::Value) -> Result<Self> {
        Self::deserialize(value).map_err(|e| {
            CoreError::invalid(
                "library_config",
                value,
                format!("not a library configuration: {e}"),
            )
        })
    }

    /// An upper bound of the number of terms for `n_inputs` inputs (before duplicates are
    /// removed), computed without building any term.
    ///
    /// # Errors
    /// A bound above [`crate::MAX_TERMS`], or a parameter out of range.
    pub fn max_terms(&self, n_inputs: usize) -> Result<usize> {
        let count = match self {
            Self::Polynomial(p) => p.count(n_inputs)?,
            Self::Trigonometric(t) => {
                t.check(Some(n_inputs))?;
                t.count(n_inputs)
            }
            Self::Custom { terms } => terms.len() as u128,
            Self::Sum { parts } => parts.iter().try_fold(0u128, |acc, p| {
                Ok::<_, CoreError>(acc.saturating_add(p.max_terms(n_inputs)? as u128))
            })?,
            Self::Tensor { factors } => factors.iter().try_fold(1u128, |acc, f| {
                let n = check_count(
                    acc.saturating_mul(f.max_terms(n_inputs)? as u128),
                    "tensor product",
                )?;
                Ok::<_, CoreError>(n as u128)
            })?,
            Self::Restricted { library, inputs } => library.max_terms(inputs.len())? as u128,
            Self::Selected { library, .. } => library.max_terms(n_inputs)? as u128,
        };
        check_count(count, self.kind())
    }

    fn kind(&self) -> &'static str {
        match self {
            Self::Polynomial(_) => "polynomial",
            Self::Trigonometric(_) => "trigonometric",
            Self::Custom { .. } => "custom",
            Self::Sum { .. } => "sum",
            Self::Tensor { .. } => "tensor product",
            Self::Restricted { .. } => "restricted",
            Self::Selected { .. } => "selected",
        }
    }

    /// The library, custom functions taken from `registry`.
    ///
    /// # Errors
    /// A parameter out of range, or a custom function the registry lacks.
    pub fn build(&self, registry: &CustomRegistry) -> Result<Box<dyn Library>> {
        let all = |libs: &[Self]| {
            libs.iter()
                .map(|l| l.build(registry))
                .collect::<Result<Vec<_>>>()
        };
        Ok(match self {
            Self::Polynomial(p) => {
                p.check_degree()?;
                Box::new(*p)
            }
            Self::Trigonometric(t) => {
                t.check(None)?;
                Box::new(t.clone())
            }
            Self::Custom { terms } => Box::new(CustomTerms::new(terms.clone(), registry)?),
            Self::Sum { parts } => Box::new(Sum::new(all(parts)?)?),
            Self::Tensor { factors } => Box::new(Tensor::new(all(factors)?)?),
            Self::Restricted { library, inputs } => {
                Box::new(Restricted::new(library.build(registry)?, inputs.clone())?)
            }
            Self::Selected {
                library,
                input_names,
                include,
                exclude,
            } => Box::new(Selected::new(
                library.build(registry)?,
                input_names.clone(),
                include.clone(),
                exclude.clone(),
            )),
        })
    }
}
