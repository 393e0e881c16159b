//! Helpers shared by the integration tests that run the `sins` binary.

#![allow(dead_code)] // each test file uses its own subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the `sins` binary built for these tests.
pub fn sins(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sins"))
        .args(args)
        .output()
        .expect("the sins binary runs")
}

/// A path as a command-line argument.
pub fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// The process's standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts a run succeeded, showing its standard error if not.
pub fn ok(o: &Output) {
    assert!(o.status.success(), "{}", stderr(o));
}

/// Reads a JSON file the binary wrote.
pub fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).expect("output exists")).expect("valid JSON")
}

/// Asserts that a run failed cleanly: exit status 1 (an error) or 2 (command-line syntax) —
/// never a panic (101) or an abort —, every `needle` in its standard error, no file at `out`
/// and no temporary (`.sins-*.tmp`) beside it.
pub fn fails(args: &[&str], out: &Path, needles: &[&str]) -> Output {
    let o = sins(args);
    let err = stderr(&o);
    let code = o.status.code();
    assert!(
        matches!(code, Some(1 | 2)),
        "expected exit 1 or 2 for {args:?}, got {code:?}: {err}"
    );
    assert!(!err.contains("panicked"), "panic for {args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "stderr for {args:?} lacks {n:?}: {err}");
    }
    assert!(!out.exists(), "{args:?} left an output file");
    assert_no_temporaries(out.parent().unwrap_or(Path::new(".")));
    o
}

/// As [`fails`], and the exit status is exactly `status`.
pub fn fails_with(status: i32, args: &[&str], out: &Path, needles: &[&str]) -> Output {
    let o = fails(args, out, needles);
    assert_eq!(o.status.code(), Some(status), "{args:?}: {}", stderr(&o));
    o
}

/// Asserts that `dir` holds no hidden temporary of an output writer.
pub fn assert_no_temporaries(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        assert!(
            !(name.starts_with(".sins-") && name.ends_with(".tmp")),
            "temporary {name} left in {}",
            dir.display()
        );
    }
}

/// Width, height and pixels of an 8-bit grayscale PNG.
pub fn read_gray_png(path: &std::path::Path) -> (u32, u32, Vec<u8>) {
    let file = std::fs::File::open(path).expect("the PNG exists");
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .expect("a PNG");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("one frame");
    assert_eq!(
        (info.color_type, info.bit_depth),
        (png::ColorType::Grayscale, png::BitDepth::Eight)
    );
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// The process's standard output as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The camera-estimate and tracker columns of the seeded data set.
pub const INPUTS: &str = "x_tx,x_ty,x_tz,x_roll,x_pitch,x_yaw";
/// See [`INPUTS`].
pub const TARGETS: &str = "y_tx,y_ty,y_tz,y_roll,y_pitch,y_yaw";

/// A temporary directory for one test's files.
pub struct Fixture {
    dir: tempfile::TempDir,
}

impl Fixture {
    /// A new, empty directory (removed when the fixture is dropped).
    pub fn new() -> Self {
        Self {
            dir: tempfile::tempdir().expect("temp dir"),
        }
    }

    /// A path in the directory.
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// Writes `text` to `name` in the directory.
    pub fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.path(name);
        std::fs::write(&p, text).expect("write fixture");
        p
    }

    /// `rows` samples of the simulated paper experiment as CSV (`poses.csv`).
    pub fn poses(&self, rows: usize) -> PathBuf {
        let d = sins::experiment::paper_dataset(rows, 3).expect("simulated data");
        self.write("poses.csv", &d.to_csv_string().expect("csv"))
    }
}

/// `sins COMMAND` on the data set's columns of `data`, then `extra`.
pub fn on_columns<'a>(command: &'a str, data: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec![
        command,
        "--data",
        data,
        "--inputs",
        INPUTS,
        "--targets",
        TARGETS,
    ];
    args.extend_from_slice(extra);
    args
}

/// `sins fit` of the data set's columns on `data`, writing `out`.
pub fn fit_args<'a>(data: &'a str, out: &'a str) -> Vec<&'a str> {
    on_columns("fit", data, &["--out", out])
}
