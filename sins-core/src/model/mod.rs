//! The fitted sparse static model `Y = Ψ(X)·Φ`: fit, predict and print; [`file`] saves and
//! loads it.

use std::fmt;
use std::path::Path;
use std::time::Instant;

use ndarray::{Array2, ArrayView2};
use serde::{Deserialize, Serialize};

use crate::angles::{AngleDiagnostic, AngleTransform, unwrap_angles};
use crate::dataset::{Dataset, check_finite, check_names};
use crate::error::{CoreError, Result};
use crate::form::{FitOptions, ModelForm, Pairing};
use crate::library::{Features, Library};
use crate::problem::LinearProblem;
use crate::solver::{Diagnostic, Solver};
use crate::table::Table;
use crate::term::Term;

mod file;

pub use file::{FORMAT, FORMAT_VERSION, RESIDUAL_FORMAT_VERSION};

/// How long a fit keeps rayon's workers from parking between its preparation and its normal
/// equations ([`crate::standby`]): some hundred microseconds of serial work lie between them.
const STANDBY: std::time::Duration = std::time::Duration::from_millis(2);

/// How a fit went: timing, iterations, sparsity and diagnostics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// Seconds spent building Ψ (its normal equations) and solving; no file I/O.
    pub seconds: f64,
    /// Seconds spent preparing the training rows before that: unwrapping the angle columns
    /// about their circular means, and forming the residual in the residual form.
    #[serde(default)]
    pub prepare_seconds: f64,
    /// The largest iteration count over the targets.
    pub iterations: usize,
    /// Iterations per target.
    pub iterations_per_target: Vec<usize>,
    /// Active coefficients per target.
    pub nonzeros: Vec<usize>,
    /// Whether each target converged.
    pub converged: Vec<bool>,
    /// Training rows.
    pub n_rows: usize,
    /// Conditions the solver reported.
    pub diagnostics: Vec<Diagnostic>,
    /// Conditions of the angle columns of the training data (crossing ±180°, near gimbal lock);
    /// absent from model files without angle columns.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub angle_diagnostics: Vec<AngleDiagnostic>,
}

/// Everything a fit knows besides its solution, for [`SparseModel::from_solution`].
#[derive(Debug)]
pub(crate) struct Fitted {
    pub(crate) inputs: Vec<String>,
    pub(crate) targets: Vec<String>,
    pub(crate) features: Features,
    /// Seconds of the normal equations and the solve.
    pub(crate) seconds: f64,
    /// Seconds of unwrapping and forming the residual.
    pub(crate) prepare_seconds: f64,
    pub(crate) n_rows: usize,
    pub(crate) angles: AngleTransform,
    pub(crate) angle_diagnostics: Vec<AngleDiagnostic>,
    pub(crate) pairing: Option<Pairing>,
}

/// A sparse static model: for each target, a sparse combination of library terms of the inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct SparseModel {
    inputs: Vec<String>,
    targets: Vec<String>,
    features: Features,
    coefficients: Array2<f64>,
    support: Array2<bool>,
    library: String,
    library_config: Option<serde_json::Value>,
    solver: serde_json::Value,
    fit: FitReport,
    angles: AngleTransform,
    /// The residual form's pairing; `None` for the direct form.
    pairing: Option<Pairing>,
}

impl SparseModel {
    /// Fits `library` and `solver` to all rows of `data`.
    ///
    /// The angle columns of `data` ([`Dataset::with_angles`]) are unwrapped about their circular
    /// means before fitting, so a series crossing ±180° is continuous; the centres are kept in
    /// the model ([`SparseModel::angles`]) and the fit report lists what the angle columns
    /// should tell the user ([`FitReport::angle_diagnostics`]).
    ///
    /// # Errors
    /// [`CoreError::TooFewRows`] when the data have fewer rows than the library has terms, and
    /// whatever the library or solver reject.
    pub fn fit(data: &Dataset, library: &dyn Library, solver: &dyn Solver) -> Result<Self> {
        Self::fit_with(data, library, solver, &FitOptions::default())
    }

