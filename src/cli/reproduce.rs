//! `sins reproduce`: the main job — simulate the paper's experiment from the pixels up, estimate
//! every frame with LM, fit SINS at 30/50/70 % and regenerate the paper's Tables 1–4 and
//! Figures 4–5 beside its own values.

use std::path::{Path, PathBuf};

use clap::Args;
use ndarray::s;
use sins::report::{figures, markdown};
use sins_core::io::NamedPath;
use sins_core::{CvReport, Dataset, SparseModel, split};

use super::CliError;
use super::common::{FormArgs, Outputs, say, to_json};
use super::cv::EvaluationArgs;
use super::experiment::{Run, SimulationArgs};

/// The training fraction of Table 4 and of Figures 4–5, as in the paper.
const FIGURE_FRACTION: f64 = 0.7;

/// Simulate the experiment and regenerate the paper's tables and figures.
#[derive(Args, Debug)]
#[command(after_help = "Examples:
  sins reproduce                                  # the paper scenario; the tables on the terminal
  sins reproduce --out results                    # results/report.md, tables.json, dataset.csv,
                                                  # scenario.json, figure4_position.{png,svg},
                                                  # figure5_orientation.{png,svg}
  sins reproduce --scenario ideal --samples 5000  # no error source: LM equals the truth
  sins reproduce --images --frames 500            # markers found in rendered images, compared
                                                  # with the projected path on the same frames

