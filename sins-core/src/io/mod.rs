//! Output files that never lose data.
//!
//! Every file the toolkit writes goes through [`OutputFile`] (or [`write_output`] for bytes at
//! hand). What happens depends on what the path names:
//!
//! - **`-`**: standard output, written directly.
//! - **A regular file, or a name that does not exist yet**: the bytes go to a hidden temporary
//!   file (`.sins-*.tmp`) in the destination's directory, which is synced to disk and only then
//!   renamed over the destination. An interrupted or failing run leaves the old file or the new
//!   one, never half of one. A replaced file keeps its permissions (and, where allowed, its
//!   owner); a new file gets the usual `0666 & !umask`.
//! - **A symbolic link**: followed, so the file it points to is replaced and the link stays.
//! - **Anything else** — a character device (`/dev/null`, a terminal), a FIFO, a socket, or a
//!   path under `/dev` or `/proc` (`/dev/stdout`) — is written directly: renaming a temporary
//!   over a device would replace the device with a regular file.
//!
//! Temporaries in flight are registered so that a signal handler can remove them
//! ([`remove_pending_temporaries`]) before the process exits on SIGINT or SIGTERM.
//!
//! Commands that write several files check first that no two of them, and none of them and an
//! input, are the same file ([`check_distinct_paths`]).

use std::ffi::OsString;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Component, Path, PathBuf};
use std::sync::Mutex;

use crate::error::CoreError;

/// The temporaries being written, for [`remove_pending_temporaries`].
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Symbolic links followed before a path is declared a loop (Linux's own limit is 40).
const MAX_LINK_HOPS: usize = 40;

/// Removes every temporary file an [`OutputFile`] is still writing. Meant for a signal handler
/// that is about to end the process: after it, no `.sins-*.tmp` is left behind.
pub fn remove_pending_temporaries() {
    let pending = PENDING.lock().unwrap_or_else(|e| e.into_inner());
    for path in pending.iter() {
        let _ = std::fs::remove_file(path);
    }
}

fn register(path: &Path) {
    PENDING
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .push(path.to_path_buf());
}

fn unregister(path: &Path) {
    let mut pending = PENDING.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(i) = pending.iter().position(|p| p == path) {
        pending.swap_remove(i);
    }
}

/// An output being written; nothing is visible at the destination until [`OutputFile::commit`].
///
/// Dropping it without committing discards what was written (the temporary is removed), so an
/// error anywhere before the commit leaves the destination as it was.
///
/// ```
/// use std::io::Write;
/// use sins_core::io::OutputFile;
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("out.csv");
/// let mut out = OutputFile::create(&path).unwrap();
/// writeln!(out, "a,b").unwrap();
/// assert!(!path.exists());
/// out.commit().unwrap();
/// assert_eq!(std::fs::read_to_string(&path).unwrap(), "a,b\n");
/// ```
#[derive(Debug)]
pub struct OutputFile {
    /// The path as the user gave it, for messages.
    shown: PathBuf,
    /// `None` only once [`OutputFile::commit`] has taken it.
    sink: Option<Sink>,
}

#[derive(Debug)]
enum Sink {
    Stdout(std::io::Stdout),
    Direct(File),
    Replace {
        tmp: tempfile::NamedTempFile,
        destination: PathBuf,
    },
}

impl OutputFile {
    /// Opens an output for `path` (see the [module documentation](self) for what each kind of
    /// path does).
    ///
    /// # Errors
    /// [`CoreError::Io`] naming `path` when its directory does not exist or is not writable, a
    /// link chain loops, or the device cannot be opened.
    pub fn create(path: &Path) -> Result<Self, CoreError> {
        let shown = path.to_path_buf();
        let io_err = |source: std::io::Error| CoreError::Io {
            path: shown.clone(),
            source,
        };
        let sink = match Destination::of(path).map_err(io_err)? {
            Destination::Stdout => Sink::Stdout(std::io::stdout()),
            Destination::Direct(p) => Sink::Direct(
                OpenOptions::new()
                    .write(true)
                    .truncate(true)
                    .open(p)
                    .map_err(io_err)?,
            ),
            Destination::Replace { path, existing } => {
                let dir = match path.parent() {
                    Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
                    _ => PathBuf::from("."),
                };
                let tmp = new_temporary(&dir, existing.as_ref()).map_err(io_err)?;
                register(tmp.path());
                Sink::Replace {
                    tmp,
                    destination: path,
                }
            }
        };
        Ok(Self {
            shown,
            sink: Some(sink),
        })
    }

    /// Makes the output visible: for a regular file, syncs the temporary and renames it over
    /// the destination (then syncs the directory, so the rename survives a power cut).
    ///
    /// # Errors
    /// [`CoreError::Io`] naming the path when the data cannot be flushed, synced or renamed
    /// (a full disk shows up here); the destination is then left as it was.
    pub fn commit(mut self) -> Result<(), CoreError> {
        let io_err = |source: std::io::Error| CoreError::Io {
            path: self.shown.clone(),
            source,
        };
        let Some(sink) = self.sink.take() else {
            return Ok(());
        };
        match sink {
            Sink::Stdout(mut s) => match s.flush() {
                Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(io_err(e)),
                _ => Ok(()),
            },
            Sink::Direct(mut f) => f.flush().map_err(io_err),
            Sink::Replace { tmp, destination } => {
                let tmp_path = tmp.path().to_path_buf();
                let result = (|| {
                    tmp.as_file().sync_all()?;
                    tmp.persist(&destination).map_err(|e| e.error)?;
                    if let Some(dir) = destination.parent() {
                        sync_directory(dir);
                    }
                    Ok(())
                })();
                unregister(&tmp_path);
                result.map_err(io_err)
            }
        }
    }
}

impl Drop for OutputFile {
    fn drop(&mut self) {
        // An uncommitted temporary is removed by `NamedTempFile`'s own drop; only the registry
        // entry is ours to clear (a committed one was cleared in `commit`).
        if let Some(Sink::Replace { tmp, .. }) = &self.sink {
            unregister(tmp.path());
        }
    }
}

impl Write for OutputFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match &mut self.sink {
            Some(Sink::Stdout(s)) => write_ignoring_broken_pipe(s, buf),
            Some(Sink::Direct(f)) => f.write(buf),
            Some(Sink::Replace { tmp, .. }) => tmp.write(buf),
            None => Ok(buf.len()),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match &mut self.sink {
            Some(Sink::Stdout(s)) => match s.flush() {
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
                other => other,
            },
            Some(Sink::Direct(f)) => f.flush(),
            Some(Sink::Replace { tmp, .. }) => tmp.flush(),
            None => Ok(()),
        }
    }
}

