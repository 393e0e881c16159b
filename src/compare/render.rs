//! The comparison as text: validation MAE (std) per target for the uncorrected estimate and
//! every variant, with nonzeros and fit time, then each variant's ratio to the baseline.

use std::fmt::Write;

use sins_core::numbers::{fixed, significant};

use super::Comparison;

impl Comparison {
    /// Two tables: the validation errors (MAE, std in parentheses) with nonzeros and fit time,
    /// then the MAE ratios to the baseline (below 1: better than the paper's configuration).
    pub fn render(&self) -> String {
        let mut out = String::new();
        // Whole percent where that is exact enough; else as many digits as the fraction needs
        // (0.999 is 99.9 %, not 100 %).
        let pct = |p: f64| format!("{} %", significant(p * 100.0, 6));
        let _ = writeln!(
            out,
            "Trained on the first {} of the rows ({}), validated on the remaining {} ({} rows)",
            pct(self.train_fraction),
            self.n_train,
            pct(1.0 - self.train_fraction),
            self.n_validation
        );
        let label = self
            .variants
            .iter()
            .map(|v| v.name.chars().count())
            .chain([11])
            .max()
            .unwrap_or(11)
            + 2;
        let cell = |mae: f64, std: f64| format!("{} ({})", fixed(mae, 4), fixed(std, 4));
        // Every column as wide as its widest cell or header, two spaces apart.
        let cells = self
            .variants
            .iter()
            .map(|v| &v.corrected)
            .chain([&self.uncorrected])
            .flat_map(|e| e.mae.iter().zip(&e.std).map(|(m, s)| cell(*m, *s)));
        let width = self
            .targets
            .iter()
            .map(|t| t.chars().count() + 3)
            .chain(cells.map(|c| c.chars().count()))
            .max()
            .unwrap_or(0)
            + 2;
        let header = |out: &mut String, title: &str| {
            let _ = write!(out, "{title:<label$}");
            for t in &self.targets {
                let _ = write!(out, "{:>width$}", format!("E({t})"));
            }
        };

        out.push('\n');
        header(&mut out, "validation MAE (std)");
        let _ = writeln!(out, "  {:>18}  {:>10}", "nonzeros", "fit");
        let _ = write!(out, "{:<label$}", super::UNCORRECTED_ROW);
        for (m, s) in self.uncorrected.mae.iter().zip(&self.uncorrected.std) {
            let _ = write!(out, "{:>width$}", cell(*m, *s));
        }
        out.push('\n');
        for v in &self.variants {
            let _ = write!(out, "{:<label$}", v.name);
            for (m, s) in v.corrected.mae.iter().zip(&v.corrected.std) {
                let _ = write!(out, "{:>width$}", cell(*m, *s));
            }
            let nonzeros: Vec<String> = v.nonzeros.iter().map(usize::to_string).collect();
            let _ = writeln!(
                out,
                "  {:>18}  {:>7} ms",
                nonzeros.join(","),
                fixed(v.fit_seconds * 1e3, 1)
            );
        }

        out.push('\n');
        header(&mut out, "MAE / baseline's");
        out.push('\n');
        for v in &self.variants {
            let _ = write!(out, "{:<label$}", v.name);
            for r in &v.ratio_to_baseline {
                let _ = write!(out, "{:>width$}", fixed(*r, 3));
            }
            out.push('\n');
        }

        let chosen: Vec<_> = self
            .variants
            .iter()
            .filter_map(|v| Some((v, v.parameter.as_ref()?, v.levels.as_ref()?)))
            .collect();
        if !chosen.is_empty() {
            out.push('\n');
            header(&mut out, "levels chosen by CV");
            out.push('\n');
            for (v, parameter, levels) in chosen {
                let _ = write!(out, "{:<label$}", v.name);
                let symbol = if parameter == "lambda" { "λ" } else { "α" };
                for l in levels {
                    let level = match l {
                        Some(l) => format!("{symbol} {}", significant(*l, 3)),
                        None => super::UNCORRECTED_ROW.to_owned(),
                    };
                    let _ = write!(out, "{level:>width$}");
                }
                out.push('\n');
            }
        }
        out.push('\n');
        for v in &self.variants {
            let _ = writeln!(out, "{:<label$}{}", v.name, v.spec);
        }
        out
    }
}
