//! Where outputs go: devices and FIFOs written in place, links followed, permissions kept,
//! coinciding paths refused, nothing left behind by an interrupted run.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{
    Fixture, assert_no_temporaries, fails_with, fit_args, ok, on_columns, s, sins, stderr, stdout,
};

/// `sins predict` with a model fitted on `rows` rows, writing to `out`.
fn predict_to(f: &Fixture, out: &str) -> std::process::Output {
    let data = f.poses(200);
    let model = f.path("model.json");
    if !model.exists() {
        ok(&sins(&fit_args(s(&data), s(&model))));
    }
    sins(&[
        "predict",
        "--model",
        s(&model),
        "--data",
        s(&data),
        "--out",
        out,
    ])
}

#[test]
fn devices_are_written_in_place_and_full_ones_fail() {
    let f = Fixture::new();
    ok(&predict_to(&f, "/dev/null"));
    assert!(!std::fs::metadata("/dev/null").unwrap().is_file());
    assert_no_temporaries(Path::new("/dev"));

    let full = predict_to(&f, "/dev/full");
    assert_eq!(full.status.code(), Some(1), "{}", stderr(&full));
    assert!(stderr(&full).contains("/dev/full"), "{}", stderr(&full));
    assert!(!std::fs::metadata("/dev/full").unwrap().is_file());

    // /dev/stdout and `-` reach the process's standard output; the summary then goes to stderr.
    for out in ["/dev/stdout", "-"] {
        let o = predict_to(&f, out);
        ok(&o);
        let text = stdout(&o);
        assert!(
            text.starts_with("y_tx,y_ty,y_tz,y_roll,y_pitch,y_yaw\n"),
            "{text}"
        );
        assert_eq!(text.lines().count(), 201);
    }
    assert!(stderr(&predict_to(&f, "-")).contains("200 rows corrected"));
}

#[test]
fn a_fifo_is_written_in_place() {
    let f = Fixture::new();
    let fifo = f.path("pipe.csv");
    if !Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success())
    {
        return; // no mkfifo here
    }
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).unwrap())
    };
    ok(&predict_to(&f, s(&fifo)));
    let text = reader.join().unwrap();
    assert_eq!(text.lines().count(), 201);
    assert!(!std::fs::metadata(&fifo).unwrap().is_file());
}

#[cfg(unix)]
#[test]
fn links_are_followed_and_modes_kept() {
    use std::os::unix::fs::PermissionsExt;
    let f = Fixture::new();
    let real = f.write("real.csv", "old\n");
    std::fs::set_permissions(&real, std::fs::Permissions::from_mode(0o664)).unwrap();
    let link = f.path("link.csv");
    std::os::unix::fs::symlink("real.csv", &link).unwrap();
    ok(&predict_to(&f, s(&link)));
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    let text = std::fs::read_to_string(&real).unwrap();
    assert!(text.starts_with("y_tx,"), "{text}");
    let mode = std::fs::metadata(&real).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o664);
    // A new file gets what any new file gets under this umask, not 0600.
    let fresh = f.path("fresh.csv");
    ok(&predict_to(&f, s(&fresh)));
    let reference = f.path("reference");
    std::fs::File::create(&reference).unwrap();
    let mode_of = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode_of(&fresh), mode_of(&reference));
    assert_no_temporaries(&f.path(""));
}