/// A reader that went away (`sins … --out - | head`) ends the output quietly: the rest is
/// accepted and dropped, as a command-line tool should.
fn write_ignoring_broken_pipe(s: &mut std::io::Stdout, buf: &[u8]) -> std::io::Result<usize> {
    match s.write(buf) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(buf.len()),
        other => other,
    }
}

/// Writes `bytes` to `path` as [`OutputFile`] does: atomically for regular files, directly for
/// devices, FIFOs and `-`.
///
/// # Errors
/// As [`OutputFile::create`] and [`OutputFile::commit`]; on error the destination is untouched.
pub fn write_output(path: &Path, bytes: &[u8]) -> Result<(), CoreError> {
    write_outputs(&[(path, bytes)])
}

/// Writes several outputs of one command together: every one is written and synced to its
/// temporary first, and only then are they renamed into place, so a failure while writing any
/// of them (a full disk, a missing directory) leaves all destinations as they were.
///
/// # Errors
/// As [`write_output`], naming the path that failed.
pub fn write_outputs(outputs: &[(&Path, &[u8])]) -> Result<(), CoreError> {
    let staged = outputs
        .iter()
        .map(|&(path, bytes)| {
            let mut out = OutputFile::create(path)?;
            out.write_all(bytes).map_err(|source| CoreError::Io {
                path: path.to_path_buf(),
                source,
            })?;
            Ok(out)
        })
        .collect::<Result<Vec<_>, CoreError>>()?;
    staged.into_iter().try_for_each(OutputFile::commit)
}

/// Whether `path` names the process's standard output (`-`, `/dev/stdout`, `/dev/fd/1`,
/// `/proc/self/fd/1`), so a command can send its chatter to stderr instead and keep the data
/// clean.
pub fn is_stdout(path: &Path) -> bool {
    ["-", "/dev/stdout", "/dev/fd/1", "/proc/self/fd/1"]
        .iter()
        .any(|p| path.as_os_str() == *p)
}

/// What an output path leads to.
enum Destination {
    Stdout,
    Direct(PathBuf),
    Replace {
        path: PathBuf,
        existing: Option<std::fs::Metadata>,
    },
}

