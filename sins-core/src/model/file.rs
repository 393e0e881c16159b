//! The model file: the JSON a [`SparseModel`] is saved as and read back from, with every
//! check a hand-edited or foreign file must pass.

use std::path::Path;

use ndarray::{Array2, ArrayView2};
use serde::{Deserialize, Serialize};

use super::{FitReport, SparseModel, check_parts};
use crate::angles::AngleTransform;
use crate::custom::CustomRegistry;
use crate::error::{CoreError, Result};
use crate::form::{ModelForm, Pairs};
use crate::io::write_output;
use crate::library::Features;
use crate::term::Term;

/// The model file's format name and version. Files of another version are refused with a
/// message saying so, never misread.
pub const FORMAT: &str = "sins-model";
/// See [`FORMAT`]. Direct models are written as version 1, which every earlier `sins` reads.
pub const FORMAT_VERSION: u32 = 1;
/// The version of model files in the residual form (`"form": {"kind": "residual", …}`): a
/// reader that predates the form would refuse the file instead of applying the correction as the
/// whole prediction. This `sins` reads both versions.
pub const RESIDUAL_FORMAT_VERSION: u32 = 2;

/// The on-disk form of a model.
#[derive(Serialize, Deserialize)]
struct ModelFile {
    format: String,
    format_version: u32,
    /// Absent for the direct form (files written before the residual form have none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    form: Option<ModelForm>,
    inputs: Vec<String>,
    targets: Vec<String>,
    library: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    library_config: Option<serde_json::Value>,
    terms: Vec<String>,
    term_definitions: Vec<Term>,
    coefficients: Vec<Vec<f64>>,
    support: Vec<Vec<bool>>,
    solver: serde_json::Value,
    fit: FitReport,
    /// Absent in files written before angle columns, and for models without them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    angles: Option<AngleTransform>,
}

impl SparseModel {
    /// The model as JSON text (see the README for the format).
    ///
    /// # Errors
    /// Only if serialisation fails (it does not for finite coefficients).
    pub fn to_json(&self) -> Result<String> {
        let form = self.form();
        let file = ModelFile {
            format: FORMAT.into(),
            format_version: if form.is_direct() {
                FORMAT_VERSION
            } else {
                RESIDUAL_FORMAT_VERSION
            },
            form: (!form.is_direct()).then_some(form),
            inputs: self.inputs.clone(),
            targets: self.targets.clone(),
            library: self.library.clone(),
            library_config: self.library_config.clone(),
            terms: self.term_names(),
            term_definitions: self.features.terms().to_vec(),
            coefficients: rows_of(self.coefficients.view()),
            support: rows_of(self.support.view()),
            solver: self.solver.clone(),
            fit: self.fit.clone(),
            angles: (!self.angles.is_empty()).then(|| self.angles.clone()),
        };
        serde_json::to_string_pretty(&file)
            .map_err(|e| CoreError::Numerical(format!("cannot serialise the model: {e}")))
    }

    /// Reads a model from JSON text; `path` names it in errors. A model with custom terms
    /// needs [`SparseModel::from_json_with`].
    ///
    /// # Errors
    /// [`CoreError::BadModel`] for text that is not a model of this format version, or whose
    /// parts disagree (term names, shapes, input indices), or that uses a custom function.
    pub fn from_json(text: &str, path: &Path) -> Result<Self> {
        Self::from_json_with(text, path, &CustomRegistry::new())
    }

