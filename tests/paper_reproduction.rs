//! The main job's claim, checked on the full default run: on the paper scenario (63 551
//! samples, seed 1), SINS in the paper's configuration improves the LM estimate on every axis
//! at every training split — an outcome of the simulated physics, not planted in the data.

use sins::prelude::*;

#[test]
fn sins_improves_every_axis_at_every_split_on_the_paper_scenario() {
    let data = sins::experiment::paper_dataset(sins::experiment::PAPER_SAMPLES, 1).unwrap();
    assert_eq!(data.n_rows(), sins::experiment::PAPER_SAMPLES);
    let report = evaluate_splits(
        &data,
        &[0.3, 0.5, 0.7],
        &Polynomial::default(),
        &Stlsq::new(0.001).unwrap(),
    )
    .unwrap();
    for split in &report.splits {
        for (t, name) in report.targets.iter().enumerate() {
            let (lm, sins) = (split.baseline.mae[t], split.corrected.mae[t]);
            assert!(
                sins < lm,
                "{name} at {}: LM {lm}, LM + SINS {sins}",
                split.train_fraction
            );
        }
        // Z is LM's worst position axis, as in the paper.
        let mae = &split.baseline.mae;
        assert!(mae[2] > mae[0] && mae[2] > mae[1], "{mae:?}");
    }
}
