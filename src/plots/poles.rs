//! Pole map: the model's finite poles in the complex plane with the stability boundary, the
//! imaginary axis for a continuous-time model and the unit circle for a discrete-time one.

use plotters::prelude::*;

use crate::contract::Problem;
use crate::numerics::models::state_space::TimeDomain;
use crate::plots::chart::{self, Axes, Entry, Series, Style};
use crate::plots::series;
use crate::plots::{PlotOptions, Subject};

/// Points of the drawn unit circle.
const CIRCLE_POINTS: usize = 361;

pub fn draw(subject: &Subject, options: &PlotOptions) -> Result<String, Problem> {
    let mach = options.mach.first().copied();
    let instance = series::instance(subject, mach)?;
    let time = instance.engine.time;
    let poles: Vec<(f64, f64)> = instance.engine.poles.iter().map(|p| (p.re, p.im)).collect();
    let discrete = matches!(time, TimeDomain::Discrete { .. });
    let (x, y) = if discrete {
        // the whole unit circle, square
        let r = poles
            .iter()
            .map(|(a, b)| a.hypot(*b))
            .fold(1.0f64, f64::max)
            * 1.1;
        ((-r, r), (-r, r))
    } else {
        let (x0, x1) = chart::padded(poles.iter().map(|p| p.0).chain([0.0]));
        let (y0, y1) = chart::padded(poles.iter().map(|p| p.1).chain([0.0]));
        // the imaginary axis always in view, with room on its right
        let x1 = x1.max(0.08 * (x1 - x0));
        ((x0, x1), (y0, y1))
    };
    let boundary = if discrete {
        (0..CIRCLE_POINTS)
            .map(|k| {
                let t = std::f64::consts::TAU * k as f64 / (CIRCLE_POINTS - 1) as f64;
                (t.cos(), t.sin())
            })
            .collect()
    } else {
        vec![(0.0, y.0), (0.0, y.1)]
    };
    let stable = instance.stable();
    let series = vec![
        Series::new(boundary, RGBColor(0, 0, 0), Style::Reference),
        Series::new(poles.clone(), chart::color(0), Style::Dots),
    ];
    let (x_label, y_label) = axis_labels(subject, time);
    let boundary_name = if discrete {
        "unit circle |z| = 1"
    } else {
        "imaginary axis"
    };
    let entries = vec![
        Entry::dot(
            format!(
                "{} poles ({})",
                poles.len(),
                if stable { "stable" } else { "not stable" }
            ),
            chart::color(0),
        ),
        Entry::line(format!("{boundary_name} (dashed)"), RGBColor(0, 0, 0)),
    ];
    let title = chart::title("Poles", subject.model.name(), mach, time);
    chart::picture(&title, |area| {
        let area = if discrete { square(area) } else { area.clone() };
        let axes = Axes {
            x: &x_label,
            y: &y_label,
            notes: Vec::new(),
        };
        chart::panel(&area, x.0..x.1, y.0..y.1, (x, y), &axes, &series)?;
        Ok(entries)
    })
}

/// The left square of an area, so that the unit circle is round.
fn square<'a>(area: &chart::Area<'a>) -> chart::Area<'a> {
    let (w, h) = area.dim_in_pixel();
    // the chart's label areas take 72 px left and 48 px below
    let side = (h as i32 - 48 + 72).min(w as i32).max(1);
    area.split_horizontally(side).0
}

fn axis_labels(subject: &Subject, time: TimeDomain) -> (String, String) {
    match time {
        TimeDomain::Discrete { .. } => ("Re z".into(), "Im z".into()),
        TimeDomain::Continuous => match series::unit(subject) {
            crate::numerics::FrequencyUnit::Reduced => {
                ("Re s̄ (reduced, U/b)".into(), "Im s̄ (reduced, U/b)".into())
            }
            _ => ("Re s (1/s)".into(), "Im s (rad/s)".into()),
        },
    }
}