    /// [`SparseModel::fit`] in the form `options` asks for. In the residual form the solver fits
    /// the error `E = Y − X_paired` on Ψ(X) — its thresholds and penalties act on the correction
    /// alone — and [`SparseModel::predict`] adds the paired inputs back; the coefficients are
    /// the correction's, in the data's units.
    ///
    /// # Errors
    /// As [`SparseModel::fit`], and [`CoreError::BadPairs`] when the targets cannot be paired.
    pub fn fit_with(
        data: &Dataset,
        library: &dyn Library,
        solver: &dyn Solver,
        options: &FitOptions,
    ) -> Result<Self> {
        let pairing = options.residual_pairing(data)?;
        let features = Features::from_library(library, data.n_inputs())?;
        if data.n_rows() < features.n_terms() {
            return Err(CoreError::TooFewRows {
                n_rows: data.n_rows(),
                n_terms: features.n_terms(),
            });
        }
        let prepare = Instant::now();
        let unwrapped = unwrap_angles(data, 0..data.n_rows())?;
        // The residual's rows are formed explicitly (one m × k array, the size of Y) rather than
        // derived from the direct normal equations (ΨᵀE = ΨᵀY − ΨᵀΨ·e_j when the paired input
        // is library column j; eᵀe from yᵀy, ΨᵀY and G): the camera's estimate is close to the
        // truth, so those differences cancel ~log10(|y|/|e|) digits (3 for positions of 10³ mm
        // with errors of 1 mm) and would need the paired input to be a library column. The
        // explicit E costs one subtraction per value and gives the blocked pass, its centred
        // moments and the QR fallback the correction's own digits. Angle pairs are differenced
        // wrapped, on the unwrapped data.
        let (x, y) = (unwrapped.data.inputs(), unwrapped.data.targets());
        let angles = unwrapped.data.target_angles();
        let residual = pairing
            .as_ref()
            .map(|p| p.residual(x, y, angles))
            .transpose()?;
        let targets = residual.as_ref().map_or(y, |e| e.view());
        let prepare_seconds = prepare.elapsed().as_secs_f64();
        // The unwrapping above ran on every core (when there are angle columns), and the normal
        // equations below do too when the rows fill several chunks, after a serial stretch (the
        // column plan, the buffers) long enough for idle workers to park.
        crate::standby::keep_awake(crate::problem::helpers_for(x.nrows()), STANDBY);
        let start = Instant::now();
        let problem = LinearProblem::new(&features, x, targets)?.stable(options.stable);
        let solution = solver.solve(&problem)?;
        let seconds = start.elapsed().as_secs_f64();
        drop(problem);
        Self::from_solution(
            Fitted {
                inputs: data.input_names().to_vec(),
                targets: data.target_names().to_vec(),
                features,
                seconds,
                prepare_seconds,
                n_rows: data.n_rows(),
                angles: unwrapped.transform,
                angle_diagnostics: unwrapped.diagnostics,
                pairing,
            },
            solution,
            library,
            solver,
        )
    }

