//! Streaming input on the command line: when a data file is read in chunks, the progress bar
//! shown while it is, and the streamed prediction.

use std::io::{IsTerminal, Write};
use std::ops::ControlFlow;
use std::path::Path;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use sins_core::angles::AngleColumns;
use sins_core::io::OutputFile;
use sins_core::stream::{AUTO_STREAM_BYTES, DataStream, Stage};
use sins_core::{CoreError, SparseModel, write_csv_header, write_csv_rows};

use super::CliError;

/// Whether the data files `data` and `targets` (when given) together hold at least
/// [`AUTO_STREAM_BYTES`], so they are read in chunks without being told. An `.npz` archive
/// counts what its members hold decompressed (a small archive of zeros may hold gigabytes). A
/// file whose size cannot be read counts as small (reading it whole reports the problem).
pub fn is_large(data: &Path, targets: Option<&Path>) -> bool {
    let size = |p: &Path| {
        let on_disk = std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
        let npz = p.extension().is_some_and(|e| e.eq_ignore_ascii_case("npz"));
        let inflated = if npz {
            sins_core::npy::npz_data_bytes(p)
        } else {
            None
        };
        on_disk.max(inflated.unwrap_or(0))
    };
    size(data).saturating_add(targets.map_or(0, size)) >= AUTO_STREAM_BYTES
}

/// How long a read runs before its progress is shown.
const SHOW_AFTER: Duration = Duration::from_secs(1);

/// The progress of a streamed read (or any long task): an indicatif bar of the rows read and
/// the rate, drawn on stderr once the read has taken a second, and only when stderr is a terminal (never in
/// pipes, files or tests).
pub struct Progress {
    started: Instant,
    message: String,
    unit: &'static str,
    total: Option<u64>,
    terminal: bool,
    bar: Option<ProgressBar>,
}

impl Progress {
    /// The progress of reading `what` (e.g. "training rows"), `total` rows when known.
    pub fn new(what: &'static str, total: Option<usize>) -> Self {
        Self::counting(what, "rows", total)
    }

    /// The progress of reading `what`, counted in `unit` (e.g. "images"), `total` when known.
    pub fn counting(what: &'static str, unit: &'static str, total: Option<usize>) -> Self {
        Self::task(format!("reading {what}"), unit, total)
    }

    /// The progress of any long task, labelled `message` (e.g. "simulating frames"), counted
    /// in `unit`, `total` when known.
    pub fn task(message: String, unit: &'static str, total: Option<usize>) -> Self {
        Self {
            started: Instant::now(),
            message,
            unit,
            total: total.map(|t| t as u64),
            terminal: std::io::stderr().is_terminal(),
            bar: None,
        }
    }

    /// Records that `rows` rows have been read.
    pub fn update(&mut self, rows: usize) {
        if !self.terminal {
            return;
        }
        if self.bar.is_none() && self.started.elapsed() >= SHOW_AFTER {
            let bar = ProgressBar::with_draw_target(self.total, ProgressDrawTarget::stderr());
            let unit = self.unit;
            let template = if self.total.is_some() {
                format!(
                    "{{msg}} {{wide_bar}} {{human_pos}}/{{human_len}} {unit} ({{per_sec}}, {{eta}} left)"
                )
            } else {
                format!("{{msg}} {{spinner}} {{human_pos}} {unit} ({{per_sec}})")
            };
            if let Ok(style) = ProgressStyle::with_template(&template) {
                bar.set_style(style);
            }
            bar.set_message(self.message.clone());
            bar.reset_elapsed();
            self.bar = Some(bar);
        }
        if let Some(bar) = &self.bar {
            bar.set_position(rows as u64);
        }
    }

    /// A callback for [`DataStream::for_each`].
    pub fn callback(&mut self) -> impl FnMut(usize) + '_ {
        move |rows| self.update(rows)
    }
}

