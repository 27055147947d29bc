//! What every plot shares: the canvas, the palette, axis and tick labels, a legend in its own
//! column (so that it never hides a curve), and turning plotters' errors into problems.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::contract::Problem;
use crate::numerics::models::state_space::TimeDomain;
use crate::numerics::FrequencyUnit;

pub const WIDTH: u32 = 1000;
pub const HEIGHT: u32 = 700;
/// the legend column on the right
const LEGEND_WIDTH: u32 = 230;
pub const FONT: &str = "sans-serif";
/// model curves; grid lines and axes are 1 wide (see the module comment of `plots`)
pub const CURVE_WIDTH: u32 = 2;

/// Tableau 10: distinct for the colour-blind and in print.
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

pub fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

pub type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

pub fn fail<E: std::fmt::Debug>(e: E) -> Problem {
    Problem::new(
        500,
        "plot failed",
        format!("drawing the plot failed: {e:?}"),
    )
}

/// One line of the legend: a colour bar (a curve) or a dot (points).
pub struct Entry {
    pub label: String,
    pub color: RGBColor,
    pub dot: bool,
}

impl Entry {
    pub fn line(label: impl Into<String>, color: RGBColor) -> Self {
        Entry {
            label: label.into(),
            color,
            dot: false,
        }
    }

    pub fn dot(label: impl Into<String>, color: RGBColor) -> Self {
        Entry {
            label: label.into(),
            color,
            dot: true,
        }
    }
}

/// Draws a whole picture: `body` gets the plot area (below the title, left of the legend)
/// and returns the legend's entries.
pub fn picture(
    title: &str,
    body: impl FnOnce(&Area) -> Result<Vec<Entry>, Problem>,
) -> Result<String, Problem> {
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(fail)?;
        let root = root
            .titled(title, (FONT, 22).into_font().color(&BLACK))
            .map_err(fail)?;
        let (plot, legend) = root.split_horizontally(WIDTH - LEGEND_WIDTH);
        let entries = body(&plot)?;
        draw_legend(&legend, &entries)?;
        root.present().map_err(fail)?;
    }
    Ok(out)
}

fn draw_legend(area: &Area, entries: &[Entry]) -> Result<(), Problem> {
    let (_, height) = area.dim_in_pixel();
    // as many lines as fit, from the top; the rest are summarized on the last line
    let step = 22;
    let fit = ((height as i32 - 40) / step).max(1) as usize;
    let shown = if entries.len() > fit {
        fit - 1
    } else {
        entries.len()
    };
    let style = (FONT, 15).into_font().color(&BLACK);
    for (k, e) in entries.iter().take(shown).enumerate() {
        let y = 30 + step * k as i32;
        if e.dot {
            area.draw(&Circle::new((18, y), 4, e.color.filled()))
                .map_err(fail)?;
        } else {
            area.draw(&Rectangle::new([(6, y - 2), (30, y + 2)], e.color.filled()))
                .map_err(fail)?;
        }
        area.draw(&Text::new(e.label.clone(), (38, y - 8), style.clone()))
            .map_err(fail)?;
    }
    if shown < entries.len() {
        let y = 30 + step * shown as i32;
        let text = format!("… and {} more", entries.len() - shown);
        area.draw(&Text::new(text, (38, y - 8), style))
            .map_err(fail)?;
    }
    Ok(())
}

/// The frequency axis' name with its unit, as the model's variable says.
pub fn frequency_label(unit: FrequencyUnit) -> &'static str {
    match unit {
        FrequencyUnit::Reduced => "reduced frequency k (ωb/U)",
        FrequencyUnit::RadPerS => "frequency ω (rad/s)",
        FrequencyUnit::Hz => "frequency f (Hz)",
    }
}

/// What a title says about the model beside its name.
pub fn title(kind: &str, name: &str, mach: Option<f64>, time: TimeDomain) -> String {
    let mut t = format!("{kind} — {name}");
    if let Some(m) = mach {
        t.push_str(&format!(", Mach {}", tick(m)));
    }
    if let TimeDomain::Discrete { sampling_time } = time {
        t.push_str(&format!(" (discrete, h = {} s)", tick(sampling_time)));
    }
    t
}

