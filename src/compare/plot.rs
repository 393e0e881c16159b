//! The comparison as a Pareto plot: validation MAE against nonzero coefficients, one panel per
//! target, one point per variant, the Pareto front (no variant both sparser and more accurate)
//! joined by a line and the uncorrected estimate's error as a dashed level.

use plotters::coord::Shift;
use plotters::prelude::*;
use sins_solvers::select::pareto_front;

use super::Comparison;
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

impl Drawing for Pareto<'_> {
    fn draw<B: DrawingBackend>(&self, root: DrawingArea<B, Shift>) -> Result<(), FigureError> {
        let c = self.0;
        root.fill(&WHITE).map_err(fail)?;
        let caption = format!(
            "Validation MAE against nonzero terms ({} training rows, {} validation rows)",
            c.n_train, c.n_validation
        );
        let root = root.titled(&caption, (FONT, 24)).map_err(fail)?;
        let cols = c.targets.len().min(3);
        let rows = c.targets.len().div_ceil(cols);
        let areas = root.split_evenly((rows, cols));
        for (t, (area, target)) in areas.iter().zip(&c.targets).enumerate() {
            self.panel(area, t, target)?;
        }
        root.present().map_err(fail)
    }
}

impl Pareto<'_> {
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
        let grey = RGBColor(120, 120, 120);
        chart
            .draw_series(DashedLineSeries::new(
                [(-0.5, uncorrected), (x_max, uncorrected)],
                6,
                4,
                grey.stroke_width(1),
            ))
            .map_err(fail)?;
        chart
            .draw_series([Text::new(
                "uncorrected",
                (0.0, uncorrected),
                (FONT, 12).into_font().color(&grey),
            )])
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
        for (i, (v, &(x, y))) in c.variants.iter().zip(&points).enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            let font = (FONT, 12).into_font().color(&color);
            chart
                .draw_series([EmptyElement::at((x, y))
                    + Circle::new((0, 0), 5, color.filled())
                    + Text::new(v.name.clone(), (7, -14), font)])
                .map_err(fail)?;
        }
        Ok(())
    }
}
