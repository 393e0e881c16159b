//! The paper scenario's camera errors land near the paper's Table 1 (LM, validation on 70 %:
//! MAE 9.84 / 7.30 / 16.44 mm and 0.93 / 1.02 / 1.15°), on every tenth synchronised sample.

use pose_vision::experiment::{Scenario, simulate};

#[test]
fn paper_scenario_errors_are_near_table_1() {
    let s = simulate(&Scenario::paper(), 6355, 1).unwrap();
    let missing: usize = s.missing_counts().values().sum();
    assert!(missing * 10 < s.frames.len(), "{:?}", s.missing_counts());
    let e = s.validation_errors(0.3).unwrap();
    println!("MAE {:.2?}\nstd {:.2?}", e.mae, e.std);
    let bands = [
        (7.0, 13.0),
        (5.0, 10.0),
        (12.0, 21.0),
        (0.6, 1.3),
        (0.6, 1.4),
        (0.7, 1.5),
    ];
    for (k, (lo, hi)) in bands.iter().enumerate() {
        assert!((*lo..*hi).contains(&e.mae[k]), "axis {k}: MAE {}", e.mae[k]);
    }
    // Z, the camera's depth, is the worst position axis; the spread of |e| is close to its
    // mean on the position axes, as in the paper.
    assert!(e.mae[2] > e.mae[0] && e.mae[2] > e.mae[1]);
    for k in 0..3 {
        let ratio = e.std[k] / e.mae[k];
        assert!((0.5..1.5).contains(&ratio), "axis {k}: std/MAE {ratio}");
    }
}
