//! Singular values of H over frequency (a sigma plot, in dB): the gain of a MIMO model in
//! its strongest and weakest directions, one curve per singular value.

use plotters::prelude::*;

use crate::contract::Problem;
use crate::plots::chart::{self, Axes, Entry, Series, Style};
use crate::plots::series;
use crate::plots::{PlotOptions, Subject};

pub fn draw(subject: &Subject, options: &PlotOptions) -> Result<String, Problem> {
    let mach = options.mach.first().copied();
    let instance = series::instance(subject, mach)?;
    let unit = series::unit(subject);
    let data = series::data_at(subject, mach);
    let (lo, hi) = options.frequencies.unwrap_or_else(|| {
        series::default_range(&instance, unit, data.as_ref().map(|d| d.0.as_slice()))
    });
    let grid = series::responses(
        &instance,
        unit,
        &series::log_grid(lo, hi, series::GRID_POINTS),
    );
    let count = subject.model.n_outputs().min(subject.model.n_inputs());
    let sigmas: Vec<(f64, Vec<f64>)> = grid
        .iter()
        .map(|(f, h)| (*f, series::singular_values(h)))
        .collect();
    let curves: Vec<Series> = (0..count)
        .map(|k| {
            let points = sigmas
                .iter()
                .filter_map(|(f, s)| s.get(k).map(|v| (*f, 20.0 * v.log10())))
                .collect();
            Series::new(points, chart::color(k), Style::Curve)
        })
        .collect();
    let entries: Vec<Entry> = (0..count)
        .map(|k| Entry::line(format!("σ{}", k + 1), chart::color(k)))
        .collect();
    let title = chart::title(
        "Singular values",
        subject.model.name(),
        mach,
        instance.engine.time,
    );
    let x_label = chart::frequency_label(unit);
    chart::picture(&title, |area| {
        let y = chart::padded(curves.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
        let axes = Axes {
            x: x_label,
            y: "singular value of H (dB)",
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