impl Destination {
    fn of(path: &Path) -> std::io::Result<Self> {
        if path.as_os_str() == "-" {
            return Ok(Self::Stdout);
        }
        if is_system_path(path) {
            return Ok(Self::Direct(path.to_path_buf()));
        }
        let resolved = resolve_links(path)?;
        if is_system_path(&resolved) {
            return Ok(Self::Direct(resolved));
        }
        match std::fs::metadata(&resolved) {
            Ok(meta) if meta.is_file() => Ok(Self::Replace {
                path: resolved,
                existing: Some(meta),
            }),
            Ok(meta) if meta.is_dir() => Err(std::io::Error::new(
                std::io::ErrorKind::IsADirectory,
                "is a directory; give a file name",
            )),
            Ok(_) => Ok(Self::Direct(resolved)),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Self::Replace {
                path: resolved,
                existing: None,
            }),
            Err(e) => Err(e),
        }
    }
}

/// Paths under `/dev` and `/proc` name devices and descriptors (`/dev/stdout` is a link into
/// `/proc/self/fd`, which may point at a regular file that the shell holds open): they are
/// written in place, never replaced.
fn is_system_path(path: &Path) -> bool {
    let mut parts = path.components();
    matches!(parts.next(), Some(Component::RootDir))
        && matches!(parts.next(), Some(Component::Normal(p)) if p == "dev" || p == "proc")
}

/// Follows `path` while it is a symbolic link, so the file it points to is the one replaced.
/// A dangling link resolves to the (missing) file it names, which is then created.
fn resolve_links(path: &Path) -> std::io::Result<PathBuf> {
    let mut current = path.to_path_buf();
    for _ in 0..MAX_LINK_HOPS {
        match std::fs::symlink_metadata(&current) {
            Ok(meta) if meta.file_type().is_symlink() => {
                let target = std::fs::read_link(&current)?;
                current = match current.parent() {
                    Some(dir) if target.is_relative() => dir.join(target),
                    _ => target,
                };
            }
            Ok(_) => return Ok(current),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(current),
            Err(e) => return Err(e),
        }
    }
    Err(std::io::Error::other(format!(
        "more than {MAX_LINK_HOPS} symbolic links in a row (a loop?)"
    )))
}

/// A temporary in `dir` with the permissions the final file must have: those of the file it
/// replaces (and its owner, when the process may set it), else `0666 & !umask` as for any new
/// file.
fn new_temporary(
    dir: &Path,
    existing: Option<&std::fs::Metadata>,
) -> std::io::Result<tempfile::NamedTempFile> {
    let mut builder = tempfile::Builder::new();
    builder.prefix(".sins-").suffix(".tmp");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let tmp = builder
        .tempfile_in(dir)
        .map_err(|e| cannot_create_in(dir, &e))?;
    if let Some(meta) = existing {
        // The umask applied at creation may have removed bits the old file had: set them
        // exactly. Keeping the owner needs privileges; without them the new file is ours.
        tmp.as_file().set_permissions(meta.permissions())?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            let _ = std::os::unix::fs::fchown(tmp.as_file(), Some(meta.uid()), Some(meta.gid()));
        }
    }
    Ok(tmp)
}

/// Why no file can be created in `dir`, as a user can act on it. The temporary's own error
/// names the hidden temporary (`… at path "/out/.sins-x1Y2.tmp"`), a file the user never asked
/// for, and says nothing of the directory.
fn cannot_create_in(dir: &Path, e: &std::io::Error) -> std::io::Error {
    let shown = dir.display();
    let why = match std::fs::metadata(dir) {
        Err(_) => format!("its directory {shown} does not exist; create it first"),
        Ok(meta) if !meta.is_dir() => format!("{shown} is not a directory"),
        Ok(_) if e.kind() == std::io::ErrorKind::PermissionDenied => {
            format!("no permission to create a file in the directory {shown}")
        }
        Ok(_) => format!(
            "cannot create a file in the directory {shown} ({})",
            e.kind()
        ),
    };
    std::io::Error::new(e.kind(), why)
}

