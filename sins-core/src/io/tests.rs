use super::*;

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn writes_and_replaces_leaving_no_temporary() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("a.txt");
    write_output(&p, b"one").unwrap();
    write_output(&p, b"two").unwrap();
    assert_eq!(std::fs::read(&p).unwrap(), b"two");
    assert_eq!(entries(dir.path()), ["a.txt"]);
}

#[test]
fn uncommitted_output_leaves_the_destination_alone() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("a.txt");
    write_output(&p, b"old").unwrap();
    let mut out = OutputFile::create(&p).unwrap();
    out.write_all(b"new, half").unwrap();
    let in_dir = |pending: &[PathBuf]| pending.iter().any(|t| t.starts_with(dir.path()));
    assert!(in_dir(&PENDING.lock().unwrap()));
    drop(out);
    assert_eq!(std::fs::read(&p).unwrap(), b"old");
    assert_eq!(entries(dir.path()), ["a.txt"]);
    assert!(!in_dir(&PENDING.lock().unwrap()));
}

#[test]
fn missing_directory_is_an_error_naming_the_path() {
    let err = write_output(Path::new("/nonexistent-dir-sins/x.json"), b"x").unwrap_err();
    let text = err.to_string();
    assert!(text.contains("/nonexistent-dir-sins/x.json"), "{text}");
    // It says what to fix, and not the hidden temporary's name.
    assert!(
        text.contains("its directory /nonexistent-dir-sins does not exist")
            && !text.contains(".tmp"),
        "{text}"
    );
    let dir = tempfile::tempdir().unwrap();
    let err = write_output(dir.path(), b"x").unwrap_err().to_string();
    assert!(err.contains("directory"), "{err}");
    let file = dir.path().join("a.json");
    std::fs::write(&file, "{}").unwrap();
    let err = write_output(&file.join("b.json"), b"x")
        .unwrap_err()
        .to_string();
    assert!(err.to_lowercase().contains("not a directory"), "{err}");
}

#[test]
fn devices_are_written_in_place() {
    write_output(Path::new("/dev/null"), b"discarded").unwrap();
    assert!(!std::fs::metadata("/dev/null").unwrap().is_file());
}

#[cfg(unix)]
#[test]
fn links_are_followed_and_kept() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("real.json");
    let link = dir.path().join("link.json");
    std::fs::write(&target, b"old").unwrap();
    std::os::unix::fs::symlink("real.json", &link).unwrap();
    write_output(&link, b"new").unwrap();
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(std::fs::read(&target).unwrap(), b"new");
    // A dangling link creates the file it names.
    let dangling = dir.path().join("dangling.json");
    std::os::unix::fs::symlink("made.json", &dangling).unwrap();
    write_output(&dangling, b"x").unwrap();
    assert_eq!(std::fs::read(dir.path().join("made.json")).unwrap(), b"x");
}

#[cfg(unix)]
#[test]
fn fifos_are_written_in_place() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe");
    let status = std::process::Command::new("mkfifo").arg(&fifo).status();
    if !status.is_ok_and(|s| s.success()) {
        return; // no mkfifo on this machine
    }
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(fifo).unwrap())
    };
    write_output(&fifo, b"through the pipe").unwrap();
    assert_eq!(reader.join().unwrap(), b"through the pipe");
    assert!(!std::fs::metadata(&fifo).unwrap().is_file());
}

#[cfg(unix)]
#[test]
fn permissions_are_kept_or_follow_the_umask() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("shared.csv");
    std::fs::write(&p, b"old").unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o664)).unwrap();
    write_output(&p, b"new").unwrap();
    let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o664);
    // A new file gets what `File::create` would give it under the same umask.
    let reference = dir.path().join("reference");
    File::create(&reference).unwrap();
    let fresh = dir.path().join("fresh.csv");
    write_output(&fresh, b"x").unwrap();
    let mode_of = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode_of(&fresh), mode_of(&reference));
}

#[test]
fn clashing_paths_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data.csv");
    std::fs::write(&data, b"a\n1\n").unwrap();
    let model = dir.path().join("m.json");
    let same_model = dir.path().join("sub/../m.json");
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    let input = [NamedPath::new("--data", &data)];
    let err = check_distinct_paths(&input, &[NamedPath::new("--out", &data)])
        .unwrap_err()
        .to_string();
    assert!(err.contains("--out") && err.contains("--data"), "{err}");
    let err = check_distinct_paths(
        &input,
        &[
            NamedPath::new("--out", &model),
            NamedPath::new("--json", &same_model),
        ],
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("--json") && err.contains("--out"), "{err}");
    check_distinct_paths(
        &input,
        &[
            NamedPath::new("--out", &model),
            NamedPath::new("--json", Path::new("/dev/null")),
            NamedPath::new("--plot", Path::new("/dev/null")),
        ],
    )
    .unwrap();
    // One output on standard output at most, however it is spelt.
    let err = check_distinct_paths(
        &input,
        &[
            NamedPath::new("--out", Path::new("-")),
            NamedPath::new("--json", Path::new("/dev/stdout")),
        ],
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("--json") && err.contains("--out -") && err.contains("standard output"),
        "{err}"
    );
    check_distinct_paths(&input, &[NamedPath::new("--out", Path::new("-"))]).unwrap();
}