/// A tick label: plain decimals where they are short, else a power of ten.
pub fn tick(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 {
        return "0".into();
    }
    if !(1e-3..1e5).contains(&a) {
        return format!("{x:.0e}");
    }
    let text = format!("{x:.4}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    text.to_string()
}

/// [lo, hi] of finite values with a margin of 5 % on each side (an interval around a single
/// value when they are all equal).
pub fn padded(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(1.0) {
        let pad = lo.abs().max(1.0) * 0.1;
        return (lo - pad, hi + pad);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}

/// [lo, hi] of positive finite values for a log axis, widened a little in log terms (and to
/// at least one decade, so that the axis gets labels).
pub fn padded_log(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.1, 10.0);
    }
    let (mut l, mut h) = (lo.log10(), hi.log10());
    let pad = 0.05 * (h - l);
    l -= pad;
    h += pad;
    if h - l < 1.0 {
        let mid = 0.5 * (h + l);
        l = mid - 0.5;
        h = mid + 0.5;
    }
    (10f64.powf(l), 10f64.powf(h))
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// a model curve: a polyline of width `CURVE_WIDTH`
    Curve,
    /// measured or given points: filled circles
    Dots,
    /// a reference line (stability boundary, chosen order): dashed, width 1, black
    Reference,
}

pub struct Series {
    pub points: Vec<(f64, f64)>,
    pub color: RGBColor,
    pub style: Style,
}

impl Series {
    pub fn new(points: Vec<(f64, f64)>, color: RGBColor, style: Style) -> Self {
        Series {
            points,
            color,
            style,
        }
    }
}

/// Axis names (with units) and tick formatting of one panel.
pub struct Axes<'s> {
    pub x: &'s str,
    pub y: &'s str,
    /// notes written at chart coordinates, e.g. "chosen order r = 12"
    pub notes: Vec<(String, (f64, f64))>,
}

/// One chart: mesh with labelled axes, then every series, then the notes. The ranges clip
/// what is drawn: points outside them are left out, never drawn over the axes.
pub fn panel<X, Y>(
    area: &Area,
    x: X,
    y: Y,
    bounds: ((f64, f64), (f64, f64)),
    axes: &Axes,
    series: &[Series],
) -> Result<(), Problem>
where
    X: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
    Y: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
    X::CoordDescType: plotters::coord::ranged1d::ValueFormatter<f64>,
    Y::CoordDescType: plotters::coord::ranged1d::ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(x, y)
        .map_err(fail)?;
    chart
        .configure_mesh()
        .x_desc(axes.x)
        .y_desc(axes.y)
        .x_label_formatter(&|v| tick(snap(*v, bounds.0)))
        .y_label_formatter(&|v| tick(snap(*v, bounds.1)))
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(200, 200, 200))
        .draw()
        .map_err(fail)?;
    let ((x0, x1), (y0, y1)) = bounds;
    let inside = |&(a, b): &(f64, f64)| {
        a.is_finite() && b.is_finite() && a >= x0 && a <= x1 && b >= y0 && b <= y1
    };
    for s in series {
        let points: Vec<(f64, f64)> = s.points.iter().copied().filter(inside).collect();
        match s.style {
            Style::Curve => {
                chart
                    .draw_series(LineSeries::new(points, s.color.stroke_width(CURVE_WIDTH)))
                    .map_err(fail)?;
            }
            Style::Dots => {
                chart
                    .draw_series(
                        points
                            .into_iter()
                            .map(|p| Circle::new(p, 4, s.color.filled())),
                    )
                    .map_err(fail)?;
            }
            Style::Reference => {
                chart
                    .draw_series(DashedLineSeries::new(points, 6, 4, BLACK.stroke_width(1)))
                    .map_err(fail)?;
            }
        }
    }
    for (text, at) in &axes.notes {
        if inside(at) {
            chart
                .draw_series(std::iter::once(Text::new(
                    text.clone(),
                    *at,
                    (FONT, 15).into_font().color(&BLACK),
                )))
                .map_err(fail)?;
        }
    }
    Ok(())
}

/// A tick of a linear axis through 0 computed as 0.2 − 0.2 is rounding: 0, not -2e-16. A
/// log axis (lo > 0) keeps every value, 1e-15 included.
fn snap(v: f64, (lo, hi): (f64, f64)) -> f64 {
    if lo < 0.0 && hi > 0.0 && v.abs() < 1e-9 * (hi - lo) {
        0.0
    } else {
        v
    }
}

/// The label of an output-input pair: its names, or y_i ← u_j.
pub fn channel_label(
    outputs: Option<&Vec<String>>,
    inputs: Option<&Vec<String>>,
    (i, j): (usize, usize),
) -> String {
    let out = outputs
        .and_then(|o| o.get(i).cloned())
        .unwrap_or_else(|| format!("y{}", i + 1));
    let inp = inputs
        .and_then(|u| u.get(j).cloned())
        .unwrap_or_else(|| format!("u{}", j + 1));
    format!("{out} ← {inp}")
}
