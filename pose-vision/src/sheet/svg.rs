//! The SVG text of a face's sheet, at true scale: `width`/`height` in mm and a `viewBox` in
//! mm, so one user unit is one millimetre.
//!
//! Elements a program can find again: the face outline `rect class="face"`, each marker's
//! black square `polygon class="marker-square" data-id`, its 16 inner cells
//! `polygon class="cell" data-id data-row data-col` (white `#ffffff` for a 1 bit), its id
//! `text class="marker-id"`, fold lines `line class="fold"` (dashed), the face label
//! `text class="face-label"` and the scale bar `g class="scale-bar"`.

use std::fmt::Write;

use nalgebra::Vector2;

use super::layout::{FaceLayout, SheetMarker, face_layouts};
use crate::aruco::Dictionary;
use crate::error::{Result, VisionError};
use crate::target::Target;

/// White margin around the face on the sheet, mm: room for the label and the scale bar.
pub const MARGIN_MM: f64 = 25.0;

/// Height of the marker ids' text, mm.
const ID_TEXT_MM: f64 = 3.5;

/// One face's sheet.
#[derive(Debug, Clone, PartialEq)]
pub struct FaceSheet {
    /// A file name for it: `face-K-pos-z.svg` (`K` the face's place in id order).
    pub file_name: String,
    /// The SVG document.
    pub svg: String,
}

/// A sheet per face of `target` that carries markers, the markers' cells from `dictionary`.
///
/// ```
/// use pose_vision::{DICT_4X4_100, Target, sheet::face_sheets};
/// let sheets = face_sheets(&Target::paper(), &DICT_4X4_100).unwrap();
/// assert_eq!(sheets.len(), 5);
/// assert_eq!(sheets[0].file_name, "face-0-pos-z.svg");
/// assert!(sheets[0].svg.contains(r#"width="300mm""#)); // 250 mm face + 2 × 25 mm
/// ```
///
/// # Errors
/// [`VisionError::InvalidInput`] when a marker's id is not in `dictionary`.
pub fn face_sheets(target: &Target, dictionary: &Dictionary) -> Result<Vec<FaceSheet>> {
    face_layouts(target)
        .iter()
        .enumerate()
        .map(|(k, layout)| {
            let label = layout.face.label();
            let sign = if label.starts_with('-') { "neg" } else { "pos" };
            Ok(FaceSheet {
                file_name: format!("face-{k}-{sign}-{}.svg", &label[1..]),
                svg: face_svg(layout, dictionary)?,
            })
        })
        .collect()
}

