//! What a signal handler relies on: `remove_pending_temporaries` removes every temporary still
//! being written. Its own test binary, because the registry is global to the process.

use std::io::Write;

use sins_core::io::{OutputFile, remove_pending_temporaries};

#[test]
fn pending_temporaries_are_removed_and_the_destination_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let kept = dir.path().join("kept.csv");
    std::fs::write(&kept, b"old").unwrap();
    let mut a = OutputFile::create(&kept).unwrap();
    let mut b = OutputFile::create(&dir.path().join("new.csv")).unwrap();
    a.write_all(b"partial").unwrap();
    b.write_all(b"partial").unwrap();
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 3);
    remove_pending_temporaries();
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["kept.csv"]);
    // Dropping the outputs afterwards finds their temporaries gone and does not fail.
    drop((a, b));
    assert_eq!(std::fs::read(&kept).unwrap(), b"old");
}
