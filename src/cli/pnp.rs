//! `sins pnp`: camera poses of a known point set from its images, by PnP (closed-form starts and
//! Levenberg–Marquardt refinement), one pose per case; a case that cannot be solved is recorded
//! in place.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use pose_vision::pnp::batch::{CaseOutcome, PnpBatch};
use pose_vision::{PnpParams, PnpResult, VisionError};
use serde::Serialize;

use super::CliError;
use super::common::{check_paths, say_beside};
use sins_core::io::NamedPath;

/// Arguments of `sins pnp`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
Examples:
  sins pnp --input cases.json --out poses.json
  sins pnp --input cases.json --out poses.json --strict

Input (one object-point set shared by all cases, image points in pixel-centre coordinates,
the centre of pixel (0, 0) being (0, 0), in the order of the object points; a leading UTF-8
byte-order mark is skipped):
  {\"camera\": {\"fx\": 1500, \"fy\": 1500, \"cx\": 319.5, \"cy\": 239.5,
              \"width\": 640, \"height\": 480, \"distortion\": [k1, k2, p1, p2, k3]},
   \"object_points\": [[x, y, z], ...],
   \"cases\": [{\"image_points\": [[u, v], ...]}, ...]}

Output, one record per case in input order (p_cam = R(rvec)·p_obj + tvec; rvec is the
Rodrigues vector in radians, tvec in the units of the object points):
  {\"seconds\": total solve time without I/O,
   \"poses\": [{\"rvec\": [..], \"tvec\": [..], \"rmse_px\", \"iterations\", \"converged\",
              \"termination\", \"covariance\": 6x6 rows of [rvec; tvec] or null}, ...]}

A case that cannot be solved (a point count that differs from the object points', non-finite or
out-of-range coordinates, degenerate or inconsistent points, points behind the camera) does not
stop the others: its record is {\"error\": \"why\", \"converged\": false} with rvec, tvec,
rmse_px, iterations, termination and covariance null, a summary goes to stderr, and the exit
status is 0. With --strict any failed case is an error instead (exit status 1, naming the case;
no output file). A case whose refinement stops without converging is not a failure: it has
\"converged\": false and its pose. A file that is malformed, has an invalid camera, or has object
points no case can solve (fewer than 4, coincident, collinear, out of range) is an error either
way.")]
pub struct PnpArgs {
    /// Input JSON with the camera, the object points and the cases.
    #[arg(long, value_name = "FILE.json")]
    pub input: PathBuf,
    /// Output JSON with one record per case (written atomically).
    #[arg(long, value_name = "FILE.json")]
    pub out: PathBuf,
    /// Fail (exit status 1, no output) if any case cannot be solved, instead of recording it.
    #[arg(long)]
    pub strict: bool,
}

/// The output file: `{"seconds", "poses": [...]}`, each case's record made as it is written,
/// so that a million cases do not hold a million records and their text at once.
struct Output<'a> {
    seconds: f64,
    outcomes: &'a [CaseOutcome],
}

impl Serialize for Output<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        struct Poses<'a>(&'a [CaseOutcome]);
        impl Serialize for Poses<'_> {
            fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
                serializer.collect_seq(self.0.iter().map(PoseOut::from))
            }
        }
        let mut output = serializer.serialize_struct("Output", 2)?;
        output.serialize_field("seconds", &self.seconds)?;
        output.serialize_field("poses", &Poses(self.outcomes))?;
        output.end()
    }
}

/// One case's record: a solved case's fields, or nulls and the reason.
#[derive(Serialize)]
struct PoseOut {
    rvec: Option<[f64; 3]>,
    tvec: Option<[f64; 3]>,
    rmse_px: Option<f64>,
    iterations: Option<u64>,
    converged: bool,
    termination: Option<String>,
    covariance: Option<[[f64; 6]; 6]>,
    /// Only in a failed case's record, so solved records keep their fields exactly.
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<String>,
}

impl From<&CaseOutcome> for PoseOut {
    fn from(outcome: &CaseOutcome) -> Self {
        match outcome {
            Ok(r) => Self::solved(r),
            Err(e) => Self {
                rvec: None,
                tvec: None,
                rmse_px: None,
                iterations: None,
                converged: false,
                termination: None,
                covariance: None,
                error: Some(e.to_string()),
            },
        }
    }
}

impl PoseOut {
    fn solved(r: &PnpResult) -> Self {
        Self {
            rvec: Some(r.pose.rodrigues().into()),
            tvec: Some(r.pose.translation.into()),
            rmse_px: Some(r.rmse_px),
            iterations: Some(r.iterations),
            converged: r.converged,
            termination: Some(r.termination.to_string()),
            // Symmetric, so the column-major arrays are also its rows.
            covariance: r.covariance.map(Into::into),
            error: None,
        }
    }
}

