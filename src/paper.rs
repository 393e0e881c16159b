//! The paper's published figures, so that every report can set ours beside them: Tables 1–3
//! (validation errors of LM and of LM with SINS at 30, 50 and 70 % training) and Table 4 (the
//! 70 % model's 28 × 6 coefficients). Transcribed from the paper; nothing here is computed.

/// One of the paper's Tables 1–3: per axis (X, Y, Z in mm; roll, pitch, yaw in degrees) the
/// mean absolute error on the validation rows and, in parentheses there, its standard deviation.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PaperTable {
    /// The table's number in the paper.
    pub number: u32,
    /// Share of the rows trained on.
    pub train_fraction: f64,
    /// LM's mean absolute error.
    pub lm_mae: [f64; 6],
    /// Standard deviation of LM's absolute error.
    pub lm_std: [f64; 6],
    /// LM with SINS: mean absolute error.
    pub sins_mae: [f64; 6],
    /// LM with SINS: standard deviation of the absolute error.
    pub sins_std: [f64; 6],
}

/// Tables 1, 2 and 3 of the paper.
pub const TABLES: [PaperTable; 3] = [
    PaperTable {
        number: 1,
        train_fraction: 0.3,
        lm_mae: [9.84, 7.30, 16.44, 0.93, 1.02, 1.15],
        lm_std: [9.86, 6.61, 14.07, 0.33, 0.89, 0.72],
        sins_mae: [8.01, 6.19, 11.62, 0.20, 0.85, 0.56],
        sins_std: [8.98, 5.76, 9.80, 0.18, 0.78, 0.46],
    },
    PaperTable {
        number: 2,
        train_fraction: 0.5,
        lm_mae: [9.85, 7.35, 16.23, 0.92, 1.01, 1.14],
        lm_std: [9.87, 6.62, 13.60, 0.32, 0.88, 0.71],
        sins_mae: [7.85, 6.04, 10.32, 0.19, 0.82, 0.53],
        sins_std: [8.70, 5.72, 9.20, 0.17, 0.74, 0.46],
    },
    PaperTable {
        number: 3,
        train_fraction: 0.7,
        lm_mae: [10.11, 7.39, 15.794, 0.91, 1.04, 1.10],
        lm_std: [10.20, 6.78, 13.69, 0.33, 0.87, 0.67],
        sins_mae: [7.98, 6.01, 9.66, 0.19, 0.81, 0.51],
        sins_std: [8.98, 5.84, 8.67, 0.17, 0.73, 0.46],
    },
];

/// The paper's labels of Table 4's rows, in its order: the constant, the six inputs, then
/// their products in the order x₁x₁, x₁x₂, …, x₆x₆ — the order of
/// `sins_library::Polynomial::default()`'s terms for six inputs.
pub const TABLE4_ROWS: [&str; 28] = [
    "1",
    "X(t)",
    "Y(t)",
    "Z(t)",
    "Roll(t)",
    "Pitch(t)",
    "Yaw(t)",
    "X(t)X(t)",
    "X(t)Y(t)",
    "X(t)Z(t)",
    "X(t)Roll(t)",
    "X(t)Pitch(t)",
    "X(t)Yaw(t)",
    "Y(t)Y(t)",
    "Y(t)Z(t)",
    "Y(t)Roll(t)",
    "Y(t)Pitch(t)",
    "Y(t)Yaw(t)",
    "Z(t)Z(t)",
    "Z(t)Roll(t)",
    "Z(t)Pitch(t)",
    "Z(t)Yaw(t)",
    "Roll(t)Roll(t)",
    "Roll(t)Pitch(t)",
    "Roll(t)Yaw(t)",
    "Pitch(t)Pitch(t)",
    "Pitch(t)Yaw(t)",
    "Yaw(t)Yaw(t)",
];