    /// [`SparseModel::from_json`] binding custom terms to the functions of `registry`.
    ///
    /// # Errors
    /// As [`SparseModel::from_json`]; a custom function the registry lacks is named.
    pub fn from_json_with(text: &str, path: &Path, registry: &CustomRegistry) -> Result<Self> {
        let bad = |message: String| CoreError::BadModel {
            path: path.to_path_buf(),
            message,
        };
        // Editors on some systems put a byte-order mark before the text; it is not part of it.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let value: serde_json::Value = serde_json::from_str(text).map_err(|e| {
            bad(format!(
                "not valid JSON ({e}); the file is corrupt or not a model"
            ))
        })?;
        match (value.get("format"), value.get("format_version")) {
            (Some(f), _) if f != FORMAT => {
                return Err(bad(format!("format is {f}, not \"{FORMAT}\"")));
            }
            (_, Some(v)) if !v.is_u64() => {
                return Err(bad(format!(
                    "format_version must be the number {FORMAT_VERSION} or \
                     {RESIDUAL_FORMAT_VERSION}, not {v}"
                )));
            }
            (_, Some(v))
                if !v.as_u64().is_some_and(|v| {
                    (u64::from(FORMAT_VERSION)..=u64::from(RESIDUAL_FORMAT_VERSION)).contains(&v)
                }) =>
            {
                return Err(bad(format!(
                    "format_version is {v}, but this sins reads versions {FORMAT_VERSION} to \
                     {RESIDUAL_FORMAT_VERSION}; refit the model with this version"
                )));
            }
            (None, _) | (_, None) => {
                return Err(bad(format!(
                    "no \"format\"/\"format_version\" fields: not a {FORMAT} file"
                )));
            }
            _ => {}
        }
        let file: ModelFile =
            serde_json::from_value(value).map_err(|e| bad(format!("malformed model: {e}")))?;
        let features = Features::with_registry(file.term_definitions, file.inputs.len(), registry)
            .map_err(|e| bad(e.to_string()))?;
        if features.names(&file.inputs) != file.terms {
            return Err(bad(
                "\"terms\" do not match \"term_definitions\"; the file was edited or is corrupt"
                    .into(),
            ));
        }
        // A term listed twice would be summed twice without a word; no library makes one.
        let mut sorted: Vec<&String> = file.terms.iter().collect();
        sorted.sort_unstable();
        if let Some(pair) = sorted.windows(2).find(|p| p[0] == p[1]) {
            return Err(bad(format!(
                "the term {} is listed twice in \"terms\"; every term must be listed once (the \
                 file was edited or is corrupt)",
                pair[0]
            )));
        }
        let (n, k) = (features.n_terms(), file.targets.len());
        let coefficients = matrix_of(&file.coefficients, n, k, "coefficients").map_err(&bad)?;
        let support = matrix_of(&file.support, n, k, "support").map_err(&bad)?;
        check_parts(
            &file.inputs,
            &file.targets,
            &features,
            coefficients.view(),
            Some(support.view()),
        )
        .map_err(|e| bad(e.to_string()))?;
        let angles = file.angles.unwrap_or_default();
        angles
            .check(&file.inputs, &file.targets)
            .map_err(|e| bad(format!("\"angles\": {e}")))?;
        let residual = matches!(file.form, Some(ModelForm::Residual { .. }));
        if residual != (file.format_version == RESIDUAL_FORMAT_VERSION) {
            return Err(bad(format!(
                "format_version {} does not match its \"form\": version \
                 {RESIDUAL_FORMAT_VERSION} files are residual models, version {FORMAT_VERSION} \
                 files direct ones; the file was edited or is corrupt",
                file.format_version
            )));
        }
        let pairing = match file.form {
            None | Some(ModelForm::Direct) => None,
            Some(ModelForm::Residual { pairs }) => {
                let in_order = pairs.len() == file.targets.len()
                    && pairs
                        .iter()
                        .zip(&file.targets)
                        .all(|((t, _), want)| t == want);
                if !in_order {
                    return Err(bad(
                        "\"form\".\"pairs\" must pair every target once, in the order of \
                         \"targets\"; the file was edited or is corrupt"
                            .into(),
                    ));
                }
                let pairing = Pairs::Given(pairs)
                    .resolve(&file.inputs, &file.targets)
                    .map_err(|e| bad(format!("\"form\": {e}")))?;
                Some(pairing)
            }
        };
        Ok(Self {
            inputs: file.inputs,
            targets: file.targets,
            features,
            coefficients,
            support,
            library: file.library,
            library_config: file.library_config,
            solver: file.solver,
            fit: file.fit,
            angles,
            pairing,
        })
    }

    /// Writes the model to `path` atomically.
    ///
    /// # Errors
    /// As [`write_output`].
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        write_output(path.as_ref(), self.to_json()?.as_bytes())
    }

    /// Reads a model file.
    ///
    /// # Errors
    /// An unreadable file, or as [`SparseModel::from_json`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        Self::load_with(path, &CustomRegistry::new())
    }

    /// Reads a model file, binding its custom terms to the functions of `registry`.
    ///
    /// # Errors
    /// An unreadable file, or as [`SparseModel::from_json_with`].
    pub fn load_with(path: impl AsRef<Path>, registry: &CustomRegistry) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| {
            if source.kind() == std::io::ErrorKind::InvalidData {
                CoreError::BadModel {
                    path: path.to_path_buf(),
                    message: "it is not text (not UTF-8), so not a model: a model is the JSON \
                              file `sins fit` or `sins select` writes"
                        .into(),
                }
            } else {
                CoreError::Io {
                    path: path.to_path_buf(),
                    source,
                }
            }
        })?;
        Self::from_json_with(&text, path, registry)
    }
}

fn rows_of<T: Clone>(m: ArrayView2<'_, T>) -> Vec<Vec<T>> {
    m.rows().into_iter().map(|r| r.to_vec()).collect()
}

fn matrix_of<T: Clone>(
    rows: &[Vec<T>],
    n: usize,
    k: usize,
    what: &str,
) -> std::result::Result<Array2<T>, String> {
    if rows.len() != n || rows.iter().any(|r| r.len() != k) {
        return Err(format!(
            "\"{what}\" must have {n} rows (one per term) of {k} values (one per target)"
        ));
    }
    let flat: Vec<T> = rows.iter().flatten().cloned().collect();
    Array2::from_shape_vec((n, k), flat).map_err(|e| e.to_string())
}