/// Failed cases listed by index in the stderr summary and the --strict error.
const LISTED_FAILURES: usize = 3;

/// Runs `sins pnp`.
///
/// # Errors
/// [`CliError::Vision`] for an unreadable or invalid input file, [`CliError::Invalid`] naming
/// the first failed case with `--strict`, [`CliError::Core`] if the output cannot be written.
pub fn run(args: &PnpArgs) -> Result<(), CliError> {
    check_paths(
        &[NamedPath::new("--input", &args.input)],
        &[("--out", Some(&args.out))],
    )?;
    let batch = PnpBatch::from_path(&args.input)?;
    let solver = PnpParams::default().check().map_err(VisionError::from)?;
    let clock = Instant::now();
    let outcomes = batch.solve(&solver);
    let seconds = clock.elapsed().as_secs_f64();

    let failures = Failures::of(&outcomes);
    if args.strict && failures.count > 0 {
        return Err(CliError::Invalid(format!(
            "{} (--strict; without it failed cases are recorded in place)",
            failures.describe(outcomes.len())
        )));
    }
    let output = Output {
        seconds,
        outcomes: &outcomes,
    };
    // Written through a buffer into the atomic output, not formed whole first (the text of a
    // million records is 1.7 GB).
    let mut file = sins_core::io::OutputFile::create(&args.out)?;
    let json_error = |source| CliError::Json {
        path: args.out.clone(),
        source,
    };
    {
        let mut writer = std::io::BufWriter::with_capacity(1 << 16, &mut file);
        serde_json::to_writer_pretty(&mut writer, &output).map_err(json_error)?;
        writer.flush().map_err(|source| sins_core::CoreError::Io {
            path: args.out.clone(),
            source,
        })?;
    }
    file.commit()?;
    if failures.count > 0 {
        eprintln!(
            "warning: {}; their records in {} hold the reason in \"error\"",
            failures.describe(outcomes.len()),
            args.out.display()
        );
    }
    let not_converged = outcomes
        .iter()
        .filter(|o| o.as_ref().is_ok_and(|r| !r.converged))
        .count();
    say_beside(
        [args.out.as_path()],
        &format!(
            "solved {} of {} case(s) in {seconds:.6} s ({not_converged} not converged, {} failed); \
         wrote {}\n",
            outcomes.len() - failures.count,
            outcomes.len(),
            failures.count,
            args.out.display()
        ),
    )?;
    Ok(())
}

/// How many cases failed, and the first few with their reasons.
struct Failures {
    count: usize,
    first: Vec<(usize, String)>,
}

impl Failures {
    fn of(outcomes: &[CaseOutcome]) -> Self {
        let mut failed = outcomes
            .iter()
            .enumerate()
            .filter_map(|(i, o)| o.as_ref().err().map(|e| (i, e.to_string())));
        let first: Vec<_> = failed.by_ref().take(LISTED_FAILURES).collect();
        Self {
            count: first.len() + failed.count(),
            first,
        }
    }

    /// "2 of 5 case(s) failed: case 1: …; case 3: …" with "and N more" past the listed ones.
    fn describe(&self, total: usize) -> String {
        let listed: Vec<String> = self
            .first
            .iter()
            .map(|(i, reason)| format!("case {i}: {reason}"))
            .collect();
        let more = self.count - self.first.len();
        format!(
            "{} of {total} case(s) failed: {}{}",
            self.count,
            listed.join("; "),
            if more > 0 {
                format!("; and {more} more")
            } else {
                String::new()
            }
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pose_vision::PnpError;

    #[test]
    fn the_summary_lists_the_first_failures_and_counts_the_rest() {
        let outcomes: Vec<CaseOutcome> = (0..6)
            .map(|i| {
                Err(PnpError::Singular(if i % 2 == 0 {
                    "the DLT"
                } else {
                    "the homography"
                }))
            })
            .collect();
        let text = Failures::of(&outcomes).describe(9);
        assert!(text.starts_with("6 of 9 case(s) failed: case 0: singular system in the DLT"));
        assert!(
            text.contains("; case 2: ") && !text.contains("case 3"),
            "{text}"
        );
        assert!(text.ends_with("; and 3 more"), "{text}");
    }

    #[test]
    fn the_input_is_never_the_output() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("cases.json");
        std::fs::write(&input, "{}").unwrap();
        let err = run(&PnpArgs {
            input: input.clone(),
            out: input,
            strict: false,
        })
        .unwrap_err();
        assert!(
            err.to_string()
                .contains("is the same file as the input --input"),
            "{err}"
        );
    }
}