/// The progress of a streamed command's passes over its file ([`Stage`]): a [`Progress`] per
/// pass, named by its stage, each shown once it has taken a second.
#[derive(Default)]
pub struct Passes {
    current: Option<(Stage, Progress)>,
}

impl Passes {
    /// Records that `rows` rows have been read in the pass `stage`.
    pub fn update(&mut self, stage: Stage, rows: usize) {
        if self.current.as_ref().is_none_or(|(s, _)| *s != stage) {
            let what = match stage {
                Stage::Counting => "rows (counting them)",
                Stage::Training => "training rows",
                Stage::Validation => "validation rows",
            };
            // The previous bar is cleared first (dropped), then the next one starts.
            self.current = None;
            self.current = Some((stage, Progress::new(what, None)));
        }
        if let Some((_, progress)) = &mut self.current {
            progress.update(rows);
        }
    }

    /// A callback for the streamed evaluations ([`sins_core::stream::evaluate_splits`]).
    pub fn callback(&mut self) -> impl FnMut(Stage, usize) + '_ {
        move |stage, rows| self.update(stage, rows)
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
    }
}

/// Predicts the rows of `data` with `model`, read in chunks, and writes them to `out` as they
/// are made (to a temporary renamed into place at the end: a failure part way leaves nothing).
/// Returns the number of rows.
///
/// # Errors
/// The file's errors (a bad cell, with its line and column), a prediction that is not finite
/// (with its line), and a failure to write.
pub fn predict(model: &SparseModel, data: &Path, out: &Path) -> Result<usize, CliError> {
    let stream = DataStream::open(data, None, model.inputs(), &[], &AngleColumns::None)?;
    let fail = |e: csv::Error| CoreError::Csv {
        path: out.to_path_buf(),
        message: e.to_string(),
    };
    let mut file = OutputFile::create(out)?;
    let mut progress = Progress::new("rows to predict", None);
    let mut rows = 0;
    {
        let mut writer = std::io::BufWriter::new(&mut file);
        write_csv_header(&mut writer, model.targets()).map_err(fail)?;
        stream.for_each(0..usize::MAX, 0, &mut progress.callback(), &mut |chunk| {
            let predicted =
                model.predict_located(chunk.inputs(), &|row| chunk.locate(data, row))?;
            rows += predicted.nrows();
            write_csv_rows(&mut writer, predicted.view())
                .map(|()| ControlFlow::Continue(()))
                .map_err(fail)
        })?;
        writer.flush().map_err(|e| {
            CliError::Core(CoreError::Io {
                path: out.to_path_buf(),
                source: e,
            })
        })?;
    }
    file.commit()?;
    Ok(rows)
}

/// The fallback the solvers take on an ill-conditioned Gram matrix when the rows are not in
/// memory (`sins_solvers::linalg::EIGEN_FALLBACK`).
const WITHOUT_ROWS: &str = sins_solvers::linalg::EIGEN_FALLBACK;

/// Warns when a streamed fit's solver found the Gram matrix too ill-conditioned to trust: in
/// memory it would have solved by a QR of Ψ, which a streamed fit cannot (it has no rows left).
pub fn warn_without_rows(model: &SparseModel) {
    let targets: Vec<&str> = model
        .fit_report()
        .diagnostics
        .iter()
        .filter_map(|d| match d {
            sins_core::Diagnostic::IllConditioned {
                target, fallback, ..
            } if fallback == WITHOUT_ROWS => model.targets().get(*target).map(String::as_str),
            _ => None,
        })
        .collect();
    if !targets.is_empty() {
        eprintln!(
            "warning: the Gram matrix of {} is too ill-conditioned to trust, and a fit that \
             streams its data has no rows left for the QR solve a fit in memory falls back on; \
             it solved by an eigen pseudo-inverse, which loses digits. Give --stable (a QR \
             accumulated chunk by chunk), read the data into memory (--no-stream), or scale \
             the inputs / lower the degree",
            targets.join(", ")
        );
    }
}
