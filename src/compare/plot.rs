//! The comparison as a Pareto plot: validation MAE against nonzero coefficients, one panel per
//! target, one point per variant, the Pareto front (no variant both sparser and more accurate)
//! joined by a line and the uncorrected estimate's error as a dashed level; each point named
//! beside it where there is room ([`super::labels`]), every one in the legend under the panels.

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use sins_solvers::select::pareto_front;

use super::Comparison;
use super::labels::{Rect, place_labels};
use crate::report::figures::{Drawing, FONT, Figure, FigureError, fail, render, span};

/// Point colours, one per variant in order (cycled beyond ten): the Tableau 10 palette.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Draws the Pareto plot of `comparison` as SVG and PNG.
///
/// # Errors
/// [`FigureError`] when there is nothing to draw or a backend fails.
pub fn pareto_figure(comparison: &Comparison) -> Result<Figure, FigureError> {
    if comparison.variants.is_empty() || comparison.targets.is_empty() {
        return Err(FigureError::new("no variants to draw"));
    }
    render(&Pareto(comparison))
}

struct Pareto<'a>(&'a Comparison);

/// Pixels of a point's marker radius.
const RADIUS: i32 = 5;

/// The legend's font size, row height and the gap after each entry, in pixels.
const LEGEND_FONT: f64 = 14.0;
const LEGEND_ROW: i32 = 24;
const LEGEND_GAP: i32 = 28;

/// Pixels of a legend entry's key (a dot or a dash) and the space before its name.
const KEY: i32 = 26;

impl Drawing for Pareto<'_> {
    fn draw<B: DrawingBackend>(&self, root: DrawingArea<B, Shift>) -> Result<(), FigureError> {
        let c = self.0;
        root.fill(&WHITE).map_err(fail)?;
        let caption = format!(
            "Validation MAE against nonzero terms ({} training rows, {} validation rows)",
            c.n_train, c.n_validation
        );
        let root = root.titled(&caption, (FONT, 24)).map_err(fail)?;
        let legend = self.legend(&root)?;
        let height = i32::try_from(root.dim_in_pixel().1).unwrap_or(i32::MAX);
        let (panels, strip) = root.split_vertically(height - legend.height());
        let cols = c.targets.len().min(3);
        let rows = c.targets.len().div_ceil(cols);
        let areas = panels.split_evenly((rows, cols));
        for (t, (area, target)) in areas.iter().zip(&c.targets).enumerate() {
            self.panel(area, t, target)?;
        }
        legend.draw(&strip)?;
        root.present().map_err(fail)
    }
}

/// One entry of the legend: what its key is and the name beside it.
enum Key {
    Point(RGBColor),
    Dashed(RGBColor),
}

/// The legend under the panels: every variant's colour and name (a point's name may not fit
/// beside it in a crowded panel), and the uncorrected estimate's dashed level; in rows that
/// wrap at the figure's width.
struct Legend {
    /// Each entry, with its top-left position in the legend's strip.
    entries: Vec<(Key, String, (i32, i32))>,
    rows: i32,
}

/// The dashed level's grey.
const GREY: RGBColor = RGBColor(120, 120, 120);

impl Legend {
    fn height(&self) -> i32 {
        self.rows * LEGEND_ROW + 8
    }

    fn draw<B: DrawingBackend>(&self, strip: &DrawingArea<B, Shift>) -> Result<(), FigureError> {
        let font = (FONT, LEGEND_FONT)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Left, VPos::Center));
        for (key, name, (x, y)) in &self.entries {
            let (x, y) = (*x, *y + LEGEND_ROW / 2);
            match key {
                Key::Point(color) => strip
                    .draw(&Circle::new((x + KEY / 2 - 4, y), RADIUS, color.filled()))
                    .map_err(fail)?,
                Key::Dashed(color) => strip
                    .draw(&DashedPathElement::new(
                        [(x, y), (x + KEY - 6, y)],
                        6,
                        4,
                        color.stroke_width(1),
                    ))
                    .map_err(fail)?,
            }
            strip
                .draw(&Text::new(name.clone(), (x + KEY, y), font.clone()))
                .map_err(fail)?;
        }
        Ok(())
    }
}

