//! One entry's gain over frequency at several Mach numbers of a parametric model: how the
//! interpolated model moves between (and at) its training Mach values, with the data's
//! samples as dots at a Mach number the data have.

use plotters::prelude::IntoLogRange;

use crate::contract::Problem;
use crate::plots::chart::{self, Axes, Entry, Series, Style};
use crate::plots::series::{self, gain_db};
use crate::plots::{PlotOptions, Subject};

/// Mach numbers drawn unless asked: spread evenly over the model's range.
const DEFAULT_MACH_COUNT: usize = 5;

pub fn draw(subject: &Subject, options: &PlotOptions) -> Result<String, Problem> {
    let [lo_m, hi_m] = subject.model.mach_range().unwrap_or([0.0, 0.0]);
    let machs: Vec<f64> = if options.mach.is_empty() {
        (0..DEFAULT_MACH_COUNT)
            .map(|k| lo_m + (hi_m - lo_m) * k as f64 / (DEFAULT_MACH_COUNT - 1) as f64)
            .collect()
    } else {
        options.mach.clone()
    };
    let (i, j) = options.entry.unwrap_or((0, 0));
    let unit = series::unit(subject);
    let middle = series::instance(subject, Some(machs[machs.len() / 2]))?;
    let any_data = subject.data.map(|d| d.frequencies.as_slice());
    let (lo, hi) = options
        .frequencies
        .unwrap_or_else(|| series::default_range(&middle, unit, any_data));
    let grid = series::log_grid(lo, hi, series::GRID_POINTS);
    let mut curves = Vec::new();
    let mut entries = Vec::new();
    let mut with_data = false;
    for (c, &m) in machs.iter().enumerate() {
        let instance = series::instance(subject, Some(m))?;
        let color = chart::color(c);
        let points = series::responses(&instance, unit, &grid)
            .into_iter()
            .map(|(f, h)| (f, gain_db(h[(i, j)])))
            .collect();
        curves.push(Series::new(points, color, Style::Curve));
        if let Some((freqs, values)) = series::data_at(subject, Some(m)) {
            let dots = freqs
                .iter()
                .zip(&values)
                .map(|(f, d)| (*f, gain_db(d[(i, j)])))
                .collect();
            curves.push(Series::new(dots, color, Style::Dots));
            with_data = true;
        }
        entries.push(Entry::line(format!("Mach {}", chart::tick(m)), color));
    }
    if with_data {
        entries.push(Entry::dot("data at a training Mach", chart::color(0)));
    }
    let label = chart::channel_label(
        subject.model.outputs.as_ref(),
        subject.model.inputs.as_ref(),
        (i, j),
    );
    let title = format!("Gain of {label} over Mach — {}", subject.model.name());
    let x_label = chart::frequency_label(unit);
    chart::picture(&title, |area| {
        let y = chart::padded(
            curves
                .iter()
                .flat_map(|s| s.points.iter())
                .filter(|p| p.0 >= lo && p.0 <= hi)
                .map(|p| p.1),
        );
        let axes = Axes {
            x: x_label,
            y: "gain (dB)",
            notes: Vec::new(),
        };
        chart::panel(
            area,
            (lo..hi).log_scale(),
            y.0..y.1,
            ((lo, hi), y),
            &axes,
            &curves,
        )?;
        Ok(entries)
    })
}
