//! Figures 4 and 5 of the paper, drawn with plotters: stacked panels of one quantity against
//! time, truth in blue, the camera's LM estimate in grey and LM + SINS in red, as the paper
//! colours them. Each figure is rendered twice from the same drawing code: SVG (vector, for
//! papers) and PNG (for a quick look).

use plotters::coord::Shift;
use plotters::prelude::*;

/// Pixel size of a figure.
const SIZE: (u32, u32) = (1400, 1000);

/// The font every figure uses, shipped in the binary (DejaVu Sans) so a machine without fonts
/// draws the same labels.
pub const FONT: &str = "sans-serif";

/// A figure that could not be drawn.
#[derive(Debug, thiserror::Error)]
#[error("cannot draw the figure: {0}")]
pub struct FigureError(String);

impl FigureError {
    /// A figure error saying `why`.
    pub fn new(why: impl Into<String>) -> Self {
        Self(why.into())
    }
}

/// A backend's error as a [`FigureError`].
pub fn fail(e: impl std::fmt::Display) -> FigureError {
    FigureError(e.to_string())
}

/// One curve of a panel.
#[derive(Debug, Clone, Copy)]
pub struct Trace<'a> {
    /// Legend text.
    pub label: &'a str,
    /// One value per time.
    pub values: &'a [f64],
    /// Line colour.
    pub color: RGBColor,
}

/// One panel: a quantity with its unit, and its traces.
#[derive(Debug, Clone)]
pub struct Panel<'a> {
    /// Axis label, e.g. `X (mm)`.
    pub label: String,
    /// The curves, drawn in order (the last on top).
    pub traces: Vec<Trace<'a>>,
}

/// The paper's colours: the tracker's truth in blue, LM in grey, LM + SINS in red.
pub const TRUTH: RGBColor = RGBColor(31, 90, 200);
/// See [`TRUTH`].
pub const LM: RGBColor = RGBColor(150, 150, 150);
/// See [`TRUTH`].
pub const SINS: RGBColor = RGBColor(214, 39, 40);

/// A rendered figure.
#[derive(Debug, Clone)]
pub struct Figure {
    /// The SVG document.
    pub svg: String,
    /// The PNG file's bytes.
    pub png: Vec<u8>,
}

/// Draws `panels` stacked, against `time_min` (minutes), under `caption`.
///
/// # Errors
/// [`FigureError`] when a panel's trace does not have one value per time, there is nothing to
/// draw, or a backend fails.
pub fn time_series(
    caption: &str,
    time_min: &[f64],
    panels: &[Panel<'_>],
) -> Result<Figure, FigureError> {
    if time_min.is_empty() || panels.is_empty() {
        return Err(FigureError("no data to draw".into()));
    }
    if let Some(t) = panels
        .iter()
        .flat_map(|p| &p.traces)
        .find(|t| t.values.len() != time_min.len())
    {
        return Err(FigureError(format!(
            "trace {:?} has {} values for {} times",
            t.label,
            t.values.len(),
            time_min.len()
        )));
    }
    render(&TimeSeries {
        caption,
        time_min,
        panels,
    })
}

/// A drawing that can be rendered on any plotters backend.
pub trait Drawing {
    /// Draws on `root`, the whole figure.
    ///
    /// # Errors
    /// [`FigureError`] when the backend fails.
    fn draw<B: DrawingBackend>(&self, root: DrawingArea<B, Shift>) -> Result<(), FigureError>;
}

/// Renders `drawing` as SVG and PNG, 1400 × 1000 pixels, with the shipped font.
///
/// # Errors
/// [`FigureError`] when the font cannot be loaded or a backend fails.
pub fn render(drawing: &impl Drawing) -> Result<Figure, FigureError> {
    register_font()?;
    let mut svg = String::new();
    drawing.draw(SVGBackend::with_string(&mut svg, SIZE).into_drawing_area())?;
    let (w, h) = SIZE;
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    drawing.draw(BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area())?;
    Ok(Figure {
        svg,
        png: encode_png(&rgb, SIZE)?,
    })
}

struct TimeSeries<'a> {
    caption: &'a str,
    time_min: &'a [f64],
    panels: &'a [Panel<'a>],
}