    /// The model of a solved fit: checks that the coefficients are finite and assembles the
    /// model and its report. The in-memory fit ([`SparseModel::fit_with`]) and the streamed
    /// one ([`crate::stream`]) both end here, so their models and reports are alike.
    pub(crate) fn from_solution(
        fitted: Fitted,
        solution: crate::Solution,
        library: &dyn Library,
        solver: &dyn Solver,
    ) -> Result<Self> {
        // Whatever a solver does, a model holds finite coefficients or is not made.
        if let Some(t) = (0..solution.coefficients.ncols()).find(|&t| {
            solution
                .coefficients
                .column(t)
                .iter()
                .any(|c| !c.is_finite())
        }) {
            return Err(CoreError::Numerical(format!(
                "{} gave non-finite coefficients for target \"{}\"; the data are too \
                 ill-scaled for it (try `normalize`, another solver, or scaled inputs)",
                solver.name(),
                fitted.targets[t]
            )));
        }
        let fit = FitReport {
            seconds: fitted.seconds,
            prepare_seconds: fitted.prepare_seconds,
            iterations: solution.iterations.iter().copied().max().unwrap_or(0),
            iterations_per_target: solution.iterations.clone(),
            nonzeros: solution.nonzeros(),
            converged: solution.converged.clone(),
            n_rows: fitted.n_rows,
            diagnostics: solution.diagnostics,
            angle_diagnostics: fitted.angle_diagnostics,
        };
        let mut solver_json = serde_json::json!({ "name": solver.name() });
        if let (Some(obj), serde_json::Value::Object(cfg)) =
            (solver_json.as_object_mut(), solver.config())
        {
            obj.extend(cfg);
        }
        Ok(Self {
            inputs: fitted.inputs,
            targets: fitted.targets,
            features: fitted.features,
            coefficients: solution.coefficients,
            support: solution.support,
            library: library.describe(),
            library_config: Some(library.config()),
            solver: solver_json,
            fit,
            angles: fitted.angles,
            pairing: fitted.pairing,
        })
    }

    /// A model from known parts — a published model such as the paper's Table 4, or one edited
    /// by hand. The support is the set of nonzero coefficients; the fit report is empty.
    ///
    /// # Errors
    /// Duplicate or missing names, a term reading an input beyond `inputs`, a coefficient
    /// matrix that is not terms × targets, or a non-finite coefficient.
    pub fn from_parts(
        inputs: Vec<String>,
        targets: Vec<String>,
        terms: Vec<Term>,
        coefficients: Array2<f64>,
    ) -> Result<Self> {
        let features = Features::new(terms, inputs.len())?;
        check_parts(&inputs, &targets, &features, coefficients.view(), None)?;
        let support = coefficients.mapv(|c| c != 0.0);
        let nonzeros = support
            .columns()
            .into_iter()
            .map(|c| c.iter().filter(|&&s| s).count())
            .collect();
        Ok(Self {
            fit: FitReport {
                seconds: 0.0,
                prepare_seconds: 0.0,
                iterations: 0,
                iterations_per_target: vec![0; targets.len()],
                nonzeros,
                converged: vec![true; targets.len()],
                n_rows: 0,
                diagnostics: Vec::new(),
                angle_diagnostics: Vec::new(),
            },
            inputs,
            targets,
            features,
            coefficients,
            support,
            library: "given".into(),
            library_config: None,
            solver: serde_json::json!({ "name": "given" }),
            angles: AngleTransform::default(),
            pairing: None,
        })
    }

    /// The input names, in the order the terms index them.
    pub fn inputs(&self) -> &[String] {
        &self.inputs
    }

    /// The target names, one per column of Φ.
    pub fn targets(&self) -> &[String] {
        &self.targets
    }

    /// The library terms, one per row of Φ.
    pub fn terms(&self) -> &[Term] {
        self.features.terms()
    }

    /// The term names, built from the input names.
    pub fn term_names(&self) -> Vec<String> {
        self.features.names(&self.inputs)
    }

    /// The model's form: direct, or residual with its `(target, input)` pairs.
    pub fn form(&self) -> ModelForm {
        match &self.pairing {
            None => ModelForm::Direct,
            Some(p) => ModelForm::Residual {
                pairs: p.names(&self.inputs, &self.targets),
            },
        }
    }

