//! The reproduction report as Markdown: the paper's Tables 1–4 with ours beside them.

use std::fmt::Write as _;

use sins_core::numbers::{fixed, ratio, significant};
use sins_core::{CvReport, SparseModel, SplitEvaluation};

use crate::paper::{self, PaperTable};

/// Axis labels of the six targets, as the paper's tables head them.
const AXES: [&str; 6] = [
    "E_X (mm)",
    "E_Y (mm)",
    "E_Z (mm)",
    "E_Roll (°)",
    "E_Pitch (°)",
    "E_Yaw (°)",
];

/// One of Tables 1–3: the validation errors of LM and of LM + SINS, ours and the paper's, each
/// cell `MAE (std)`, then the improvement ratios (LM / LM + SINS) of both.
pub fn error_table(number: u32, split: &SplitEvaluation, theirs: Option<&PaperTable>) -> String {
    let mut out = String::new();
    let pct = |p: f64| format!("{:.0} %", p * 100.0);
    let _ = writeln!(
        out,
        "### Table {number}. Trained on {} of the data set ({} rows), validated on the remaining {} ({} rows)\n",
        pct(split.train_fraction),
        split.n_train,
        pct(1.0 - split.train_fraction),
        split.n_validation
    );
    let _ = writeln!(out, "| validation error | {} |", AXES.join(" | "));
    let _ = writeln!(out, "|---|{}", "---:|".repeat(AXES.len()));
    let cells = |mae: &[f64], std: &[f64]| -> String {
        mae.iter()
            .zip(std)
            .map(|(&m, &s)| format!("{} ({})", fixed(m, 2), fixed(s, 2)))
            .collect::<Vec<_>>()
            .join(" | ")
    };
    let _ = writeln!(
        out,
        "| LM (ours) | {} |",
        cells(&split.baseline.mae, &split.baseline.std)
    );
    if let Some(t) = theirs {
        let _ = writeln!(out, "| LM (paper) | {} |", cells(&t.lm_mae, &t.lm_std));
    }
    let _ = writeln!(
        out,
        "| LM + SINS (ours) | {} |",
        cells(&split.corrected.mae, &split.corrected.std)
    );
    if let Some(t) = theirs {
        let _ = writeln!(
            out,
            "| LM + SINS (paper) | {} |",
            cells(&t.sins_mae, &t.sins_std)
        );
    }
    let ratios = |a: &[f64], b: &[f64]| -> String {
        a.iter()
            .zip(b)
            .map(|(&x, &y)| ratio(x, y))
            .collect::<Vec<_>>()
            .join(" | ")
    };
    let _ = writeln!(
        out,
        "| improvement of the MAE (ours) | {} |",
        ratios(&split.baseline.mae, &split.corrected.mae)
    );
    if let Some(t) = theirs {
        let _ = writeln!(
            out,
            "| improvement of the MAE (paper) | {} |",
            ratios(&t.lm_mae, &t.sins_mae)
        );
    }
    let _ = writeln!(
        out,
        "| improvement of the std (ours) | {} |",
        ratios(&split.baseline.std, &split.corrected.std)
    );
    if let Some(t) = theirs {
        let _ = writeln!(
            out,
            "| improvement of the std (paper) | {} |",
            ratios(&t.lm_std, &t.sins_std)
        );
    }
    let nonzeros: Vec<String> = split.nonzeros.iter().map(ToString::to_string).collect();
    let _ = writeln!(out, "| nonzero terms (ours) | {} |", nonzeros.join(" | "));
    out.push_str(
        "\nCells: mean absolute error (standard deviation of the absolute error, n − 1).\n",
    );
    out
}

