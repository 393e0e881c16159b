//! Printing the diagnostics of fits: one line each, or summarised.

use std::collections::BTreeMap;

use sins_core::Diagnostic;
use sins_core::angles::AngleDiagnostic;

use super::cli_words;

/// Prints the diagnostics of one fit, one line each, to stderr.
pub fn print_diagnostics(diagnostics: &[Diagnostic], targets: &[String]) {
    for d in diagnostics {
        eprintln!("warning: {}", cli_words(&d.describe(targets)));
    }
}

/// Prints what the angle columns of one fit's data reported, one line each, to stderr.
pub fn print_angle_diagnostics(diagnostics: &[AngleDiagnostic]) {
    print_angle_summary(diagnostics, 1, "");
}

/// Prints what the angle columns of many fits' data reported (the splits of an evaluation)
/// without repeating them: one line per column and kind, the first fit's described, with how
/// many of the `n_fits` fits (`what`) reported it when there are several.
pub fn print_angle_summary<'a>(
    diagnostics: impl IntoIterator<Item = &'a AngleDiagnostic>,
    n_fits: usize,
    what: &str,
) {
    let mut first: BTreeMap<(&str, &str), (usize, &AngleDiagnostic)> = BTreeMap::new();
    for d in diagnostics {
        first.entry((d.column(), d.kind())).or_insert((0, d)).0 += 1;
    }
    for (count, d) in first.values() {
        if n_fits > 1 {
            eprintln!(
                "warning: {} (in {count} of the {n_fits} {what})",
                d.describe()
            );
        } else {
            eprintln!("warning: {}", d.describe());
        }
    }
}

/// Prints the diagnostics of many fits of one kind (the points of a path, the folds of a
/// cross-validation, the splits of an evaluation) without repeating them: one line per target
/// and kind, the worst case described, with how many of the `n_fits` fits reported it.
///
/// Where the levels were swept or chosen (`chosen_levels = true`: a path starts where every
/// term is eliminated on purpose, and a cross-validated choice may keep no term, which in the
/// residual form is the uncorrected estimate), a fit without terms is a result, shown in the
/// table's nonzeros, not a mistake: it gets no warning there.
pub fn print_diagnostic_summary<'a>(
    diagnostics: impl IntoIterator<Item = &'a Diagnostic>,
    n_fits: usize,
    what: &str,
    targets: &[String],
    chosen_levels: bool,
) {
    let mut worst: BTreeMap<(usize, &'static str), (usize, &Diagnostic)> = BTreeMap::new();
    let shown = diagnostics
        .into_iter()
        .filter(|d| !(chosen_levels && removes_every_term(d)));
    for d in shown {
        let entry = worst.entry((d.target(), kind(d))).or_insert((0, d));
        entry.0 += 1;
        if severity(d) > severity(entry.1) {
            entry.1 = d;
        }
    }
    for (count, d) in worst.values() {
        eprintln!(
            "warning: {} (in {count} of the {n_fits} {what})",
            cli_words(&d.describe(targets))
        );
    }
}

/// Whether the diagnostic says the fit kept no term (on purpose at the start of a sweep, or
/// where a cross-validated level is best without any).
pub fn removes_every_term(d: &Diagnostic) -> bool {
    matches!(
        d,
        Diagnostic::AllTermsEliminated { .. } | Diagnostic::PenaltyZeroesEveryTerm { .. }
    )
}

fn kind(d: &Diagnostic) -> &'static str {
    match d {
        Diagnostic::AllTermsEliminated { .. } => "eliminated",
        Diagnostic::IllConditioned { .. } => "ill-conditioned",
        Diagnostic::NotConverged { .. } => "not converged",
        Diagnostic::SolverStatus { .. } => "status",
        Diagnostic::ScaleDependentPenalty { .. } => "scale",
        Diagnostic::PenaltyZeroesEveryTerm { .. } => "zeroed",
        Diagnostic::WorseThanUncorrected { .. } => "worse than uncorrected",
        _ => "other",
    }
}

/// Which of two diagnostics of one kind to show: the worse conditioned one.
fn severity(d: &Diagnostic) -> f64 {
    match d {
        Diagnostic::IllConditioned {
            reciprocal_condition,
            ..
        } => -reciprocal_condition,
        Diagnostic::WorseThanUncorrected {
            mae,
            uncorrected_mae,
            ..
        } => mae / uncorrected_mae,
        _ => 0.0,
    }
}
