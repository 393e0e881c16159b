//! `--library SPEC` on the command line: a spec builds the library the model file records, a
//! bad spec is refused at its character, and `--degree` is its shorthand.

mod common;
use common::{Fixture, fails, fit_args, read_json, s, sins, stderr};

use sins::core::{CustomRegistry, SparseModel};

#[test]
fn fit_with_a_library_spec_records_its_config() {
    let f = Fixture::new();
    let data = f.poses(2000);
    let out = f.path("model.json");
    let mut args = fit_args(s(&data), s(&out));
    args.extend(["--library", "poly:2+trig:1@x_roll,x_pitch,x_yaw"]);
    let o = sins(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let json = read_json(&out);
    let terms = json["terms"].as_array().unwrap();
    assert_eq!(terms.len(), 34);
    assert_eq!(terms[28], "sin(x_roll)");
    assert_eq!(json["library_config"]["kind"], "sum");
    assert_eq!(json["library_config"]["parts"][1]["kind"], "restricted");
    // The stored config rebuilds the model's library.
    let m = SparseModel::load(&out).unwrap();
    let config = sins::library::LibraryConfig::from_value(m.library_config().unwrap()).unwrap();
    let lib = config.build(&CustomRegistry::new()).unwrap();
    assert_eq!(lib.terms(6).unwrap(), m.terms());
    // --degree 2 and --library poly:2 make the same model.
    let a = f.path("a.json");
    let b = f.path("b.json");
    let mut args = fit_args(s(&data), s(&a));
    args.extend(["--degree", "3"]);
    assert!(sins(&args).status.success());
    let mut args = fit_args(s(&data), s(&b));
    args.extend(["--library", "poly:3"]);
    assert!(sins(&args).status.success());
    assert_eq!(read_json(&a)["coefficients"], read_json(&b)["coefficients"]);
}

#[test]
fn bad_specs_are_refused_at_their_character() {
    let f = Fixture::new();
    let data = f.poses(200);
    let out = f.path("model.json");
    let mut args = fit_args(s(&data), s(&out));
    args.extend(["--library", "poly:2+tirg:1"]);
    fails(
        &args,
        &out,
        &[
            "--library",
            "unknown library \"tirg\"",
            "column 8",
            "\n         ^",
        ],
    );
    let mut args = fit_args(s(&data), s(&out));
    args.extend(["--library", "poly:6*poly:6"]);
    fails(&args, &out, &["more than the limit of 100000"]);
    let mut args = fit_args(s(&data), s(&out));
    args.extend(["--library", "poly:2", "--degree", "3"]);
    let o = sins(&args);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--degree"), "{}", stderr(&o));
    for cmd in ["cv", "path", "select"] {
        let o = sins(&[cmd, "--help"]);
        assert!(
            String::from_utf8_lossy(&o.stdout).contains("--library"),
            "{cmd}"
        );
    }
}