The data are simulated (the paper's are not public): ISO 9283 trajectories, the paper's rig and
camera target, and the error sources of a real rig, each a scenario parameter (see
`sins simulate --help`). The fit is the paper's: 28-term quadratic library, STLSQ λ = 0.001,
10 iterations, trained on the first 30, 50 and 70 % of the rows.")]
pub struct ReproduceArgs {
    #[command(flatten)]
    simulation: SimulationArgs,
    #[command(flatten)]
    evaluation: EvaluationArgs,
    /// Write the report, the tables as JSON, the data set, the scenario and the figures into
    /// this directory (created if needed).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Also write the data set (the CSV of `sins simulate`) to this file.
    #[arg(long, value_name = "data.csv")]
    write_data: Option<PathBuf>,
}

/// The files of `--out DIR`.
struct OutDir {
    report: PathBuf,
    tables: PathBuf,
    dataset: PathBuf,
    scenario: PathBuf,
    figures: [(PathBuf, PathBuf); 2],
}

impl OutDir {
    fn new(dir: &Path) -> Self {
        let figure = |stem: &str| {
            (
                dir.join(format!("{stem}.png")),
                dir.join(format!("{stem}.svg")),
            )
        };
        Self {
            report: dir.join("report.md"),
            tables: dir.join("tables.json"),
            dataset: dir.join("dataset.csv"),
            scenario: dir.join("scenario.json"),
            figures: [figure("figure4_position"), figure("figure5_orientation")],
        }
    }
}

/// Runs `sins reproduce`.
///
/// # Errors
/// Invalid parameters or scenario (named, before any work), clashing outputs, or outputs that
/// cannot be written; nothing is written on failure.
pub fn run(args: &ReproduceArgs) -> Result<(), CliError> {
    args.simulation.scenario()?;
    let dir = args.out.as_deref().map(OutDir::new);
    let made: Vec<NamedPath<'_>> = args
        .out
        .iter()
        .map(|d| NamedPath::new("--out", d))
        .collect();
    let inputs: Vec<_> = args.simulation.input().into_iter().collect();
    let mut written = vec![("--write-data", args.write_data.as_deref())];
    if let Some(d) = &dir {
        written.extend([
            ("--out (report.md)", Some(d.report.as_path())),
            ("--out (tables.json)", Some(d.tables.as_path())),
            ("--out (dataset.csv)", Some(d.dataset.as_path())),
        ]);
    }
    // Filled by the load step, read by the output step: the evaluation runs in between.
    let simulated: std::cell::OnceCell<Run> = std::cell::OnceCell::new();
    args.evaluation.run(
        &FormArgs::default(),
        &inputs,
        &written,
        &made,
        || {
            let run = args.simulation.simulate()?;
            say(&run.summary())?;
            say("\n")?;
            let data = sins::experiment::dataset(&run.simulation)?;
            let _ = simulated.set(run);
            Ok(data)
        },
        |data, cv, files| {
            let Some(run) = simulated.get() else {
                return Ok(());
            };
            if let Some(path) = &args.write_data {
                files.add(path, sins::experiment::to_csv(&run.simulation)?);
            }
            if let (Some(d), Some(root)) = (&dir, &args.out) {
                std::fs::create_dir_all(root).map_err(|source| sins_core::CoreError::Io {
                    path: root.clone(),
                    source,
                })?;
                report_files(args, run, data, cv, d, files)?;
            }
            Ok(())
        },
    )?;
    if let Some(root) = &args.out {
        say(&format!(
            "report, tables, data set, scenario and figures written to {}\n",
            root.display()
        ))?;
    }
    Ok(())
}

/// Everything `--out DIR` holds, added to `files`.
fn report_files(
    args: &ReproduceArgs,
    run: &Run,
    data: &Dataset,
    cv: &CvReport,
    dir: &OutDir,
    files: &mut Outputs,
) -> Result<(), CliError> {
    let model = model_at(args, data, FIGURE_FRACTION)?;
    let figure_list = draw_figures(run, data, &model, dir, files)?;
    files.add(&dir.report, report_markdown(run, cv, &model, &figure_list));
    files.add(&dir.tables, to_json(&tables_json(run, cv, &model)?)?);
    files.add(&dir.dataset, sins::experiment::to_csv(&run.simulation)?);
    files.add(&dir.scenario, run.scenario.to_json_string()?);
    Ok(())
}

/// The paper's configuration (or the options given) fitted on the first `fraction` of the rows.
fn model_at(args: &ReproduceArgs, data: &Dataset, fraction: f64) -> Result<SparseModel, CliError> {
    let (train, _) = split::train_validation(
        "--train-fractions",
        fraction,
        data.n_rows(),
        split::MIN_VALIDATION_ROWS,
    )?;
    let model = args.evaluation.model();
    Ok(SparseModel::fit(
        &data.rows(train)?,
        model
            .library(data.input_names(), &data.angle_columns())?
            .as_ref(),
        model
            .solver(Some((data.input_names(), data.target_names())))?
            .as_ref(),
    )?)
}

/// Figures 4 and 5 on the validation rows of the 70 % split; returns (caption, png file name).
fn draw_figures(
    run: &Run,
    data: &Dataset,
    model: &SparseModel,
    dir: &OutDir,
    files: &mut Outputs,
) -> Result<Vec<(String, String)>, CliError> {
    let (_, validation) = split::train_validation(
        "--train-fractions",
        FIGURE_FRACTION,
        data.n_rows(),
        split::MIN_VALIDATION_ROWS,
    )?;
    let times: Vec<f64> = run
        .simulation
        .rows()
        .skip(validation.start)
        .map(|(f, _, _)| f.t / 60.0)
        .collect();
    let x = data.inputs().slice_move(s![validation.clone(), ..]);
    let y = data.targets().slice_move(s![validation, ..]);
    let corrected = model.predict(x)?;
    let column = |m: ndarray::ArrayView2<'_, f64>, j: usize| m.column(j).to_vec();
    let captions = [
        "Figure 4. Position tracking on the validation rows (model trained on 70 %)",
        "Figure 5. Orientation tracking on the validation rows (model trained on 70 %)",
    ];
    let labels = [
        ["X (mm)", "Y (mm)", "Z (mm)"],
        ["Roll (°)", "Pitch (°)", "Yaw (°)"],
    ];
    let mut list = Vec::new();
    for (k, ((caption, axes), (png, svg))) in
        captions.iter().zip(labels).zip(&dir.figures).enumerate()
    {
        let series: Vec<[Vec<f64>; 3]> = (0..3)
            .map(|a| {
                let j = 3 * k + a;
                [column(y, j), column(x, j), column(corrected.view(), j)]
            })
            .collect();
        let panels: Vec<figures::Panel<'_>> = series
            .iter()
            .zip(axes)
            .map(|([truth, lm, sins], label)| figures::Panel {
                label: label.to_owned(),
                // Drawn in this order, the truth last so that it shows on top.
                traces: vec![
                    figures::Trace {
                        label: "LM",
                        values: lm,
                        color: figures::LM,
                    },
                    figures::Trace {
                        label: "LM + SINS",
                        values: sins,
                        color: figures::SINS,
                    },
                    figures::Trace {
                        label: "laser tracker",
                        values: truth,
                        color: figures::TRUTH,
                    },
                ],
            })
            .collect();
        let figure = figures::time_series(caption, &times, &panels)
            .map_err(|e| CliError::Invalid(e.to_string()))?;
        files.add(png, figure.png);
        files.add(svg, figure.svg);
        list.push((
            (*caption).to_owned(),
            png.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
        ));
    }
    Ok(list)
}

/// `report.md`.
fn report_markdown(
    run: &Run,
    cv: &CvReport,
    model: &SparseModel,
    figures: &[(String, String)],
) -> String {
    let mut out =
        String::from("# The paper's experiment, simulated: Tables 1–4 and Figures 4–5\n\n");
    out.push_str(
        "These numbers come from a simulation of the paper's experiment (its data are not public), \
         not from its rig: ISO 9283 trajectories, the paper's camera target seen by a 640 × 480 \
         camera, the error sources of a real rig, Levenberg–Marquardt PnP per frame, then the \
         paper's SINS fit (28-term quadratic library, STLSQ λ = 0.001, 10 iterations). The \
         paper's values stand beside ours; where they differ, the simulation's physics, not the \
         method, is the first suspect.\n\n",
    );
    out.push_str("## The run\n\n");
    out.push_str(if run.simulation.rendered {
        "The markers of every frame were found by the detector in a rendered image of the \
         printed target (the image path, `--images`); the projected path ran on the same frames \
         for comparison.\n\n"
    } else {
        "The markers of every frame were chosen by the detectability rule and their true \
         corners projected, plus corner noise (the projected path; `--images` renders and \
         detects instead).\n\n"
    });
    out.push_str(&run.summary());
    let motion = run.simulation.frames.len();
    out.push_str(&format!(
        "\n{motion} synchronised samples; the scenario is in `scenario.json`, every frame in \
         `dataset.csv`.\n\n## Tables 1–3\n\n"
    ));
    out.push_str(&markdown::error_tables(cv));
    out.push_str("\n## Table 4\n\n");
    out.push_str(&markdown::coefficient_table(model));
    out.push_str("\n## Fit times\n\n| training share | ours (s) | the paper's MATLAB (s) |\n|---|---:|---:|\n");
    for (split, matlab) in cv.splits.iter().zip(sins::paper::MATLAB_SECONDS) {
        out.push_str(&format!(
            "| {:.0} % | {:.4} | {matlab} |\n",
            split.train_fraction * 100.0,
            split.fit_seconds
        ));
    }
    out.push_str("\n## Figures 4 and 5\n\n");
    for (caption, file) in figures {
        out.push_str(&format!("![{caption}]({file})\n\n"));
    }
    out
}

/// `tables.json`: the schema of `sins cv --json` (`inputs`, `targets`, `splits`) plus the
/// paper's values, Table 4 (ours), the scenario and what the simulation produced.
fn tables_json(
    run: &Run,
    cv: &CvReport,
    model: &SparseModel,
) -> Result<serde_json::Value, CliError> {
    let mut value = serde_json::to_value(cv)
        .map_err(|e| CliError::Invalid(format!("cannot encode the tables: {e}")))?;
    let coefficients: Vec<Vec<f64>> = model
        .coefficients()
        .rows()
        .into_iter()
        .map(|r| r.to_vec())
        .collect();
    let scenario: serde_json::Value = serde_json::from_str(&run.scenario.to_json_string()?)
        .map_err(|e| CliError::Invalid(format!("cannot encode the scenario: {e}")))?;
    if let Some(obj) = value.as_object_mut() {
        obj.insert(
            "paper".into(),
            serde_json::json!({
                "tables": sins::paper::TABLES,
                "table4": sins::paper::TABLE4,
                "table4_rows": sins::paper::TABLE4_ROWS,
            }),
        );
        obj.insert(
            "table4".into(),
            serde_json::json!({
                "train_fraction": FIGURE_FRACTION,
                "terms": model.term_names(),
                "coefficients": coefficients,
            }),
        );
        obj.insert("scenario".into(), scenario);
        obj.insert(
            "simulation".into(),
            serde_json::json!({
                "name": run.name,
                "seed": run.simulation.seed,
                "samples": run.simulation.frames.len(),
                "estimated": run.simulation.rows().count(),
                "missing": run.simulation.missing_counts(),
                "seconds": run.seconds,
                "path": if run.simulation.rendered { "images" } else { "projected" },
                "lm_errors": run.simulation.errors(),
                "projected": run.comparison.as_ref().map(|p| serde_json::json!({
                    "estimated": p.rows().count(),
                    "missing": p.missing_counts(),
                    "lm_errors": p.errors(),
                })),
            }),
        );
    }
    Ok(value)
}