    /// Φ, n_terms × n_targets: in the residual form, the correction's coefficients.
    pub fn coefficients(&self) -> ArrayView2<'_, f64> {
        self.coefficients.view()
    }

    /// Active coefficients.
    pub fn support(&self) -> ArrayView2<'_, bool> {
        self.support.view()
    }

    /// The fit report.
    pub fn fit_report(&self) -> &FitReport {
        &self.fit
    }

    /// The library's description.
    pub fn library(&self) -> &str {
        &self.library
    }

    /// The library's configuration as stored in the model file (`library_config`), from which
    /// `sins_library::LibraryConfig` rebuilds the library; `None` for a model made from parts
    /// or read from a file written before the field existed.
    pub fn library_config(&self) -> Option<&serde_json::Value> {
        self.library_config.as_ref()
    }

    /// The solver's name and configuration.
    pub fn solver(&self) -> &serde_json::Value {
        &self.solver
    }

    /// The centres the model unwraps its angle inputs and targets about (empty for a model
    /// without angle columns).
    pub fn angles(&self) -> &AngleTransform {
        &self.angles
    }

    /// Ŷ = Ψ(X)·Φ for inputs `x` (columns in [`SparseModel::inputs`] order); in the residual
    /// form Ŷ = X_paired + Ψ(X)·Φ. Angle inputs are first unwrapped about the centres of the
    /// training data, and angle targets are wrapped back to (−180°, 180°]
    /// ([`SparseModel::angles`]).
    ///
    /// # Errors
    /// [`CoreError::Shape`] for the wrong number of columns, [`CoreError::NonFinite`] for a NaN
    /// or infinite input, [`CoreError::NonFinitePrediction`] naming the first row, target and
    /// term when a prediction overflows (an input far outside the fitted range): a model never
    /// returns NaN or infinity.
    pub fn predict(&self, x: ArrayView2<'_, f64>) -> Result<Array2<f64>> {
        self.predict_located(x, &|row| {
            format!("row {row} (counting from 0) of the inputs")
        })
    }

    /// [`SparseModel::predict`] with the rows named by `locate` in errors (a file's line, a row
    /// of the whole data set).
    ///
    /// # Errors
    /// As [`SparseModel::predict`].
    pub fn predict_located(
        &self,
        x: ArrayView2<'_, f64>,
        locate: &dyn Fn(usize) -> String,
    ) -> Result<Array2<f64>> {
        self.features.check_inputs(x)?;
        check_finite(x, &self.inputs, "inputs")?;
        let x = self.angles.unwrap_inputs(x, &self.inputs);
        let x = x.view();
        let mut predicted = self.features.combine(x, self.coefficients.view())?;
        if let Some(p) = &self.pairing {
            predicted += &p.estimate(x)?;
        }
        // A prediction is finite or the call fails: find the first row (in row order) whose
        // prediction for some target is not, and blame its term (or, in the residual form, the
        // sum of a finite correction and its input).
        if let Some(((row, t), &value)) = predicted.indexed_iter().find(|(_, v)| !v.is_finite()) {
            let column = self.coefficients.column(t);
            let (row, value, cause) = self
                .features
                .first_non_finite(x, column, &self.inputs)
                .unwrap_or_else(|| {
                    (
                        row,
                        value,
                        "the correction plus its paired input overflows".into(),
                    )
                });
            return Err(CoreError::NonFinitePrediction {
                location: locate(row),
                target: self.targets[t].clone(),
                value,
                cause,
            });
        }
        self.angles.wrap_back(predicted.view_mut(), &self.targets);
        Ok(predicted)
    }

    /// Predicts from a CSV table, looking the model's inputs up by name; errors name the file's
    /// line.
    ///
    /// # Errors
    /// A model input absent from the table, a bad cell in one of its columns, or a prediction
    /// that is not finite.
    pub fn predict_table(&self, table: &Table) -> Result<Array2<f64>> {
        let x = table.columns(&self.inputs)?;
        self.predict_located(x.view(), &|row| {
            format!("{}, line {}", table.source().display(), table.line(row))
        })
    }

    /// Predicts from a data file by its extension ([`crate::DataFormat`]): a CSV file or a
    /// `.npz` archive, the model's inputs looked up by name, or a `.npy` matrix whose columns
    /// are the model's inputs in order. Errors name the file (and the line of a CSV file, the
    /// row of a NumPy one).
    ///
    /// # Errors
    /// As [`SparseModel::predict_table`], [`crate::npy::read_matrix`] and
    /// [`crate::npy::NpzColumns::columns`]; [`CoreError::Npy`] for a `.npy` matrix with another
    /// number of columns than the model has inputs.
    pub fn predict_file(&self, path: impl AsRef<Path>) -> Result<Array2<f64>> {
        let path = path.as_ref();
        let x = match crate::DataFormat::of(path) {
            crate::DataFormat::Npz => crate::npy::NpzColumns::open(path)?.columns(&self.inputs)?,
            crate::DataFormat::Npy => {
                let x = crate::npy::read_matrix(path)?;
                let names = format!("the model's inputs: {}", self.inputs.join(", "));
                crate::dataset::npy_columns(path, x.ncols(), &names, self.inputs.len())?;
                x
            }
            _ => return self.predict_table(&Table::read(path)?),
        };
        self.predict_located(x.view(), &|row| {
            format!("{}, row {}", path.display(), row + 1)
        })
    }

    /// One equation per target, e.g. `y_tz = -2.343 + 0.9346 x_tz + 0.134 roll^2`; every active
    /// term is shown, however small, with six significant digits. In the residual form the
    /// correction is shown beside its input, `y_tz = x_tz + (-2.1 + 0.0024 x_tz)`, and a target
    /// without correction terms reads `y_tz = x_tz`.
    pub fn equations(&self) -> Vec<String> {
        let names = self.term_names();
        let paired = self.pairing.as_ref().map(Pairing::inputs);
        self.targets
            .iter()
            .enumerate()
            .map(|(t, target)| {
                let mut rhs = String::new();
                for (j, name) in names.iter().enumerate() {
                    if !self.support[(j, t)] {
                        continue;
                    }
                    let c = self.coefficients[(j, t)];
                    let mag = crate::numbers::significant(c.abs(), 6);
                    let sign = if c < 0.0 { "-" } else { "+" };
                    if rhs.is_empty() {
                        rhs = if c < 0.0 { format!("-{mag}") } else { mag };
                    } else {
                        rhs.push_str(&format!(" {sign} {mag}"));
                    }
                    if !self.features.terms()[j].is_constant() {
                        rhs.push(' ');
                        rhs.push_str(name);
                    }
                }
                match paired.map(|p| &self.inputs[p[t]]) {
                    Some(input) if rhs.is_empty() => format!("{target} = {input}"),
                    Some(input) => format!("{target} = {input} + ({rhs})"),
                    None if rhs.is_empty() => format!("{target} = 0"),
                    None => format!("{target} = {rhs}"),
                }
            })
            .collect()
    }
}

