//! Writing a command's files all together, and printing its summary.

use std::path::{Path, PathBuf};

use sins_core::io::NamedPath;

use super::CliError;

/// The files a command writes, gathered so that nothing is written until everything is ready
/// and all of them are made visible together (see [`sins_core::io::write_outputs`]).
#[derive(Debug, Default)]
pub struct Outputs {
    files: Vec<(PathBuf, Vec<u8>)>,
}

impl Outputs {
    /// Adds a file to write.
    pub fn add(&mut self, path: &Path, bytes: impl Into<Vec<u8>>) {
        self.files.push((path.to_path_buf(), bytes.into()));
    }

    /// Writes every file: all are written and synced first, then renamed into place.
    ///
    /// # Errors
    /// The first file that cannot be written; then none is changed.
    pub fn write(self) -> Result<(), CliError> {
        let refs: Vec<(&Path, &[u8])> = self
            .files
            .iter()
            .map(|(p, b)| (p.as_path(), b.as_slice()))
            .collect();
        Ok(sins_core::io::write_outputs(&refs)?)
    }
}

/// Refuses outputs that coincide with each other or with an input, or that cannot be written
/// where they are named, before any work (see [`sins_core::io::check_distinct_paths`] and
/// [`sins_core::io::check_output_location`]). `outputs` pairs each option with its path, when
/// the option was given.
///
/// # Errors
/// [`CliError::Core`] naming the options.
pub fn check_paths(
    inputs: &[NamedPath<'_>],
    outputs: &[(&'static str, Option<&Path>)],
) -> Result<(), CliError> {
    check_paths_making(inputs, outputs, &[])
}

/// [`check_paths`] for a command that also makes the directories `made` (each with its option)
/// and writes some outputs in them: a directory there must not be a file nor the path of an
/// output, and the outputs may be in it before it exists.
///
/// # Errors
/// As [`check_paths`], and [`CliError::Core`] for a made directory that is an existing file.
pub fn check_paths_making(
    inputs: &[NamedPath<'_>],
    outputs: &[(&'static str, Option<&Path>)],
    made: &[NamedPath<'_>],
) -> Result<(), CliError> {
    for dir in made {
        if dir.path.exists() && !dir.path.is_dir() || sins_core::io::is_stdout(dir.path) {
            return Err(sins_core::CoreError::invalid(
                dir.option,
                dir.path.display(),
                "is not a directory: this option takes a directory (made if missing)",
            )
            .into());
        }
    }
    let made_dirs: Vec<&Path> = made.iter().map(|d| d.path).collect();
    let outputs: Vec<NamedPath<'_>> = outputs
        .iter()
        .filter_map(|&(option, path)| path.map(|p| NamedPath::new(option, p)))
        .collect();
    // A file to write where a directory is to be made (neither exists yet).
    let absolute = |p: &Path| std::path::absolute(p).ok();
    for dir in made {
        if let Some(file) = outputs
            .iter()
            .find(|o| absolute(o.path).is_some() && absolute(o.path) == absolute(dir.path))
        {
            return Err(sins_core::CoreError::invalid(
                dir.option,
                dir.path.display(),
                format!(
                    "is the path of {} too; give the directory its own path",
                    file.option
                ),
            )
            .into());
        }
    }
    for &output in &outputs {
        sins_core::io::check_output_location(output, &made_dirs)?;
    }
    Ok(sins_core::io::check_distinct_paths(inputs, &outputs)?)
}

/// Pretty JSON of any serialisable value, for output files.
pub fn to_json<T: serde::Serialize>(value: &T) -> Result<String, CliError> {
    serde_json::to_string_pretty(value)
        .map_err(|e| CliError::Invalid(format!("cannot serialise the output: {e}")))
}

/// Writes to stdout; a closed pipe (`sins … | head`) ends the output quietly instead of
/// panicking as `print!` would. Every subcommand prints through it.
pub fn say(text: &str) -> Result<(), CliError> {
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(CliError::Invalid(format!("cannot write to stdout: {e}")))
        }
        _ => Ok(()),
    }
}

/// Prints a summary of a command whose outputs go to `outs`: to stdout, or to stderr when one
/// of them is itself standard output (`--out -`, `/dev/stdout`), so the data stay clean for the
/// next program in the pipe. `outs` is any iterator of paths: `[&path]`, an `Option<&Path>`.
pub fn say_beside<'a>(
    outs: impl IntoIterator<Item = &'a Path>,
    text: &str,
) -> Result<(), CliError> {
    if outs.into_iter().any(sins_core::io::is_stdout) {
        eprint!("{text}");
        Ok(())
    } else {
        say(text)
    }
}
