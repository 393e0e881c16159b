//! The report as text: two tables over distance (rows) and camera (columns), then per camera a
//! line saying where the claim holds and where it fails, and per failing distance a line saying
//! where and which gate makes it fail, with the closed form behind the gate (a marker of side
//! `s` at distance `d` head-on spans `s·f/d` pixels).

use std::fmt;

use super::cell::Cell;
use super::report::{CameraColumn, VisibilityReport};
use crate::camera::Camera;
use crate::detectability::Gate;

impl fmt::Display for VisibilityReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = &self.params;
        let r = &p.rule;
        writeln!(
            f,
            "visibility of the camera target: {} directions within 90° of its axis ({}° grid) × \
             {} distances × {} camera(s), the camera looking at the target's centre",
            self.directions,
            p.step_deg,
            p.distances_mm.len(),
            self.cameras.len()
        )?;
        writeln!(
            f,
            "detected = OpenCV's ArUco gates: perimeter ≥ {} × the image's larger side, corners \
             ≥ {} px from the border, ≥ {} px per cell along the shortest side (bits read from \
             the marker warped to {} px per cell); and ours: viewing angle ≤ {}°, not hidden by \
             the body",
            r.min_perimeter_rate,
            r.min_distance_to_border_px,
            r.min_cell_px,
            r.perspective_remove_pixel_per_cell,
            r.max_view_angle_deg
        )?;
        writeln!(
            f,
            "claim: markers on ≥ 2 distinct non-parallel planes (normals > {}° apart) from every \
             direction\n",
            p.plane_tol_deg
        )?;
        let columns: Vec<String> = self.cameras.iter().map(|c| label(&c.camera)).collect();
        writeln!(
            f,
            "fewest distinct planes over the directions (✗: the claim fails in n of the {} grid \
             directions, which are denser near the axis)",
            self.directions
        )?;
        table(f, &p.distances_mm, &columns, &self.cameras, |c| {
            let planes = match c.min_distinct_planes {
                1 => "1 plane".to_owned(),
                n => format!("{n} planes"),
            };
            if c.claim_holds {
                format!("{planes} ✓")
            } else {
                format!("{planes} ✗ ({} of {})", c.failing_directions, c.directions)
            }
        })?;
        writeln!(f, "\nfewest markers detected over the directions")?;
        table(f, &p.distances_mm, &columns, &self.cameras, |c| {
            c.min_visible_markers.to_string()
        })?;
        writeln!(f)?;
        for column in &self.cameras {
            verdict(f, self, column)?;
        }
        writeln!(f, "where the claim holds:")?;
        for (i, d) in p.distances_mm.iter().enumerate() {
            let holding: Vec<&str> = self
                .cameras
                .iter()
                .zip(&columns)
                .filter(|(c, _)| c.cells.get(i).is_some_and(|cell| cell.claim_holds))
                .map(|(_, l)| l.as_str())
                .collect();
            let which = if holding.is_empty() {
                "no camera".to_owned()
            } else {
                holding.join(", ")
            };
            writeln!(f, "  {d} mm: {which}")?;
        }
        if let Some(summary) = &self.measured {
            super::measured_text::measured(f, self, summary)?;
        }
        Ok(())
    }
}

/// A camera's column heading.
pub(super) fn label(camera: &Camera) -> String {
    if camera.fx() == camera.fy() {
        format!("fx {}", camera.fx())
    } else {
        format!("fx {} fy {}", camera.fx(), camera.fy())
    }
}

/// A table with one row per distance and one column per camera; `cell` renders a cell.
pub(super) fn table(
    f: &mut fmt::Formatter<'_>,
    distances_mm: &[f64],
    columns: &[String],
    cameras: &[CameraColumn],
    cell: impl Fn(&Cell) -> String,
) -> fmt::Result {
    let rows: Vec<(String, Vec<String>)> = distances_mm
        .iter()
        .enumerate()
        .map(|(i, d)| {
            let cells = cameras
                .iter()
                .map(|c| c.cells.get(i).map(&cell).unwrap_or_default())
                .collect();
            (format!("{d} mm"), cells)
        })
        .collect();
    let width = |s: &String| s.chars().count();
    let first = rows.iter().map(|(d, _)| width(d)).max().unwrap_or(0);
    let widths: Vec<usize> = columns
        .iter()
        .enumerate()
        .map(|(j, c)| {
            rows.iter()
                .map(|(_, cells)| cells.get(j).map_or(0, width))
                .fold(width(c), usize::max)
        })
        .collect();
    let line = |f: &mut fmt::Formatter<'_>, head: &str, cells: &[String]| {
        let mut text = format!("  {head:>first$}");
        for (c, w) in cells.iter().zip(&widths) {
            text.push_str(&format!("  {c:<w$}"));
        }
        writeln!(f, "{}", text.trim_end())
    };
    line(f, "", columns)?;
    for (d, cells) in &rows {
        line(f, d, cells)?;
    }
    Ok(())
}

