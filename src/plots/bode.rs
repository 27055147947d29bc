//! Bode diagram: gain (dB) above phase (degrees) over a logarithmic frequency axis, one
//! colour per output-input pair; the data's samples as dots over the model's curves when
//! the model came from a dataset that still exists.

use faer::{c64, Mat};
use plotters::prelude::*;

use crate::contract::Problem;
use crate::plots::chart::{self, Axes, Entry, Series, Style};
use crate::plots::options::DEFAULT_CHANNELS;
use crate::plots::series::{self, gain_db, phase_near, unwrapped_phase};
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
    let pairs = channels(subject, options);
    // the data within the range, with the model at the same frequencies (for the phase turn)
    let data: Vec<(f64, Mat<c64>, Mat<c64>)> = data
        .map(|(freqs, values)| {
            freqs
                .into_iter()
                .zip(values)
                .filter(|(f, _)| *f >= lo && *f <= hi)
                .filter_map(|(f, d)| {
                    let m = instance.engine.response_at(unit.angular(f)).ok()?;
                    Some((f, d, m))
                })
                .collect()
        })
        .unwrap_or_default();

    let mut gains = Vec::new();
    let mut phases = Vec::new();
    let mut entries = Vec::new();
    for (c, &(i, j)) in pairs.iter().enumerate() {
        let color = chart::color(c);
        let curve: Vec<c64> = grid.iter().map(|(_, h)| h[(i, j)]).collect();
        let freqs = grid.iter().map(|(f, _)| *f);
        gains.push(Series::new(
            freqs
                .clone()
                .zip(curve.iter().map(|z| gain_db(*z)))
                .collect(),
            color,
            Style::Curve,
        ));
        let phase = unwrapped_phase(curve.iter().copied());
        phases.push(Series::new(
            freqs.zip(phase.iter().copied()).collect(),
            color,
            Style::Curve,
        ));
        if !data.is_empty() {
            gains.push(Series::new(
                data.iter()
                    .map(|(f, d, _)| (*f, gain_db(d[(i, j)])))
                    .collect(),
                color,
                Style::Dots,
            ));
            // each sample's phase in the turn of the model's unwrapped phase nearest to it
            let reference = unwrapped_phase(data.iter().map(|(_, _, m)| m[(i, j)]));
            phases.push(Series::new(
                data.iter()
                    .zip(reference)
                    .map(|((f, d, _), r)| (*f, phase_near(d[(i, j)], r)))
                    .collect(),
                color,
                Style::Dots,
            ));
        }
        let label = chart::channel_label(
            subject.model.outputs.as_ref(),
            subject.model.inputs.as_ref(),
            (i, j),
        );
        entries.push(Entry::line(label, color));
    }
    if !data.is_empty() {
        entries.push(Entry::dot("data (dots)", RGBColor(60, 60, 60)));
    }
    let title = chart::title(
        "Bode diagram",
        subject.model.name(),
        mach,
        instance.engine.time,
    );
    let x_label = chart::frequency_label(unit);
    chart::picture(&title, |area| {
        let (top, bottom) = area.split_vertically(area.dim_in_pixel().1 / 2);
        let g = chart::padded(gains.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
        let p = chart::padded(phases.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
        let no_notes = |y| Axes {
            x: x_label,
            y,
            notes: Vec::new(),
        };
        chart::panel(
            &top,
            (lo..hi).log_scale(),
            g.0..g.1,
            ((lo, hi), g),
            &no_notes("gain (dB)"),
            &gains,
        )?;
        chart::panel(
            &bottom,
            (lo..hi).log_scale(),
            p.0..p.1,
            ((lo, hi), p),
            &no_notes("phase (deg)"),
            &phases,
        )?;
        Ok(entries)
    })
}

/// The pairs asked, or every pair in row-major order up to `DEFAULT_CHANNELS`.
fn channels(subject: &Subject, options: &PlotOptions) -> Vec<(usize, usize)> {
    match &options.channels {
        Some(list) => list.clone(),
        None => {
            let (n_y, n_u) = (subject.model.n_outputs(), subject.model.n_inputs());
            (0..n_y)
                .flat_map(|i| (0..n_u).map(move |j| (i, j)))
                .take(DEFAULT_CHANNELS)
                .collect()
        }
    }
}
