//! `sins target --visibility --measured`: the views rendered and detected beside the rule's
//! counts, the JSON extended (the rule's fields as without --measured), bad values refused.

mod common;
use common::{Fixture, fails_with, ok, read_json, s, sins, stdout};

/// A small sweep where the markers are large: fx = 1500 at 1 m, a 90° grid (5 directions).
const SMALL: [&str; 8] = [
    "target",
    "--visibility",
    "--focal-lengths",
    "1500",
    "--distances",
    "1000",
    "--step-deg",
    "90",
];

#[test]
fn measured_json_adds_fields_and_keeps_the_rules() {
    let f = Fixture::new();
    let (plain, measured) = (f.path("plain.json"), f.path("measured.json"));
    let mut args = SMALL.to_vec();
    args.extend(["--json", s(&plain)]);
    ok(&sins(&args));
    let mut args = SMALL.to_vec();
    args.extend(["--measured", "--json", s(&measured)]);
    let o = sins(&args);
    ok(&o);
    let text = stdout(&o);
    assert!(text.contains("rule / detected"), "{text}");
    assert!(
        text.contains("rule against detector over the 5 views"),
        "{text}"
    );
    let (mut p, mut m) = (read_json(&plain), read_json(&measured));
    let summary = m["measured"].take();
    assert_eq!(summary["supersampling"], 2);
    assert_eq!(summary["cells"], 1);
    assert_eq!(summary["agreement"]["views"], 5);
    let cell = m["cameras"][0]["cells"][0]["measured"].take();
    for field in [
        "min_detected_markers",
        "max_detected_markers",
        "mean_detected_markers",
        "mean_rule_markers",
        "min_distinct_planes",
        "failing_directions",
        "failing_fraction",
    ] {
        assert!(cell[field].is_number(), "{field}");
    }
    assert!(cell["claim_holds"].is_boolean());
    assert!(cell["disagreements"].is_array());
    // Without the measured fields the report is the rule's, field for field.
    let obj = m["cameras"][0]["cells"][0].as_object_mut().unwrap();
    obj.remove("measured");
    m.as_object_mut().unwrap().remove("measured");
    assert!(p.get("measured").is_none());
    assert!(p["cameras"][0]["cells"][0].get("measured").is_none());
    assert_eq!(m, std::mem::take(&mut p));
}

#[test]
fn measured_needs_visibility_and_a_valid_supersampling() {
    let f = Fixture::new();
    let json = f.path("out.json");
    fails_with(
        2,
        &["target", "--measured", "--export", s(&json)],
        &json,
        &["--visibility"],
    );
    let mut args = SMALL.to_vec();
    args.extend(["--measured", "--supersampling", "0", "--json", s(&json)]);
    fails_with(1, &args, &json, &["--supersampling"]);
}