/// One camera: a line saying where the claim holds and fails, then one line per failing
/// distance saying where and why.
fn verdict(
    f: &mut fmt::Formatter<'_>,
    report: &VisibilityReport,
    column: &CameraColumn,
) -> fmt::Result {
    let (holds, fails): (Vec<&Cell>, Vec<&Cell>) = column.cells.iter().partition(|c| c.claim_holds);
    let at = |cells: &[&Cell]| {
        let d: Vec<String> = cells.iter().map(|c| c.distance_mm.to_string()).collect();
        format!("{} mm", d.join(", "))
    };
    let name = label(&column.camera);
    match (holds.is_empty(), fails.is_empty()) {
        (_, true) => {
            let planes = column.cells.iter().map(|c| c.min_distinct_planes).min();
            return writeln!(
                f,
                "{name}: holds at {} (at least {} planes from every direction)",
                at(&holds),
                planes.unwrap_or(0)
            );
        }
        (true, false) => writeln!(f, "{name}: fails at every distance swept")?,
        (false, false) => writeln!(
            f,
            "{name}: holds at {}; fails at {}",
            at(&holds),
            at(&fails)
        )?,
    }
    for cell in fails {
        writeln!(
            f,
            "  {} mm: {}: {}",
            cell.distance_mm,
            where_it_fails(cell),
            why_it_fails(cell, &column.camera, report)
        )?;
    }
    Ok(())
}

/// Where a cell fails: every direction, the few failing ones, or their range of angles from the
/// axis and the worst of them.
fn where_it_fails(cell: &Cell) -> String {
    let (n, all) = (cell.failing_directions, cell.directions);
    if cell.max_visible_markers == 0 {
        return "nothing is detected from any direction".to_owned();
    }
    if n == all {
        return format!(
            "fails in every direction (at most {} markers)",
            cell.max_visible_markers
        );
    }
    let failing: Vec<String> = cell
        .worst
        .iter()
        .filter(|v| !v.holds())
        .map(|v| format!("θ {}° φ {}°", v.at.angle_from_axis_deg, v.at.azimuth_deg))
        .collect();
    // A share of the hemisphere, because the grid is denser near the axis than on the rim.
    let percent = 100.0 * cell.failing_fraction;
    let share = if percent < 0.05 {
        "under 0.1 % of the hemisphere".to_owned()
    } else {
        format!("{percent:.1} % of the hemisphere")
    };
    if n <= failing.len() {
        return format!(
            "fails in {n} of {all} directions, {share} ({})",
            failing.join(", ")
        );
    }
    let range = match cell.failing_angle_range_deg {
        Some((lo, hi)) if lo < hi => format!("θ {lo}°–{hi}°"),
        Some((t, _)) => format!("θ {t}°"),
        None => String::new(),
    };
    let worst = cell.worst.first().map_or(String::new(), |v| {
        let seen = match (v.visible_markers, v.distinct_planes) {
            (0, _) => "nothing seen".to_owned(),
            (m, 1) => format!("{m} markers on 1 plane"),
            (m, p) => format!("{m} markers on {p} planes"),
        };
        format!(
            "; worst θ {}° φ {}°: {seen}",
            v.at.angle_from_axis_deg, v.at.azimuth_deg
        )
    });
    format!("fails in {n} of {all} directions, {share} ({range}{worst})")
}

