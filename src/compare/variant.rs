//! A model variant as one string, `LIBRARY/SOLVER[/OPTIONS]`, e.g.
//! `poly:2/stlsq:0.001` (the paper's baseline) or `poly:3/lasso:cv/normalize`.
//!
//! - `LIBRARY` is a library spec, as `--library` reads it (`poly:2+trig:1@x_roll`, see
//!   [`library_spec`]).
//! - `SOLVER` is `stlsq[:λ|:cv]` (λ = 0.001 when omitted), `lasso[:α|:cv]`, `ridge[:α|:cv]`
//!   (cross-validated when omitted) or `ols`. `cv` chooses the level per target by
//!   rolling-origin cross-validation on the training rows ([`crate::compare::CompareOptions`]).
//! - `OPTIONS` are comma-separated: `normalize` (thresholds and penalties on unit-norm columns),
//!   `residual` (fit the correction of the inputs paired with the targets by position, so
//!   penalties shrink toward no correction), `iter=N` (STLSQ passes, LASSO sweeps),
//!   `l1_ratio=R` (elastic net).
//!
//! A bad spec is a [`VariantError`] that points at the offending character.

use std::fmt;

use sins_core::angles::AngleColumns;
use sins_core::{CustomRegistry, FitOptions, Library, Solver};
use sins_solvers::path::{PathFamily, lasso_family};
use sins_solvers::{LassoMethod, LassoParams, OlsParams, StlsqParams};

/// The STLSQ threshold when a spec gives none: the paper's λ.
pub const DEFAULT_THRESHOLD: f64 = 0.001;

/// The most STLSQ passes or LASSO sweeps a spec may ask for (as the CLI's `--max-iter`).
const MAX_ITER: u64 = 10_000_000;

/// A spec that cannot be read: the spec, the byte offset of the offending part and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct VariantError {
    /// The whole spec.
    pub spec: String,
    /// Byte offset of the offending part in `spec`.
    pub offset: usize,
    /// What is wrong there, and what would be right.
    pub message: String,
}

impl fmt::Display for VariantError {
    /// `message`, then the spec with a caret under the offending character.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let column = self.spec[..self.offset.min(self.spec.len())]
            .chars()
            .count();
        write!(
            f,
            "variant spec {:?}, column {}: {}\n  {}\n  {}^",
            self.spec,
            column + 1,
            self.message,
            self.spec,
            " ".repeat(column)
        )
    }
}

/// How a variant's solver is configured.
#[derive(Debug)]
pub enum SolverChoice {
    /// One solver at a fixed level.
    Fixed(Box<dyn Solver>),
    /// A family whose level each target chooses by rolling-origin cross-validation.
    CrossValidated(PathFamily),
}

/// A parsed variant: its name, its spec as given, the library and the solver.
#[derive(Debug)]
pub struct Variant {
    /// The name shown in tables, JSON and plots.
    pub name: String,
    /// The spec it was parsed from.
    pub spec: String,
    /// The candidate library.
    pub library: Box<dyn Library>,
    /// The solver.
    pub solver: SolverChoice,
    /// The form: direct, or (option `residual`) the correction of the inputs paired with the
    /// targets by position.
    pub form: FitOptions,
}

