//! Line plots on a log₁₀ y axis, as SVG drawn by `plotters`: report.html shows them inline,
//! and `kiln compare` writes them beside its difference maps.

use plotters::prelude::*;

use super::OutputError;

/// Plot size in pixels (CSS pixels inline).
const WIDTH: u32 = 480;
const HEIGHT: u32 = 260;

/// A plot: its lines, axis captions and what it shows.
pub struct Plot {
    /// File stem when written as a file (`radiosity-residual` → `radiosity-residual.svg`).
    pub name: &'static str,
    /// A sentence saying what the plot shows, for its caption.
    pub caption: String,
    pub x_label: &'static str,
    pub y_label: &'static str,
    pub series: Vec<Series>,
}

/// One line of a plot: (x, y) points; points with y ≤ 0 or not finite are left out.
pub struct Series {
    pub label: &'static str,
    /// sRGB colour of the line.
    pub colour: [u8; 3],
    pub points: Vec<(f64, f64)>,
}

impl Plot {
    /// The plot as an SVG document: the x axis spans the points, the y axis the decades
    /// around them, with a legend naming each line.
    pub fn to_svg(&self) -> Result<String, OutputError> {
        let lines: Vec<Vec<(f64, f64)>> = self
            .series
            .iter()
            .map(|s| {
                s.points
                    .iter()
                    .copied()
                    .filter(|&(x, y)| x.is_finite() && y.is_finite() && y > 0.0)
                    .collect()
            })
            .collect();
        let all = || lines.iter().flatten();
        let (x0, x1) = all().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
        let (y0, y1) = all().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
        let (x0, x1) = if x0 < x1 { (x0, x1) } else { (0.0, 1.0) };
        let (y0, y1) = if y0 <= y1 {
            let lo = 10f64.powf(y0.log10().floor());
            let hi = 10f64.powf(y1.log10().ceil());
            (lo, if hi > lo { hi } else { lo * 10.0 })
        } else {
            (0.1, 1.0)
        };
        let mut svg = String::new();
        draw(&mut svg, self, &lines, (x0, x1), (y0, y1)).map_err(|e| OutputError::Plot {
            what: e.to_string(),
        })?;
        Ok(svg)
    }
}

/// Draws `plot`, whose kept points are `lines`, into `svg` over the given axis ranges.
fn draw(
    svg: &mut String,
    plot: &Plot,
    lines: &[Vec<(f64, f64)>],
    x: (f64, f64),
    y: (f64, f64),
) -> Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::with_string(svg, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .margin(8)
        .x_label_area_size(34)
        .y_label_area_size(52)
        .build_cartesian_2d(x.0..x.1, (y.0..y.1).log_scale())?;
    chart
        .configure_mesh()
        .x_desc(plot.x_label)
        .y_desc(plot.y_label)
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .draw()?;
    for (s, points) in plot.series.iter().zip(lines) {
        let colour = RGBColor(s.colour[0], s.colour[1], s.colour[2]);
        chart
            .draw_series(LineSeries::new(
                points.iter().copied(),
                colour.stroke_width(2),
            ))?
            .label(s.label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

/// Writes `plot` as the SVG file `path`.
pub fn write_plot(path: &std::path::Path, plot: &Plot) -> Result<(), OutputError> {
    super::png::write_file(path, plot.to_svg()?.as_bytes())
}