/// Table 4: the coefficients φ₁ … φ₆ (columns: targets X, Y, Z, roll, pitch, yaw) of the model
/// trained on 70 % of the data, rows as [`TABLE4_ROWS`]; the paper's zeros are zeros.
pub const TABLE4: [[f64; 6]; 28] = [
    [-0.54955, 5.483865, -2.34268, -0.80253, 0.169695, -0.76172],
    [0.984231, 0.01329, 0.006688, 0.0, 0.0, 0.0],
    [-0.00315, 0.994628, -0.00959, 0.0, -0.00201, 0.0],
    [0.001783, -0.00849, 0.934572, 0.0, 0.0, 0.0],
    [2.207604, -1.73696, 1.395375, 0.889916, -0.15587, -0.17946],
    [0.008375, -0.18872, 0.4609, -0.01473, 0.980488, -0.008],
    [0.519546, -0.77316, 0.382094, -0.01947, -0.06671, 0.892436],
    [0.0; 6],
    [0.0; 6],
    [0.0; 6],
    [0.0, -0.00318, 0.0, 0.0, 0.0, 0.0],
    [0.0; 6],
    [0.0, -0.00111, 0.0, 0.0, 0.0, 0.0],
    [0.0; 6],
    [0.0; 6],
    [-0.00285, 0.0, -0.00246, 0.0, 0.0, 0.0],
    [0.0; 6],
    [0.0; 6],
    [0.0; 6],
    [0.0; 6],
    [0.0; 6],
    [0.0; 6],
    [0.129671, -0.33664, 0.133981, -0.0037, -0.00789, -0.02765],
    [-0.11072, 0.008094, -0.12339, -0.00193, 0.018478, 0.00901],
    [0.085, -0.23532, 0.099387, 0.0, -0.00359, -0.02075],
    [-0.00346, -0.00202, 0.004847, 0.0, 0.0, 0.0],
    [-0.01809, -0.07036, 0.0, 0.006763, 0.005202, -0.0072],
    [0.006045, -0.03945, 0.021693, 0.0, 0.0, -0.00299],
];

/// The training times the paper reports for MATLAB at 30, 50 and 70 % of its 63 551 samples.
pub const MATLAB_SECONDS: [f64; 3] = [0.35, 0.68, 0.87];

/// The share of nonzero coefficients among the position targets (columns 0–2) and among the
/// orientation targets (columns 3–5) of a 28 × 6 coefficient table: the paper says "only about
/// 50 %" and "only around 30 %" (Table 4 gives 42 of 84 and 25 of 84).
pub fn active_shares(coefficients: &[[f64; 6]]) -> (f64, f64) {
    let share = |cols: std::ops::Range<usize>| {
        let total = coefficients.len() * cols.len();
        let active = coefficients
            .iter()
            .flat_map(|row| row[cols.clone()].iter())
            .filter(|&&c| c != 0.0)
            .count();
        active as f64 / total.max(1) as f64
    };
    (share(0..3), share(3..6))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_4_shares_are_the_papers() {
        let (position, orientation) = active_shares(&TABLE4);
        assert_eq!((position * 84.0).round(), 42.0);
        assert_eq!((orientation * 84.0).round(), 25.0);
    }

    #[test]
    fn ratios_quoted_in_the_text_follow_from_the_tables() {
        // "at least by 1.23, 1.18 and 1.42 and up to 1.26, 1.23 and 1.64 times for X, Y, Z"
        let ratio = |t: &PaperTable, i: usize| t.lm_mae[i] / t.sins_mae[i];
        let (first, last) = (&TABLES[0], &TABLES[2]);
        for (i, (lo, hi)) in [(1.23, 1.26), (1.18, 1.23), (1.42, 1.64)]
            .into_iter()
            .enumerate()
        {
            assert!((ratio(first, i) - lo).abs() < 0.01, "{i}");
            assert!((ratio(last, i) - hi).abs() < 0.01, "{i}");
        }
        // Roll: "at least 4.65 … up to 4.79".
        assert!((ratio(first, 3) - 4.65).abs() < 0.01);
        assert!((ratio(last, 3) - 4.79).abs() < 0.01);
    }

    #[test]
    fn table_4_rows_follow_the_polynomial_library() {
        use sins_core::Library;
        let names: Vec<String> = ["X", "Y", "Z", "Roll", "Pitch", "Yaw"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let terms = sins_library::Polynomial::default().terms(6).unwrap();
        for (term, label) in terms.iter().zip(TABLE4_ROWS) {
            // "X*Roll" ↔ "X(t)Roll(t)", "X^2" ↔ "X(t)X(t)", "1" ↔ "1".
            let ours = term.name(&names);
            let expanded = match ours.split_once('^') {
                Some((base, "2")) => format!("{base}*{base}"),
                _ => ours.clone(),
            };
            let theirs = label.replace("(t)", "*").trim_end_matches('*').to_owned();
            assert_eq!(expanded, theirs, "{ours} vs {label}");
        }
    }
}