impl fmt::Display for SparseModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for eq in self.equations() {
            writeln!(f, "{eq}")?;
        }
        Ok(())
    }
}
/// The checks every model passes, however it was made: unique, non-empty input and target
/// names (so a prediction's CSV header is one `sins` reads back), Φ of shape terms × targets with
/// finite values, and — for a stored support — no coefficient outside it (the printed equations
/// show the supported terms, so a nonzero coefficient off the support would make `predict`
/// apply a model other than the one printed).
fn check_parts(
    inputs: &[String],
    targets: &[String],
    features: &Features,
    coefficients: ArrayView2<'_, f64>,
    support: Option<ArrayView2<'_, bool>>,
) -> Result<()> {
    check_names(inputs, inputs.len(), "inputs")?;
    check_names(targets, targets.len(), "targets")?;
    if coefficients.dim() != (features.n_terms(), targets.len()) {
        return Err(CoreError::Shape(format!(
            "coefficients are {:?} but the model has {} terms and {} targets",
            coefficients.dim(),
            features.n_terms(),
            targets.len()
        )));
    }
    check_finite(coefficients, targets, "coefficients")?;
    if let Some(support) = support {
        let outside = coefficients
            .indexed_iter()
            .find(|&((j, t), &c)| c != 0.0 && !support[(j, t)]);
        if let Some(((j, t), &c)) = outside {
            return Err(CoreError::Shape(format!(
                "the coefficient {c:e} of term {} for target \"{}\" is outside the support; a \
                 coefficient off the support must be 0",
                features.terms()[j].name(inputs),
                targets[t]
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