/// A length or coordinate in mm, to 4 decimals without trailing zeros.
fn mm(v: f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// `points` of a polygon, shifted by the margin.
fn points(corners: &[Vector2<f64>]) -> String {
    corners
        .iter()
        .map(|c| format!("{},{}", mm(c.x + MARGIN_MM), mm(c.y + MARGIN_MM)))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The ids of a face as text: `0–7` when consecutive, else listed.
fn id_list(markers: &[SheetMarker]) -> String {
    let ids: Vec<u32> = markers.iter().map(|m| m.id).collect();
    match (ids.first(), ids.last()) {
        (Some(a), Some(b)) if (b - a) as usize + 1 == ids.len() && ids.len() > 1 => {
            format!("{a}–{b}")
        }
        _ => ids
            .iter()
            .map(u32::to_string)
            .collect::<Vec<_>>()
            .join(", "),
    }
}

fn face_svg(layout: &FaceLayout, dictionary: &Dictionary) -> Result<String> {
    let side_mm = layout
        .markers
        .first()
        .map_or(0.0, |m| (m.corners[1] - m.corners[0]).norm());
    let [fw, fh] = layout.size_mm;
    let (w, h) = (fw + 2.0 * MARGIN_MM, fh + 2.0 * MARGIN_MM);
    let mut s = String::new();
    // Writing to a String cannot fail.
    let _ = writeln!(s, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{}mm" height="{}mm" viewBox="0 0 {} {}" font-family="sans-serif">"#,
        mm(w),
        mm(h),
        mm(w),
        mm(h)
    );
    let ids = id_list(&layout.markers);
    let label = layout.face.label();
    let _ = writeln!(
        s,
        "<title>Camera target, face {label}, ids {ids} ({}, true scale)</title>",
        dictionary.name()
    );
    let _ = writeln!(
        s,
        r##"<rect class="sheet" x="0" y="0" width="{}" height="{}" fill="#ffffff"/>"##,
        mm(w),
        mm(h)
    );
    let _ = writeln!(
        s,
        r#"<text class="face-label" x="{m}" y="{}" font-size="6">Face {label} · ids {ids} · {} · markers {} mm</text>"#,
        mm(MARGIN_MM - 11.0),
        dictionary.name(),
        mm(side_mm),
        m = mm(MARGIN_MM)
    );
    let _ = writeln!(
        s,
        r#"<text class="note" x="{}" y="{}" font-size="3">Seen from outside the face. Print at 100 % (no fit to page): the scale bar must measure its length. Dashed: fold lines; those markers stand on facets, shown unfolded.</text>"#,
        mm(MARGIN_MM),
        mm(MARGIN_MM - 4.0)
    );
    let _ = writeln!(
        s,
        r##"<rect class="face" x="{m}" y="{m}" width="{}" height="{}" fill="none" stroke="#808080" stroke-width="0.3"/>"##,
        mm(fw),
        mm(fh),
        m = mm(MARGIN_MM)
    );
    for marker in &layout.markers {
        write_marker(&mut s, marker, dictionary)?;
    }
    write_scale_bar(&mut s, fw, fh);
    let _ = writeln!(s, "</svg>");
    Ok(s)
}

/// A marker: black square, 16 cells, id, fold line.
fn write_marker(s: &mut String, m: &SheetMarker, dictionary: &Dictionary) -> Result<()> {
    let bits = dictionary.bits(m.id).ok_or_else(|| {
        VisionError::InvalidInput(format!(
            "marker id {} is not in {} (ids 0 to {})",
            m.id,
            dictionary.name(),
            dictionary.len().saturating_sub(1)
        ))
    })?;
    let id = m.id;
    let _ = writeln!(
        s,
        r#"<g class="marker" id="marker-{id}" shape-rendering="crispEdges">"#
    );
    let _ = writeln!(
        s,
        r##"<polygon class="marker-square" data-id="{id}" fill="#000000" points="{}"/>"##,
        points(&m.corners)
    );
    // 4 data cells inside a 1-cell border: 6 cells across.
    let n = 6.0;
    for row in 0..4 {
        for col in 0..4 {
            let (a0, b0) = ((col + 1) as f64 / n, (row + 1) as f64 / n);
            let (a1, b1) = ((col + 2) as f64 / n, (row + 2) as f64 / n);
            let quad = [m.at(a0, b0), m.at(a1, b0), m.at(a1, b1), m.at(a0, b1)];
            let fill = if bits.get(row, col) {
                "#ffffff"
            } else {
                "#000000"
            };
            let _ = writeln!(
                s,
                r#"<polygon class="cell" data-id="{id}" data-row="{row}" data-col="{col}" fill="{fill}" points="{}"/>"#,
                points(&quad)
            );
        }
    }
    let _ = writeln!(s, "</g>");
    // The id below the marker's lowest point on the sheet, a cell clear of it.
    let cell = (m.corners[1] - m.corners[0]).norm() / n;
    let low = m.corners.iter().map(|c| c.y).fold(f64::MIN, f64::max);
    let centre = m.at(0.5, 0.5);
    let _ = writeln!(
        s,
        r#"<text class="marker-id" data-id="{id}" x="{}" y="{}" font-size="{}" text-anchor="middle">{id}</text>"#,
        mm(centre.x + MARGIN_MM),
        mm(low + cell + ID_TEXT_MM + MARGIN_MM),
        mm(ID_TEXT_MM)
    );
    if let Some([a, b]) = m.fold {
        // Drawn a cell beyond the marker at each end, so it shows beside the black border.
        let along = (b - a) / (b - a).norm() * cell;
        let (p, q) = (a - along, b + along);
        let _ = writeln!(
            s,
            r##"<line class="fold" data-id="{id}" x1="{}" y1="{}" x2="{}" y2="{}" stroke="#000000" stroke-width="0.25" stroke-dasharray="2 1.5"/>"##,
            mm(p.x + MARGIN_MM),
            mm(p.y + MARGIN_MM),
            mm(q.x + MARGIN_MM),
            mm(q.y + MARGIN_MM)
        );
    }
    Ok(())
}

/// A scale bar below the face: alternating 10 mm blocks, as long as fits (100, 50, 20 or
/// 10 mm), labelled with its length.
fn write_scale_bar(s: &mut String, fw: f64, fh: f64) {
    let length = [100.0, 50.0, 20.0, 10.0]
        .into_iter()
        .find(|&l| l <= fw)
        .unwrap_or(10.0);
    let (x0, y0) = (MARGIN_MM, MARGIN_MM + fh + 8.0);
    let _ = writeln!(
        s,
        r#"<g class="scale-bar" data-length-mm="{}">"#,
        mm(length)
    );
    let blocks = (length / 10.0).round() as usize;
    for k in 0..blocks {
        let fill = if k % 2 == 0 { "#000000" } else { "#ffffff" };
        let _ = writeln!(
            s,
            r##"<rect x="{}" y="{}" width="10" height="2" fill="{fill}" stroke="#000000" stroke-width="0.15"/>"##,
            mm(x0 + 10.0 * k as f64),
            mm(y0)
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" font-size="3">{} mm</text>"#,
        mm(x0 + length + 2.0),
        mm(y0 + 2.0),
        mm(length)
    );
    let _ = writeln!(s, "</g>");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aruco::{Bits4x4, DICT_4X4_100};
    use approx::assert_relative_eq;
    use std::collections::BTreeMap;

    /// The start tags of `name` elements in `svg`, each as its attributes.
    fn elements(svg: &str, name: &str) -> Vec<BTreeMap<String, String>> {
        svg.split('<')
            .filter(|t| t.starts_with(&format!("{name} ")))
            .map(|t| {
                let mut attrs = BTreeMap::new();
                let mut rest = t[name.len()..].trim_start();
                while let Some(eq) = rest.find("=\"") {
                    let key = rest[..eq].trim().to_owned();
                    let after = &rest[eq + 2..];
                    let end = after.find('"').expect("closed attribute");
                    attrs.insert(key, after[..end].to_owned());
                    rest = &after[end + 1..];
                }
                attrs
            })
            .collect()
    }

    fn num(attrs: &BTreeMap<String, String>, key: &str) -> f64 {
        attrs[key].parse().unwrap()
    }

    fn polygon(attrs: &BTreeMap<String, String>) -> Vec<Vector2<f64>> {
        attrs["points"]
            .split(' ')
            .map(|p| {
                let (x, y) = p.split_once(',').unwrap();
                Vector2::new(x.parse().unwrap(), y.parse().unwrap())
            })
            .collect()
    }

    #[test]
    fn sheets_are_true_scale_and_cells_match_the_target() {
        let target = Target::paper();
        let sheets = face_sheets(&target, &DICT_4X4_100).unwrap();
        let layouts = face_layouts(&target);
        let mut seen: BTreeMap<u32, usize> = BTreeMap::new();
        for (sheet, layout) in sheets.iter().zip(&layouts) {
            let svg = &sheet.svg;
            let root = &elements(svg, "svg")[0];
            let [fw, fh] = layout.size_mm;
            let (w, h) = (fw + 2.0 * MARGIN_MM, fh + 2.0 * MARGIN_MM);
            assert_eq!(root["width"], format!("{}mm", mm(w)));
            assert_eq!(root["height"], format!("{}mm", mm(h)));
            assert_eq!(root["viewBox"], format!("0 0 {} {}", mm(w), mm(h)));
            let face = &elements(svg, "rect")
                .into_iter()
                .find(|r| r.get("class").is_some_and(|c| c == "face"))
                .unwrap();
            let origin = Vector2::new(num(face, "x"), num(face, "y"));
            assert_relative_eq!(num(face, "width"), fw);
            assert_relative_eq!(num(face, "height"), fh);
            let label = elements(svg, "text")
                .into_iter()
                .position(|t| t.get("class").is_some_and(|c| c == "face-label"));
            assert!(label.is_some());
            assert!(svg.contains(&format!("Face {} ·", layout.face.label())));
            assert!(elements(svg, "g").iter().any(|g| g["class"] == "scale-bar"));
            let cells: Vec<_> = elements(svg, "polygon")
                .into_iter()
                .filter(|p| p["class"] == "cell")
                .collect();
            for sm in &layout.markers {
                let m = target.marker(sm.id).unwrap();
                *seen.entry(sm.id).or_default() += 1;
                let cell = m.side_mm / 6.0;
                let mine: Vec<_> = cells
                    .iter()
                    .filter(|c| c["data-id"] == sm.id.to_string())
                    .collect();
                assert_eq!(mine.len(), 16, "marker {}", sm.id);
                let bits = Bits4x4::from_fn(|r, c| {
                    let p = mine
                        .iter()
                        .find(|p| p["data-row"] == r.to_string() && p["data-col"] == c.to_string())
                        .unwrap();
                    let quad = polygon(p);
                    assert_eq!(quad.len(), 4);
                    for k in 0..4 {
                        assert_relative_eq!(
                            (quad[(k + 1) % 4] - quad[k]).norm(),
                            cell,
                            epsilon = 1e-3
                        );
                    }
                    // The cell's first corner is where the target's geometry puts it: a fraction
                    // (c + 1) / 6 across and (r + 1) / 6 down the marker, on its face's sheet.
                    let expect = sm.at((c + 1) as f64 / 6.0, (r + 1) as f64 / 6.0) + origin;
                    assert_relative_eq!(quad[0], expect, epsilon = 1e-3);
                    p["fill"] == "#ffffff"
                });
                assert_eq!(bits, DICT_4X4_100.bits(sm.id).unwrap(), "marker {}", sm.id);
                let ids = elements(svg, "text")
                    .into_iter()
                    .filter(|t| t.get("class").is_some_and(|c| c == "marker-id"))
                    .filter(|t| t["data-id"] == sm.id.to_string())
                    .count();
                assert_eq!(ids, 1);
                let folds = elements(svg, "line")
                    .into_iter()
                    .filter(|l| l["class"] == "fold" && l["data-id"] == sm.id.to_string())
                    .count();
                assert_eq!(folds, usize::from(m.tilted));
            }
        }
        // Every id of the target on exactly one sheet.
        let ids: Vec<u32> = target.markers().iter().map(|m| m.id).collect();
        assert_eq!(seen.keys().copied().collect::<Vec<_>>(), ids);
        assert!(seen.values().all(|&n| n == 1));
    }

    #[test]
    fn planar_cells_are_at_the_target_corners() {
        // Independent of the layout: the top face's first marker, TL at (−50, 50) in (x, y),
        // is on the sheet at (125 − 50, 117 − 50) plus the margin, and its first inner cell one
        // cell (5 mm) further in.
        let target = Target::paper();
        let sheet = &face_sheets(&target, &DICT_4X4_100).unwrap()[0];
        let m = target.marker(0).unwrap();
        let [tl, ..] = m.corners;
        let half = target.half_extents();
        let cell = m.side_mm / 6.0;
        let x = tl.x + half.x + MARGIN_MM + cell;
        let y = half.y - tl.y + MARGIN_MM + cell;
        let first = elements(&sheet.svg, "polygon")
            .into_iter()
            .find(|p| p["class"] == "cell" && p["data-id"] == "0")
            .unwrap();
        assert_relative_eq!(polygon(&first)[0], Vector2::new(x, y), epsilon = 1e-9);
        assert_relative_eq!(x, 125.0 - 50.0 + 25.0 + 5.0);
    }

    #[test]
    fn numbers_are_short() {
        assert_eq!(mm(1.0), "1");
        assert_eq!(mm(2.5), "2.5");
        assert_eq!(mm(-0.00001), "0");
        assert_eq!(mm(1.23456), "1.2346");
    }

    #[test]
    fn unknown_ids_are_refused() {
        let tiny = DICT_4X4_100.first(20);
        let err = face_sheets(&Target::paper(), &tiny)
            .unwrap_err()
            .to_string();
        assert!(err.contains("not in"), "{err}");
    }
}