impl Pareto<'_> {
    /// The legend's entries laid out in rows as wide as `root`.
    fn legend<B: DrawingBackend>(
        &self,
        root: &DrawingArea<B, Shift>,
    ) -> Result<Legend, FigureError> {
        let font = TextStyle::from((FONT, LEGEND_FONT).into_font());
        let width = i32::try_from(root.dim_in_pixel().0).unwrap_or(i32::MAX);
        let keys = self
            .0
            .variants
            .iter()
            .enumerate()
            .map(|(i, v)| (Key::Point(PALETTE[i % PALETTE.len()]), v.name.clone()))
            .chain([(Key::Dashed(GREY), "uncorrected estimate".to_owned())]);
        let (mut x, mut row) = (LEGEND_GAP, 0);
        let mut entries = Vec::new();
        for (key, name) in keys {
            let text = root.estimate_text_size(&name, &font).map_err(fail)?.0;
            let w = KEY + i32::try_from(text).unwrap_or(width) + LEGEND_GAP;
            if x + w > width && x > LEGEND_GAP {
                (x, row) = (LEGEND_GAP, row + 1);
            }
            entries.push((key, name, (x, row * LEGEND_ROW)));
            x += w;
        }
        Ok(Legend {
            entries,
            rows: row + 1,
        })
    }

    fn panel<B: DrawingBackend>(
        &self,
        area: &DrawingArea<B, Shift>,
        t: usize,
        target: &str,
    ) -> Result<(), FigureError> {
        let c = self.0;
        let points: Vec<(f64, f64)> = c
            .variants
            .iter()
            .map(|v| (v.nonzeros[t] as f64, v.corrected.mae[t]))
            .collect();
        let uncorrected = c.uncorrected.mae[t];
        let (lo, hi) = span(points.iter().map(|p| p.1).chain([uncorrected]));
        let pad = (hi - lo) * 0.08;
        let x_max = points.iter().map(|p| p.0).fold(1.0, f64::max) * 1.1 + 1.0;
        let mut chart = ChartBuilder::on(area)
            .caption(target, (FONT, 18))
            .margin(10)
            .x_label_area_size(34)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.5..x_max, (lo - pad)..(hi + pad))
            .map_err(fail)?;
        chart
            .configure_mesh()
            .x_desc("nonzero terms")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_desc("validation MAE")
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 14))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(fail)?;
        chart
            .draw_series(DashedLineSeries::new(
                [(-0.5, uncorrected), (x_max, uncorrected)],
                6,
                4,
                GREY.stroke_width(1),
            ))
            .map_err(fail)?;
        let (nonzeros, errors): (Vec<f64>, Vec<f64>) = points.iter().copied().unzip();
        let mut front: Vec<(f64, f64)> = pareto_front(&nonzeros, &errors)
            .into_iter()
            .map(|i| points[i])
            .collect();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(front, BLACK.mix(0.4).stroke_width(1)))
            .map_err(fail)?;
        let colors = |i: usize| PALETTE[i % PALETTE.len()];
        chart
            .draw_series(
                points
                    .iter()
                    .enumerate()
                    .map(|(i, &p)| Circle::new(p, RADIUS, colors(i).filled())),
            )
            .map_err(fail)?;
        // Names last, over the points and lines, where they cover no other name or point.
        let font = TextStyle::from((FONT, 12).into_font());
        let pixels: Vec<(i32, i32)> = points.iter().map(|p| chart.backend_coord(p)).collect();
        let sizes = c
            .variants
            .iter()
            .map(|v| area.estimate_text_size(&v.name, &font))
            .collect::<Result<Vec<_>, _>>()
            .map_err(fail)?;
        let (xs, ys) = chart.plotting_area().get_pixel_range();
        let inside = Rect {
            x0: xs.start,
            y0: ys.start,
            x1: xs.end,
            y1: ys.end,
        };
        let offsets = place_labels(&pixels, &sizes, RADIUS, inside);
        for (i, (v, offset)) in c.variants.iter().zip(offsets).enumerate() {
            let Some(offset) = offset else { continue };
            chart
                .draw_series([EmptyElement::at(points[i])
                    + Text::new(v.name.clone(), offset, font.color(&colors(i)))])
                .map_err(fail)?;
        }
        Ok(())
    }
}