impl Variant {
    /// Parses `spec` for the data's input names; `trig:K` takes the inputs `angles` declares in
    /// degrees.
    ///
    /// ```
    /// use sins::compare::{SolverChoice, Variant};
    /// use sins_core::angles::AngleColumns;
    /// let inputs: Vec<String> = ["x_tx", "x_ty"].map(String::from).to_vec();
    /// let by_name = AngleColumns::ByName;
    /// let v = Variant::parse("baseline", "poly:2/stlsq:0.001", &inputs, &by_name).unwrap();
    /// assert!(matches!(v.solver, SolverChoice::Fixed(_)));
    /// let err = Variant::parse("bad", "poly:2/stlsk", &inputs, &by_name).unwrap_err();
    /// assert_eq!(err.offset, 7);
    /// ```
    ///
    /// # Errors
    /// [`VariantError`] pointing at the library, solver or option that cannot be read.
    pub fn parse(
        name: &str,
        spec: &str,
        inputs: &[String],
        angles: &AngleColumns,
    ) -> Result<Self, VariantError> {
        let fail = |offset: usize, message: String| VariantError {
            spec: spec.to_owned(),
            offset,
            message,
        };
        if name.trim().is_empty() {
            return Err(fail(0, "the variant needs a name (NAME=SPEC)".into()));
        }
        let mut parts = Parts::new(spec);
        let (lib_at, lib_text) = parts.next().unwrap_or((0, ""));
        let library = library_spec(lib_text, inputs, angles)
            .map_err(|(at, message)| fail(lib_at + at, message))?;
        let Some((solver_at, solver_text)) = parts.next() else {
            return Err(fail(
                spec.len(),
                "a solver is missing: write LIBRARY/SOLVER, e.g. poly:2/stlsq:0.001".into(),
            ));
        };
        let options = match parts.next() {
            Some((at, text)) => Options::parse(text).map_err(|(o, m)| fail(at + o, m))?,
            None => Options::default(),
        };
        if let Some((at, _)) = parts.next() {
            return Err(fail(
                at - 1,
                "a spec has at most three parts, LIBRARY/SOLVER/OPTIONS".into(),
            ));
        }
        let solver = solver_choice(solver_text, &options)
            .map_err(|(at, message)| fail(solver_at + at, message))?;
        Ok(Self {
            name: name.trim().to_owned(),
            spec: spec.to_owned(),
            library,
            solver,
            form: if options.residual {
                FitOptions::residual()
            } else {
                FitOptions::default()
            },
        })
    }
}

/// The `/`-separated parts of a spec with their byte offsets.
struct Parts<'a> {
    spec: &'a str,
    at: Option<usize>,
}

impl<'a> Parts<'a> {
    fn new(spec: &'a str) -> Self {
        Self { spec, at: Some(0) }
    }
}