#[test]
fn outputs_on_inputs_or_on_each_other_are_refused_before_any_work() {
    let f = Fixture::new();
    let data = f.poses(200);
    let before = std::fs::read(&data).unwrap();
    // fit --out on the data would destroy it.
    let o = sins(&fit_args(s(&data), s(&data)));
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--out") && stderr(&o).contains("--data"));
    assert_eq!(std::fs::read(&data).unwrap(), before);
    // Also through another spelling of the same path, and through a link.
    let other_spelling = f.path("sub/../poses.csv");
    std::fs::create_dir(f.path("sub")).unwrap();
    let o = sins(&fit_args(s(&data), s(&other_spelling)));
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    #[cfg(unix)]
    {
        let link = f.path("alias.csv");
        std::os::unix::fs::symlink(&data, &link).unwrap();
        let o = sins(&fit_args(s(&data), s(&link)));
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    }
    assert_eq!(std::fs::read(&data).unwrap(), before);

    // Two outputs on one path.
    let both = f.path("x.json");
    fails_with(
        1,
        &on_columns("select", s(&data), &["--out", s(&both), "--json", s(&both)]),
        &both,
        &["--json", "--out", "same file"],
    );
    // predict onto its model.
    let model = f.path("model.json");
    ok(&sins(&fit_args(s(&data), s(&model))));
    let model_before = std::fs::read(&model).unwrap();
    let o = sins(&[
        "predict",
        "--model",
        s(&model),
        "--data",
        s(&data),
        "--out",
        s(&model),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--model"), "{}", stderr(&o));
    assert_eq!(std::fs::read(&model).unwrap(), model_before);
    // Two device outputs are fine.
    ok(&sins(&on_columns(
        "select",
        s(&data),
        &["--out", "/dev/null", "--json", "/dev/null"],
    )));
}

/// Two outputs of one command are written together: the first waits in its temporary while
/// the second — a FIFO nobody reads — blocks. A SIGTERM then must remove the temporary and
/// leave no model behind.
#[cfg(unix)]
#[test]
fn an_interrupted_run_leaves_no_temporary() {
    let f = Fixture::new();
    let fifo = f.path("blocked.csv");
    if !Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .is_ok_and(|s| s.success())
    {
        return;
    }
    let json = f.path("cv.json");
    let child = Command::new(env!("CARGO_BIN_EXE_sins"))
        .args([
            "reproduce",
            "--rows",
            "300",
            "--json",
            s(&json),
            "--write-data",
            s(&fifo),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the first output's temporary exists (the second then blocks on the FIFO).
    let temporary = || {
        std::fs::read_dir(f.path(""))
            .unwrap()
            .flatten()
            .any(|e| e.file_name().to_string_lossy().starts_with(".sins-"))
    };
    let start = Instant::now();
    while !temporary() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no temporary appeared"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let status = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    assert!(stderr(&out).contains("interrupted"));
    assert_no_temporaries(&f.path(""));
    assert!(!json.exists());
}

/// Every JSON output given as `-` is the whole of stdout, one document the next program can
/// parse: the summaries and tables go to stderr then. Two outputs on `-` are refused.
#[test]
fn json_on_stdout_is_the_whole_of_stdout() {
    let f = Fixture::new();
    let data = f.poses(1500);
    let pnp = f.write(
        "pnp.json",
        r#"{"camera": {"fx": 800, "fy": 800, "cx": 319.5, "cy": 239.5, "width": 640,
                       "height": 480, "distortion": [0, 0, 0, 0, 0]},
            "object_points": [[0, 0, 0], [50, 0, 0], [50, 50, 0], [0, 50, 0]],
            "cases": [{"image_points": [[320, 240], [360, 240], [360, 280], [320, 280]]}]}"#,
    );
    let png = f.path("frame.png");
    let mut commands: Vec<Vec<&str>> = vec![
        on_columns("cv", s(&data), &["--json", "-"]),
        on_columns("path", s(&data), &["--json", "-"]),
        on_columns("compare", s(&data), &["--json", "-"]),
        vec!["pnp", "--input", s(&pnp), "--out", "-"],
        vec!["target", "--export", "-"],
        vec!["target", "--visibility", "--json", "-"],
    ];
    let render = [
        "render",
        "--pose",
        "0,0,1000,180,0,0",
        "--out",
        s(&png),
        "--corners",
        "-",
    ];
    commands.push(render.to_vec());
    for args in &commands {
        let o = sins(args);
        ok(&o);
        let text = stdout(&o);
        let parsed: Result<serde_json::Value, _> = serde_json::from_str(&text);
        assert!(
            parsed.is_ok(),
            "{args:?}: stdout is not one JSON document:\n{text}"
        );
        assert!(!stderr(&o).is_empty(), "{args:?}: the summary went nowhere");
    }
    let camera = f.write(
        "camera.json",
        r#"{"fx": 800, "fy": 800, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480,
            "distortion": [0, 0, 0, 0, 0]}"#,
    );
    let o = sins(&["pose", s(&png), "--camera", s(&camera), "--json", "-"]);
    ok(&o);
    assert!(serde_json::from_str::<serde_json::Value>(&stdout(&o)).is_ok());
    let model = f.path("m.json");
    let both = on_columns("select", s(&data), &["--out", "-", "--json", "-"]);
    fails_with(1, &both, &model, &["standard output", "--out -"]);
    let both = [
        "render",
        "--pose",
        "0,0,1000,180,0,0",
        "--out",
        "-",
        "--corners",
        "-",
    ];
    fails_with(1, &both, &model, &["--corners", "standard output"]);
}

/// An output that cannot be written where it is named — a directory, a file in a directory
/// that does not exist (and that the command does not make), a plot directory that is a file
/// or the JSON's own path — is refused before any work, and nothing is made.
#[test]
fn outputs_that_cannot_be_written_are_refused_before_any_work() {
    let f = Fixture::new();
    let data = f.poses(300);
    let missing = f.path("missing/model.json");
    fails_with(
        1,
        &fit_args(s(&data), s(&missing)),
        &missing,
        &["--out", "missing", "not an existing directory"],
    );
    let dir = f.path("plots");
    std::fs::create_dir(&dir).unwrap();
    let o = sins(&fit_args(s(&data), s(&dir)));
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("is a directory"), "{}", stderr(&o));
    let json = f.path("c.json");
    for (plot, needle) in [
        (s(&data), "is not a directory"),
        (s(&json), "is the path of --json too"),
    ] {
        let args = on_columns("compare", s(&data), &["--json", s(&json), "--plot", plot]);
        fails_with(1, &args, &json, &["--plot", needle]);
    }
    assert!(!json.exists() && !f.path("missing").exists());
    // A plot directory in directories that do not exist yet is made, as a report's is.
    let rows = f.poses(1500);
    let nested = f.path("new/plots");
    ok(&sins(&on_columns(
        "compare",
        s(&rows),
        &["--plot", s(&nested)],
    )));
    assert!(nested.join("pareto.svg").is_file());
}