/// Why a cell fails: the gate that missed the most markers there, with its closed form.
fn why_it_fails(cell: &Cell, camera: &Camera, report: &VisibilityReport) -> String {
    let rule = &report.params.rule;
    let s = report.marker_side_mm;
    let f = camera.fx().min(camera.fy());
    let d = cell.distance_mm;
    let larger = camera.width().max(camera.height());
    // A marker of side s facing the camera at distance d spans s·f/d pixels a side; seen at an
    // angle, its side along the tilt shrinks by the angle's cosine.
    let head_on = s * f / d;
    let spans = format!("a {s} mm marker head-on spans {s}·{f}/{d} = {head_on:.1} px");
    match cell.main_failing_gate() {
        Some(Gate::Perimeter) => {
            let perimeter = rule.min_perimeter_rate * f64::from(larger);
            if head_on < perimeter / 4.0 {
                format!(
                    "too small for the perimeter gate: {spans} a side, under {} × {larger} / 4 = \
                     {:.1} px",
                    rule.min_perimeter_rate,
                    perimeter / 4.0
                )
            } else {
                format!(
                    "too small for the perimeter gate when seen obliquely: it needs {} × \
                     {larger} = {perimeter:.1} px of perimeter; {spans} a side",
                    rule.min_perimeter_rate
                )
            }
        }
        Some(Gate::CellSize) => {
            let cells = rule.cells_across;
            let per_cell = head_on / f64::from(cells);
            if per_cell < rule.min_cell_px {
                format!(
                    "cells too small to read: {spans}, {per_cell:.2} px per cell, under {} px",
                    rule.min_cell_px
                )
            } else {
                let facets = report.facet_tilt_deg.map_or(String::new(), |t| {
                    let along = s * t.to_radians().cos() * f / d;
                    // Tenths of a degree: 60°, not the 59.99999999999999° of an acos.
                    let t = (t * 10.0).round() / 10.0;
                    format!(
                        ", a {t}° facet seen along its face's normal {s}·cos {t}°·{f}/{d} = \
                         {along:.1} px along its tilt"
                    )
                });
                format!(
                    "cells too small to read on the markers seen obliquely: the cell-size gate \
                     needs {} px per cell, {} px along the shortest side; {spans}{facets}",
                    rule.min_cell_px,
                    rule.min_cell_px * f64::from(cells)
                )
            }
        }
        Some(Gate::Border) => format!(
            "markers come within {} px of the border: the target does not fit in the {}×{} \
             image at {d} mm",
            rule.min_distance_to_border_px,
            camera.width(),
            camera.height()
        ),
        Some(Gate::CornerDistance) => format!(
            "markers seen nearly edge-on have corners closer than {} × their perimeter",
            rule.min_corner_distance_rate
        ),
        Some(Gate::BehindCamera) => "markers lie behind the camera".to_owned(),
        Some(Gate::ViewAngle | Gate::Hidden) | None => format!(
            "no second plane faces the camera within {}° and in its line of sight",
            rule.max_view_angle_deg
        ),
    }
}

#[cfg(test)]
mod tests {
    use crate::camera::Camera;
    use crate::target::Target;
    use crate::visibility::{VisibilityParams, analyse};

    #[test]
    fn the_text_is_a_table_then_a_verdict_per_camera() {
        let cams: Vec<Camera> = [440.0, 1500.0]
            .iter()
            .map(|&f| Camera::ideal(f, 640, 480).unwrap())
            .collect();
        let params = VisibilityParams {
            step_deg: 10.0,
            distances_mm: vec![1000.0, 3000.0],
            ..VisibilityParams::default()
        };
        let text = analyse(&Target::paper(), &cams, &params)
            .unwrap()
            .to_string();
        let lines: Vec<&str> = text.lines().collect();
        let table = lines
            .iter()
            .position(|l| l.starts_with("fewest distinct planes"))
            .unwrap();
        // Columns are separated by two spaces or more; cells hold single spaces.
        let row = |r: &str| -> Vec<String> {
            r.split("  ")
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(str::to_owned)
                .collect()
        };
        assert_eq!(row(lines[table + 1]), ["fx 440", "fx 1500"]);
        let n = 1 + 9 * 36;
        let near = row(lines[table + 2]);
        assert_eq!(near[0], "1000 mm");
        assert!(near[1].ends_with(" planes ✓"), "{near:?}");
        assert_eq!(near[2], "5 planes ✓");
        assert_eq!(
            row(lines[table + 3]),
            [
                "3000 mm".to_owned(),
                format!("0 planes ✗ ({n} of {n})"),
                "5 planes ✓".to_owned()
            ]
        );
        assert!(lines.contains(&"fx 440: holds at 1000 mm; fails at 3000 mm"));
        assert!(lines.contains(
            &"  3000 mm: nothing is detected from any direction: too small for the perimeter \
              gate: a 30 mm marker head-on spans 30·440/3000 = 4.4 px a side, under 0.03 × 640 \
              / 4 = 4.8 px"
        ));
        assert!(
            lines.contains(
                &"fx 1500: holds at 1000, 3000 mm (at least 5 planes from every direction)"
            )
        );
        assert_eq!(lines.last(), Some(&"  3000 mm: fx 1500"));
    }
}