impl<'a> Iterator for Parts<'a> {
    type Item = (usize, &'a str);

    fn next(&mut self) -> Option<Self::Item> {
        let start = self.at?;
        let rest = &self.spec[start..];
        match rest.find('/') {
            Some(i) => {
                self.at = Some(start + i + 1);
                Some((start, &rest[..i]))
            }
            None => {
                self.at = None;
                Some((start, rest))
            }
        }
    }
}

/// An error at a byte offset of the part being parsed.
type PartError = (usize, String);

/// A library spec, as `--library` reads it ([`sins_library::spec`]): `poly:D`, `trig:K`, `A+B`,
/// `A*B`, `(…)` and `LIB@a,b`.
///
/// # Errors
/// The byte offset in `text` of the offending character, and the parser's message.
pub fn library_spec(
    text: &str,
    inputs: &[String],
    angles: &AngleColumns,
) -> Result<Box<dyn Library>, PartError> {
    let parsed = sins_library::spec::parse_with_angles(text, inputs, &|n| angles.is_angle(n));
    let config = parsed.map_err(|e| {
        let offset = text
            .char_indices()
            .nth(e.column.saturating_sub(1))
            .map_or(text.len(), |(i, _)| i);
        (offset, e.message)
    })?;
    config
        .build(&CustomRegistry::new())
        .map_err(|e| (0, e.to_string()))
}

/// The options part: `normalize`, `residual`, `iter=N`, `l1_ratio=R`.
#[derive(Debug, Default)]
struct Options {
    normalize: bool,
    residual: bool,
    max_iter: Option<usize>,
    l1_ratio: Option<f64>,
}

impl Options {
    fn parse(text: &str) -> Result<Self, PartError> {
        let mut out = Self::default();
        let mut at = 0;
        for option in text.split(',') {
            let (key, value) = match option.split_once('=') {
                Some((k, v)) => (k, Some(v)),
                None => (option, None),
            };
            let value_at = at + key.len() + 1;
            match (key, value) {
                ("normalize", None) => out.normalize = true,
                ("residual", None) => out.residual = true,
                ("iter", Some(v)) => {
                    out.max_iter = Some(
                        v.parse::<u64>()
                            .ok()
                            .filter(|n| (1..=MAX_ITER).contains(n))
                            .and_then(|n| usize::try_from(n).ok())
                            .ok_or_else(|| {
                                (
                                    value_at,
                                    format!("iter={v} must be an integer from 1 to {MAX_ITER}"),
                                )
                            })?,
                    );
                }
                ("l1_ratio", Some(v)) => {
                    out.l1_ratio = Some(
                        v.parse::<f64>()
                            .ok()
                            .filter(|r| (0.0..=1.0).contains(r))
                            .ok_or_else(|| {
                                (value_at, format!("l1_ratio={v} must be a number in [0, 1]"))
                            })?,
                    );
                }
                _ => {
                    return Err((
                        at,
                        format!(
                            "{option:?} is not an option: write normalize, residual, iter=N or \
                             l1_ratio=R, separated by commas"
                        ),
                    ));
                }
            }
            at += option.len() + 1;
        }
        Ok(out)
    }
}

/// The solver part: `NAME[:LEVEL]` with the options applied.
fn solver_choice(text: &str, options: &Options) -> Result<SolverChoice, PartError> {
    let (name, level) = match text.split_once(':') {
        Some((n, l)) => (n, Some(l)),
        None => (text, None),
    };
    let level_at = name.len() + 1;
    // `None`: cross-validated; `Some(v)`: fixed at v.
    let fixed = |default: Option<f64>, what: &str| -> Result<Option<f64>, PartError> {
        match level {
            None => Ok(default),
            Some("cv") => Ok(None),
            Some(v) => match v.parse::<f64>() {
                Ok(x) if x.is_finite() && x >= 0.0 => Ok(Some(x)),
                _ => Err((
                    level_at,
                    format!("{what} {v:?} must be a number ≥ 0 or cv (chosen by cross-validation)"),
                )),
            },
        }
    };
    let not_for = |option: &str| -> Result<(), PartError> {
        Err((0, format!("{option} does not apply to {name}")))
    };
    let invalid = |e: sins_core::CoreError| (level_at.min(text.len()), e.to_string());
    match name {
        "stlsq" => {
            if options.l1_ratio.is_some() {
                not_for("l1_ratio")?;
            }
            let mut params = StlsqParams::new(DEFAULT_THRESHOLD).normalize(options.normalize);
            if let Some(n) = options.max_iter {
                params = params.max_iter(n);
            }
            Ok(match fixed(Some(DEFAULT_THRESHOLD), "the threshold")? {
                Some(t) => {
                    SolverChoice::Fixed(Box::new(params.threshold(t).check().map_err(invalid)?))
                }
                None => SolverChoice::CrossValidated(PathFamily::Stlsq(params)),
            })
        }
        "lasso" => {
            let mut params = LassoParams::new(1.0).normalize(options.normalize);
            if let Some(r) = options.l1_ratio {
                params = params.l1_ratio(r);
            }
            if let Some(n) = options.max_iter {
                params = params.max_iter(n);
            }
            Ok(match fixed(None, "α")? {
                Some(a) => SolverChoice::Fixed(Box::new(
                    params
                        .alpha(a)
                        .method(LassoMethod::CoordinateDescent)
                        .check()
                        .map_err(invalid)?,
                )),
                None => SolverChoice::CrossValidated(lasso_family(params)),
            })
        }
        "ridge" | "ols" => {
            if options.l1_ratio.is_some() {
                not_for("l1_ratio")?;
            }
            if options.max_iter.is_some() {
                not_for("iter")?;
            }
            let params = OlsParams::new().normalize(options.normalize);
            if name == "ols" {
                if level.is_some() {
                    return Err((name.len(), "ols has no level: write ols".into()));
                }
                return Ok(SolverChoice::Fixed(Box::new(
                    params.check().map_err(invalid)?,
                )));
            }
            Ok(match fixed(None, "α")? {
                Some(a) => SolverChoice::Fixed(Box::new(params.alpha(a).check().map_err(invalid)?)),
                None => SolverChoice::CrossValidated(PathFamily::Ridge(params)),
            })
        }
        _ => Err((
            0,
            format!("{name:?} is not a solver: write stlsq, lasso, ridge or ols"),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs() -> Vec<String> {
        ["x_tx", "x_ty", "x_tz"].map(String::from).to_vec()
    }

    fn parse(spec: &str) -> Result<Variant, VariantError> {
        Variant::parse("v", spec, &inputs(), &AngleColumns::ByName)
    }

    #[test]
    fn solvers_levels_and_options() {
        let v = parse("poly:2/stlsq").unwrap();
        let SolverChoice::Fixed(s) = &v.solver else {
            panic!("stlsq without a level is the paper's λ")
        };
        assert_eq!(s.config()["threshold"], DEFAULT_THRESHOLD);
        assert!(matches!(
            parse("poly:3/stlsq:cv/normalize").unwrap().solver,
            SolverChoice::CrossValidated(PathFamily::Stlsq(_))
        ));
        assert!(matches!(
            parse("poly:2/lasso").unwrap().solver,
            SolverChoice::CrossValidated(PathFamily::Lasso(_))
        ));
        assert!(matches!(
            parse("poly:2/lasso:0.01/normalize,iter=500,l1_ratio=0.5")
                .unwrap()
                .solver,
            SolverChoice::Fixed(_)
        ));
        assert!(
            parse("poly:2/lasso/normalize,residual")
                .unwrap()
                .form
                .residual
        );
        assert!(!parse("poly:2/lasso").unwrap().form.residual);
        assert!(matches!(
            parse("poly:2/ridge").unwrap().solver,
            SolverChoice::CrossValidated(PathFamily::Ridge(_))
        ));
        assert!(matches!(
            parse("poly:1/ols").unwrap().solver,
            SolverChoice::Fixed(_)
        ));
        assert_eq!(
            parse("poly:2/stlsq")
                .unwrap()
                .library
                .terms(3)
                .unwrap()
                .len(),
            10
        );
    }

    #[test]
    fn errors_point_at_the_offending_part() {
        let cases = [
            ("poly:2/stlsk", 7, "not a solver"),
            ("poly:x/stlsq", 5, "degree"),
            ("poly:2+tirg:1/stlsq", 7, ""),
            ("poly:2", 6, "solver is missing"),
            ("poly:2/stlsq:-1", 13, "≥ 0"),
            ("poly:2/stlsq:cv/normalise", 16, "not an option"),
            ("poly:2/stlsq/normalize,iter=0", 28, "iter=0"),
            ("poly:2/ols:0.1", 10, "no level"),
            ("poly:2/stlsq/l1_ratio=0.5", 7, "does not apply"),
            ("poly:2/stlsq/normalize/x", 22, "at most three"),
        ];
        for (spec, offset, words) in cases {
            let e = parse(spec).unwrap_err();
            assert_eq!(e.offset, offset, "{spec}: {e}");
            assert!(e.message.contains(words), "{spec}: {e}");
            let shown = e.to_string();
            let caret = shown.lines().last().unwrap();
            assert_eq!(caret.find('^'), Some(2 + offset), "{shown}");
        }
        assert!(Variant::parse(" ", "poly:2/ols", &inputs(), &AngleColumns::ByName).is_err());
    }
}
