//! `sins cv`: the paper's time-series evaluation, printed as its Tables 1–3.

use std::path::{Path, PathBuf};

use clap::Args;
use sins_core::io::NamedPath;
use sins_core::stream;
use sins_core::{CvReport, Dataset, FitOptions, evaluate_splits_with, render_tables};

use super::CliError;
use super::common::{
    DataArgs, FormArgs, ModelArgs, Outputs, check_paths_making, print_angle_summary,
    print_diagnostic_summary, say_beside, to_json, with_rows_advice,
};
use super::stream::Passes;

/// Train on the first part of the rows, validate on the rest, for several fractions.
#[derive(Args, Debug)]
#[command(
    after_help = "The baseline takes each target's paired input as its estimate (by position, or
--pairs): the camera's pose against the tracker's; errors on angle targets (see --angles) are
wrapped, in the baseline too. A split where a target's corrected validation MAE is worse than
the baseline's is reported on stderr and in the JSON (diagnostics, kind worse_than_uncorrected).
Example (the paper's Tables 1-3):
  sins cv --data poses.csv \\
      --inputs x_tx,x_ty,x_tz,x_roll,x_pitch,x_yaw \\
      --targets y_tx,y_ty,y_tz,y_roll,y_pitch,y_yaw \\
      --train-fractions 0.3,0.5,0.7 --json cv.json"
)]
pub struct CvArgs {
    #[command(flatten)]
    data: DataArgs,
    #[command(flatten)]
    evaluation: EvaluationArgs,
    #[command(flatten)]
    form: FormArgs,
}

/// The evaluation's options, shared by `sins cv` and `sins reproduce`.
#[derive(Args, Debug)]
pub struct EvaluationArgs {
    /// Training fractions, each in (0, 1).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0.3,0.5,0.7",
        allow_hyphen_values = true,
        value_name = "P,…"
    )]
    train_fractions: Vec<f64>,
    #[command(flatten)]
    model: ModelArgs,
    /// Also write the results as JSON.
    #[arg(long, value_name = "out.json")]
    json: Option<PathBuf>,
}

impl EvaluationArgs {
    /// The library and solver options.
    pub fn model(&self) -> &ModelArgs {
        &self.model
    }

    /// Checks every parameter and that the outputs (`--json` and `also_written`) are distinct
    /// from each other and from `inputs`, then gets the data from `load`, evaluates every split
    /// in the `form` asked for, prints the tables and writes the JSON and `extra_outputs`
    /// together.
    pub fn run(
        &self,
        form: &FormArgs,
        inputs: &[NamedPath<'_>],
        also_written: &[(&'static str, Option<&Path>)],
        made: &[NamedPath<'_>],
        load: impl FnOnce() -> Result<Dataset, CliError>,
        extra_outputs: impl FnOnce(&Dataset, &CvReport, &mut Outputs) -> Result<(), CliError>,
    ) -> Result<CvReport, CliError> {
        let options = self.checked(form, inputs, also_written, made)?;
        let data = load()?;
        let solver = self
            .model
            .solver(Some((data.input_names(), data.target_names())))?;
        let library = self
            .model
            .library(data.input_names(), &data.angle_columns())?;
        form.check(&options, &data)?;
        let report = evaluate_splits_with(
            &data,
            &self.train_fractions,
            library.as_ref(),
            solver.as_ref(),
            &options,
        )
        .map_err(with_rows_advice(ROWS_ADVICE))?;
        let mut files = self.json_file(&report)?;
        extra_outputs(&data, &report, &mut files)?;
        self.report(report, files)
    }

    /// [`EvaluationArgs::run`] on the file of `data` read in chunks, never whole
    /// ([`stream::evaluate_splits`]).
    pub fn run_streamed(&self, form: &FormArgs, data: &DataArgs) -> Result<CvReport, CliError> {
        let options = self.checked(form, &data.inputs(), &[], &[])?;
        let stream = data.open_stream()?;
        let (inputs, targets) = (stream.input_names(), stream.target_names());
        form.check_stream(&options, &stream, data)?;
        let solver = self.model.solver(Some((inputs, targets)))?;
        let library = self.model.library(inputs, &data.angle_columns()?)?;
        let mut passes = Passes::default();
        let report = stream::evaluate_splits(
            &stream,
            &self.train_fractions,
            library.as_ref(),
            solver.as_ref(),
            &options,
            &mut passes.callback(),
        )
        .map_err(with_rows_advice(ROWS_ADVICE))?;
        drop(passes);
        let files = self.json_file(&report)?;
        self.report(report, files)
    }

    /// The options of the form, every parameter checked and the outputs checked distinct, before
    /// the data are read (the per-target counts and --keep once their columns are known).
    fn checked(
        &self,
        form: &FormArgs,
        inputs: &[NamedPath<'_>],
        also_written: &[(&'static str, Option<&Path>)],
        made: &[NamedPath<'_>],
    ) -> Result<FitOptions, CliError> {
        self.model.solver(None)?;
        let options = form.options(true)?;
        for &p in &self.train_fractions {
            sins_core::split::check_holdout_fraction("--train-fractions", p)?;
        }
        let mut outputs = vec![("--json", self.json.as_deref())];
        outputs.extend_from_slice(also_written);
        check_paths_making(inputs, &outputs, made)?;
        Ok(options)
    }

    /// The files to write: the JSON of `report` first, when asked for (before any file
    /// another output adds, so that they are written in that order).
    fn json_file(&self, report: &CvReport) -> Result<Outputs, CliError> {
        let mut files = Outputs::default();
        if let Some(path) = &self.json {
            files.add(path, to_json(report)?);
        }
        Ok(files)
    }

    /// Writes `files`, then prints the tables and what the splits reported.
    fn report(&self, report: CvReport, files: Outputs) -> Result<CvReport, CliError> {
        files.write()?;
        let say = |text: &str| say_beside(self.json.as_deref(), text);
        say(&render_tables(&report))?;
        print_diagnostic_summary(
            report.splits.iter().flat_map(|s| &s.diagnostics),
            report.splits.len(),
            "splits",
            &report.targets,
            false,
        );
        print_angle_summary(
            report.splits.iter().flat_map(|s| &s.angle_diagnostics),
            report.splits.len(),
            "splits",
        );
        if let Some(path) = &self.json {
            say(&format!("results written to {}\n", path.display()))?;
        }
        Ok(report)
    }
}

/// How to get more training rows, for a split too short for the library.
const ROWS_ADVICE: &str = "larger --train-fractions";

/// Runs `sins cv`: in memory, or streamed when the data are large or `--stream` is given.
pub fn run(args: &CvArgs) -> Result<(), CliError> {
    if args.data.streams() {
        args.evaluation.run_streamed(&args.form, &args.data)?;
    } else {
        args.evaluation.run(
            &args.form,
            &args.data.inputs(),
            &[],
            &[],
            || args.data.load(),
            |_, _, _| Ok(()),
        )?;
    }
    Ok(())
}