impl Drawing for TimeSeries<'_> {
    fn draw<B: DrawingBackend>(&self, root: DrawingArea<B, Shift>) -> Result<(), FigureError> {
        draw(root, self.caption, self.time_min, self.panels)
    }
}

fn draw<B: DrawingBackend>(
    root: DrawingArea<B, Shift>,
    caption: &str,
    time_min: &[f64],
    panels: &[Panel<'_>],
) -> Result<(), FigureError> {
    root.fill(&WHITE).map_err(fail)?;
    let root = root.titled(caption, (FONT, 26)).map_err(fail)?;
    let areas = root.split_evenly((panels.len(), 1));
    let (t0, t1) = span(time_min.iter().copied());
    for (area, panel) in areas.iter().zip(panels) {
        let (lo, hi) = span(panel.traces.iter().flat_map(|t| t.values.iter().copied()));
        let pad = ((hi - lo) * 0.05).max(1e-9);
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d(t0..t1, (lo - pad)..(hi + pad))
            .map_err(fail)?;
        chart
            .configure_mesh()
            .x_desc("time (min)")
            .y_desc(panel.label.as_str())
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 17))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(fail)?;
        for trace in &panel.traces {
            let points = time_min.iter().copied().zip(trace.values.iter().copied());
            chart
                .draw_series(LineSeries::new(points, trace.color.stroke_width(1)))
                .map_err(fail)?
                .label(trace.label)
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 24, y)], trace.color.stroke_width(3))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(200, 200, 200))
            .label_font((FONT, 15))
            .draw()
            .map_err(fail)?;
    }
    root.present().map_err(fail)
}

/// (min, max) of the finite values, (0, 1) when there are none.
pub fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo <= hi {
        (lo, hi.max(lo + 1e-9))
    } else {
        (0.0, 1.0)
    }
}

/// Registers the shipped font once per process.
fn register_font() -> Result<(), FigureError> {
    static REGISTERED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(FigureError(
            "the shipped DejaVu Sans font could not be loaded".into(),
        ))
    }
}

fn encode_png(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, FigureError> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(fail)?;
    writer.write_image_data(rgb).map_err(fail)?;
    writer.finish().map_err(fail)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_svg_and_png_with_every_trace() {
        let t: Vec<f64> = (0..500).map(|i| f64::from(i) / 10.0).collect();
        let truth: Vec<f64> = t.iter().map(|x| x.sin() * 100.0).collect();
        let lm: Vec<f64> = truth.iter().map(|v| v * 1.05 + 3.0).collect();
        let panels = vec![Panel {
            label: "X (mm)".into(),
            traces: vec![
                Trace {
                    label: "LM",
                    values: &lm,
                    color: LM,
                },
                Trace {
                    label: "laser tracker",
                    values: &truth,
                    color: TRUTH,
                },
            ],
        }];
        let fig = time_series("Figure 4", &t, &panels).unwrap();
        assert!(fig.svg.starts_with("<svg") && fig.svg.contains("laser tracker"));
        assert!(fig.svg.contains("time (min)"));
        assert_eq!(&fig.png[..8], b"\x89PNG\r\n\x1a\n");
        let decoder = png::Decoder::new(std::io::Cursor::new(&fig.png));
        let reader = decoder.read_info().unwrap();
        assert_eq!((reader.info().width, reader.info().height), SIZE);
        // A mismatched trace is an error, not a panic.
        let short = vec![Panel {
            label: "Y".into(),
            traces: vec![Trace {
                label: "x",
                values: &lm[..3],
                color: LM,
            }],
        }];
        assert!(time_series("bad", &t, &short).is_err());
    }
}
