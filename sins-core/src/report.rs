//! Text tables in the layout of the paper's Tables 1–3.

use std::fmt::Write;

use crate::evaluation::{CvReport, SplitEvaluation};
use crate::numbers::{fixed, ratio};

/// Renders one table per split: baseline and corrected MAE per target with the standard
/// deviation in parentheses below, then the improvement ratios (baseline / corrected) of the
/// MAE and of the standard deviation.
pub fn render_tables(report: &CvReport) -> String {
    let mut out = String::new();
    for (i, split) in report.splits.iter().enumerate() {
        if i > 0 {
            out.push('\n');
        }
        render_split(&mut out, i + 1, split, &report.targets);
    }
    out
}

fn render_split(out: &mut String, number: usize, s: &SplitEvaluation, targets: &[String]) {
    let pct = |p: f64| format!("{:.0} %", p * 100.0);
    let _ = writeln!(
        out,
        "Table {number}. Trained on {} of the dataset ({} rows), validated on the remaining {} \
         ({} rows)",
        pct(s.train_fraction),
        s.n_train,
        pct(1.0 - s.train_fraction),
        s.n_validation
    );
    let width = targets
        .iter()
        .map(|t| t.len() + 5)
        .max()
        .unwrap_or(0)
        .max(11);
    let label = 20;
    let _ = write!(out, "{:<label$}", "validation error");
    for t in targets {
        let _ = write!(out, "{:>width$}", format!("E({t})"));
    }
    out.push('\n');
    let row = |out: &mut String, name: &str, values: &[f64], fmt: &dyn Fn(f64) -> String| {
        let _ = write!(out, "{name:<label$}");
        for &v in values {
            let _ = write!(out, "{:>width$}", fmt(v));
        }
        out.push('\n');
    };
    let plain = |v: f64| fixed(v, 4);
    let paren = |v: f64| format!("({})", fixed(v, 4));
    row(out, "baseline", &s.baseline.mae, &plain);
    row(out, "", &s.baseline.std, &paren);
    row(out, "corrected (SINS)", &s.corrected.mae, &plain);
    row(out, "", &s.corrected.std, &paren);
    let ratios = |out: &mut String, name: &str, a: &[f64], b: &[f64]| {
        let _ = write!(out, "{name:<label$}");
        for (&x, &y) in a.iter().zip(b) {
            let _ = write!(out, "{:>width$}", ratio(x, y));
        }
        out.push('\n');
    };
    ratios(out, "improvement MAE", &s.baseline.mae, &s.corrected.mae);
    ratios(out, "improvement std", &s.baseline.std, &s.corrected.std);
    let nz: Vec<f64> = s.nonzeros.iter().map(|&n| n as f64).collect();
    row(out, "nonzero terms", &nz, &|v| format!("{v:.0}"));
    let _ = writeln!(
        out,
        "(parentheses: standard deviation of the absolute error)"
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::ErrorStats;

    #[test]
    fn layout_holds_values_and_ratios() {
        let stats = |m: f64| ErrorStats {
            mae: vec![m, 2.0 * m],
            std: vec![m / 2.0, m],
            rmse: vec![0.0; 2],
            max: vec![0.0; 2],
        };
        let report = CvReport {
            inputs: vec!["a".into(), "b".into()],
            targets: vec!["y_a".into(), "y_b".into()],
            splits: vec![SplitEvaluation {
                train_fraction: 0.3,
                n_train: 3,
                n_validation: 7,
                baseline: stats(9.84),
                corrected: stats(8.0),
                nonzeros: vec![4, 5],
                fit_seconds: 0.0,
                diagnostics: Vec::new(),
                angle_diagnostics: Vec::new(),
            }],
            residual: false,
            pairs: Vec::new(),
        };
        let text = render_tables(&report);
        assert!(text.contains("30 %") && text.contains("70 %"), "{text}");
        assert!(text.contains("E(y_a)") && text.contains("9.8400") && text.contains("(4.9200)"));
        assert!(text.contains("1.23x"), "{text}");
    }
}
