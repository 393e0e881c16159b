//! The measured part of the text report: the rule's counts and the detector's side by side in
//! two tables, then where they disagree.

use std::fmt;

use super::cell::Cell;
use super::measured::{Agreement, MeasuredCell, MeasuredSummary};
use super::report::VisibilityReport;
use super::text::{label, table};

/// The measured tables and the disagreement summary, after the rule's report.
pub(super) fn measured(
    f: &mut fmt::Formatter<'_>,
    report: &VisibilityReport,
    summary: &MeasuredSummary,
) -> fmt::Result {
    let p = &report.params;
    let columns: Vec<String> = report.cameras.iter().map(|c| label(&c.camera)).collect();
    writeln!(
        f,
        "\nmeasured: every view rendered (clean image, {s} × {s} rays a pixel) and run through \
         our ArUco detector (OpenCV's defaults); counted: the target's markers it finds and the \
         distinct planes among them",
        s = summary.supersampling
    )?;
    writeln!(
        f,
        "\nfewest distinct planes over the directions, rule / detected (✓: ≥ 2 from every \
         direction)"
    )?;
    table(f, &p.distances_mm, &columns, &report.cameras, |c| {
        with_measured(c, |m| {
            format!(
                "{} {} / {} {}",
                c.min_distinct_planes,
                mark(c.claim_holds),
                m.min_distinct_planes,
                mark(m.claim_holds)
            )
        })
    })?;
    writeln!(
        f,
        "\nmarkers per view, mean over the directions, rule / detected"
    )?;
    table(f, &p.distances_mm, &columns, &report.cameras, |c| {
        with_measured(c, |m| {
            format!(
                "{:.1} / {:.1}",
                m.mean_rule_markers, m.mean_detected_markers
            )
        })
    })?;
    let a = &summary.agreement;
    writeln!(
        f,
        "\nrule against detector over the {} views: {}",
        a.views,
        agreement(a)
    )?;
    writeln!(
        f,
        "the claim's verdict (✓/✗) is the same in {} of {} cells; detected, the claim {}",
        summary.cells_agreeing,
        summary.cells,
        if summary.claim_holds {
            "holds everywhere"
        } else {
            "does not hold"
        }
    )?;
    writeln!(f, "where they disagree:")?;
    let mut any = false;
    for (column, name) in report.cameras.iter().zip(&columns) {
        for cell in &column.cells {
            let Some(m) = &cell.measured else { continue };
            let Some(first) = m.disagreements.first() else {
                continue;
            };
            any = true;
            writeln!(
                f,
                "  {name} at {} mm: {}; first at θ {}° φ {}°: rule {} markers on {} planes, \
                 detected {} on {}",
                cell.distance_mm,
                agreement(&m.agreement),
                first.at.angle_from_axis_deg,
                first.at.azimuth_deg,
                first.rule_markers,
                first.rule_planes,
                first.detected_markers,
                first.distinct_planes
            )?;
        }
    }
    if !any {
        writeln!(f, "  nowhere: the same verdict in every view")?;
    }
    Ok(())
}

/// A cell's measured text, or nothing for a cell that was not measured.
fn with_measured(cell: &Cell, text: impl Fn(&MeasuredCell) -> String) -> String {
    cell.measured.as_ref().map(text).unwrap_or_default()
}

fn mark(holds: bool) -> &'static str {
    if holds { "✓" } else { "✗" }
}

/// The agreement counts as a sentence.
fn agreement(a: &Agreement) -> String {
    let mut text = format!(
        "same verdict on ≥ 2 planes in {} of {}, the rule's ≥ 2 planes not detected in {}, ≥ 2 \
         planes detected where the rule has fewer in {}; fewer markers detected than the rule \
         counts in {}, more in {}",
        a.agree, a.views, a.rule_only, a.measured_only, a.fewer_markers, a.more_markers
    );
    if a.foreign_detections > 0 {
        text.push_str(&format!(
            "; {} detections of ids not on the target",
            a.foreign_detections
        ));
    }
    text
}