/// Syncs a directory so that a rename in it is durable; best effort (not every file system
/// lets a directory be opened for syncing).
fn sync_directory(dir: &Path) {
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Refuses, before any work, an output that cannot be written where it is named: an existing
/// directory, or a file in a directory that does not exist and is not one of `made` (the
/// directories the command creates, e.g. a report directory). `-` and device paths are
/// exempt. (Writing checks again, since the tree may change meanwhile.)
///
/// # Errors
/// [`CoreError::InvalidParameter`] naming the option and saying what to give instead.
pub fn check_output_location(output: NamedPath<'_>, made: &[&Path]) -> crate::Result<()> {
    let path = output.path;
    if is_stdout(path) || is_system_path(path) {
        return Ok(());
    }
    let refuse = |why: String| Err(CoreError::invalid(output.option, path.display(), why));
    if path.is_dir() {
        return refuse("is a directory; give the path of a file to write".into());
    }
    let parent = resolve_links(path)
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf))
        .filter(|p| !p.as_os_str().is_empty());
    match parent {
        Some(dir) if !dir.is_dir() && !made.iter().any(|m| *m == dir) => refuse(format!(
            "is in {}, which is not an existing directory; create it first or give another path",
            dir.display()
        )),
        _ => Ok(()),
    }
}

/// A command-line path with the option that named it, for [`check_distinct_paths`].
#[derive(Debug, Clone, Copy)]
pub struct NamedPath<'a> {
    /// The option as the command line spells it, e.g. `--out`.
    pub option: &'static str,
    /// The path given.
    pub path: &'a Path,
}

impl<'a> NamedPath<'a> {
    /// Pairs an option with its path.
    pub fn new(option: &'static str, path: &'a Path) -> Self {
        Self { option, path }
    }
}

/// Refuses, before any work, outputs that are the same file as each other or as an input:
/// two outputs on one path would leave only the second, and an output on an input would
/// destroy the data. Paths are compared as the files they resolve to (links followed, `.` and
/// `..` removed); `-` and device paths (`/dev/null` twice is fine) are exempt.
///
/// # Errors
/// [`CoreError::InvalidParameter`] naming both options and the shared file.
pub fn check_distinct_paths(
    inputs: &[NamedPath<'_>],
    outputs: &[NamedPath<'_>],
) -> crate::Result<()> {
    let identity = |p: &Path| -> Option<FileIdentity> {
        if p.as_os_str() == "-" || is_system_path(p) {
            return None;
        }
        let resolved = resolve_links(p).ok()?;
        (!is_system_path(&resolved)).then(|| FileIdentity::of(&resolved))
    };
    // Two documents back to back on standard output are neither one's format.
    let mut to_stdout = outputs.iter().filter(|o| is_stdout(o.path));
    if let (Some(first), Some(second)) = (to_stdout.next(), to_stdout.next()) {
        return Err(CoreError::invalid(
            second.option,
            second.path.display(),
            format!(
                "writes to standard output, as {} {} does; give one of them a file",
                first.option,
                first.path.display()
            ),
        ));
    }
    let outs: Vec<_> = outputs.iter().map(|o| (o, identity(o.path))).collect();
    for (i, (out, id)) in outs.iter().enumerate() {
        let Some(id) = id else { continue };
        let clash = inputs
            .iter()
            .find(|input| identity(input.path).as_ref() == Some(id))
            .map(|input| (input, "the input"))
            .or_else(|| {
                outs[..i]
                    .iter()
                    .find(|(_, other)| other.as_ref() == Some(id))
                    .map(|(other, _)| (*other, "another output"))
            });
        if let Some((other, role)) = clash {
            return Err(CoreError::invalid(
                out.option,
                out.path.display(),
                format!(
                    "is the same file as {role} {} {}; give each output its own path, never an \
                     input's",
                    other.option,
                    other.path.display()
                ),
            ));
        }
    }
    Ok(())
}

/// What makes two paths the same file: the device and inode when it exists, else its
/// absolute, normalised path (a file that does not exist yet has no inode).
#[derive(Debug, PartialEq, Eq)]
enum FileIdentity {
    #[cfg(unix)]
    Inode(u64, u64),
    Path(PathBuf),
}

impl FileIdentity {
    fn of(path: &Path) -> Self {
        #[cfg(unix)]
        if let Ok(meta) = std::fs::metadata(path) {
            use std::os::unix::fs::MetadataExt;
            return Self::Inode(meta.dev(), meta.ino());
        }
        Self::Path(normalised_absolute(path))
    }
}

/// `path` made absolute against the current directory, with its existing parent canonicalised
/// and `.`/`..` resolved, so `out.json`, `./out.json` and `sub/../out.json` compare equal.
fn normalised_absolute(path: &Path) -> PathBuf {
    let name: Option<OsString> = path.file_name().map(ToOwned::to_owned);
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let base = parent
        .canonicalize()
        .unwrap_or_else(|_| std::env::current_dir().unwrap_or_default().join(parent));
    match name {
        Some(n) => base.join(n),
        None => base,
    }
}

#[cfg(test)]
mod tests;