/// Tables 1–3 for every split of `cv`, each beside the paper's table of the same training
/// fraction when there is one.
pub fn error_tables(cv: &CvReport) -> String {
    cv.splits
        .iter()
        .enumerate()
        .map(|(i, split)| {
            let theirs = paper::TABLES
                .iter()
                .find(|t| (t.train_fraction - split.train_fraction).abs() < 1e-9);
            let number = theirs.map_or(i as u32 + 1, |t| t.number);
            error_table(number, split, theirs)
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Table 4: the coefficients of `model` in the paper's row order and layout — one row per term
/// (`1`, `X(t)`, …, `Yaw(t)Yaw(t)`), one column φ₁ … φ₆ per target, zeros as `0` — followed by
/// the share of active coefficients for position and for orientation beside the paper's.
///
/// `model` must be the paper's configuration: the 28-term quadratic library of six inputs.
pub fn coefficient_table(model: &SparseModel) -> String {
    let mut out = String::from(
        "### Table 4. The sparse coefficients of the model trained on 70 % of the data\n\n",
    );
    let phi = model.coefficients();
    let k = phi.ncols();
    let heads: Vec<String> = (1..=k).map(|t| format!("φ{t}")).collect();
    let _ = writeln!(out, "| term | {} |", heads.join(" | "));
    let _ = writeln!(out, "|---|{}", "---:|".repeat(k));
    let labels = row_labels(model);
    for (j, label) in labels.iter().enumerate() {
        let cells: Vec<String> = (0..k)
            .map(|t| {
                let c = phi[(j, t)];
                if c == 0.0 {
                    "0".to_owned()
                } else {
                    significant(c, 6)
                }
            })
            .collect();
        let _ = writeln!(out, "| {label} | {} |", cells.join(" | "));
    }
    if k == 6 {
        let ours: Vec<[f64; 6]> = phi
            .rows()
            .into_iter()
            .map(|r| std::array::from_fn(|t| r[t]))
            .collect();
        let (pos, ori) = paper::active_shares(&ours);
        let (paper_pos, paper_ori) = paper::active_shares(&paper::TABLE4);
        let pct = |v: f64| format!("{:.0} %", v * 100.0);
        let _ = writeln!(
            out,
            "\nActive coefficients: position (φ1–φ3) {} here, {} in the paper (\"only about 50 %\"); \
             orientation (φ4–φ6) {} here, {} in the paper (\"only around 30 %\").",
            pct(pos),
            pct(paper_pos),
            pct(ori),
            pct(paper_ori)
        );
    }
    out
}

/// Row labels in the paper's style when the model is the paper's configuration (its 28 terms
/// in the paper's order), else the model's own term names.
fn row_labels(model: &SparseModel) -> Vec<String> {
    let names = model.term_names();
    if names.len() != paper::TABLE4_ROWS.len() {
        return names;
    }
    // The polynomial library's order is the paper's; the paper labels the inputs X … Yaw.
    paper::TABLE4_ROWS.iter().map(|s| (*s).to_owned()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;
    use sins_core::{ErrorStats, Library, SparseModel};

    fn stats(mae: f64) -> ErrorStats {
        ErrorStats {
            mae: vec![mae; 6],
            std: vec![mae / 2.0; 6],
            rmse: vec![0.0; 6],
            max: vec![0.0; 6],
        }
    }

    #[test]
    fn error_tables_set_ours_beside_the_papers() {
        let cv = CvReport {
            inputs: (0..6).map(|i| format!("x{i}")).collect(),
            targets: (0..6).map(|i| format!("y{i}")).collect(),
            splits: vec![SplitEvaluation {
                train_fraction: 0.7,
                n_train: 70,
                n_validation: 30,
                baseline: stats(10.0),
                corrected: stats(8.0),
                nonzeros: vec![3; 6],
                fit_seconds: 0.0,
                diagnostics: Vec::new(),
                angle_diagnostics: Vec::new(),
            }],
            residual: false,
            pairs: Vec::new(),
        };
        let text = error_tables(&cv);
        assert!(text.contains("### Table 3."), "{text}");
        assert!(text.contains("| LM (ours) | 10.00 (5.00) |"), "{text}");
        assert!(text.contains("| LM (paper) | 10.11 (10.20) | 7.39 (6.78) | 15.79 (13.69)"));
        assert!(text.contains("| improvement of the MAE (ours) | 1.25x |"));
        assert!(text.contains("| LM + SINS (paper) | 7.98 (8.98)"));
    }

    #[test]
    fn table_4_reproduces_the_papers_layout() {
        let names: Vec<String> = ["x_tx", "x_ty", "x_tz", "x_roll", "x_pitch", "x_yaw"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let terms = sins_library::Polynomial::default().terms(6).unwrap();
        let phi = Array2::from_shape_fn((28, 6), |(j, t)| paper::TABLE4[j][t]);
        let targets = names.iter().map(|n| n.replace("x_", "y_")).collect();
        let model = SparseModel::from_parts(names, targets, terms, phi).unwrap();
        let text = coefficient_table(&model);
        let rows: Vec<&str> = text
            .lines()
            .filter(|l| l.starts_with("| ") && !l.starts_with("| term"))
            .collect();
        assert_eq!(rows.len(), 28);
        assert_eq!(
            rows[0],
            "| 1 | -0.54955 | 5.48386 | -2.34268 | -0.80253 | 0.169695 | -0.76172 |"
        );
        assert_eq!(rows[7], "| X(t)X(t) | 0 | 0 | 0 | 0 | 0 | 0 |");
        assert!(rows[27].starts_with("| Yaw(t)Yaw(t) | 0.006045 | -0.03945"));
        assert!(
            text.contains("position (φ1–φ3) 50 % here, 50 % in the paper"),
            "{text}"
        );
        assert!(
            text.contains("orientation (φ4–φ6) 30 % here, 30 % in the paper"),
            "{text}"
        );
    }
}
