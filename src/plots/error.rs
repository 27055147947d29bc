//! Relative error ‖Ĥ − H‖_F / ‖H‖_F of the model against its data at each sampled frequency
//! (logarithmic axes), one curve per Mach number for a parametric model.

use plotters::prelude::IntoLogRange;

use crate::contract::Problem;
use crate::plots::chart::{self, Axes, Entry, Series, Style};
use crate::plots::series;
use crate::plots::{PlotOptions, Subject};

pub fn draw(subject: &Subject, options: &PlotOptions) -> Result<String, Problem> {
    let machs: Vec<Option<f64>> = if !subject.is_parametric() {
        vec![None]
    } else if options.mach.is_empty() {
        series::data_machs(subject).into_iter().map(Some).collect()
    } else {
        options.mach.iter().copied().map(Some).collect()
    };
    let unit = series::unit(subject);
    let mut curves = Vec::new();
    let mut entries = Vec::new();
    let mut time = None;
    for (c, &mach) in machs.iter().enumerate() {
        let instance = series::instance(subject, mach)?;
        time = Some(instance.engine.time);
        let Some((freqs, values)) = series::data_at(subject, mach) else {
            continue;
        };
        let (lo, hi) = options.frequencies.unwrap_or((0.0, f64::INFINITY));
        let points: Vec<(f64, f64)> = freqs
            .iter()
            .zip(&values)
            .filter(|(f, _)| **f > 0.0 && **f >= lo && **f <= hi)
            .filter_map(|(f, d)| {
                let m = instance.engine.response_at(unit.angular(*f)).ok()?;
                Some((*f, series::relative_error(&m, d)))
            })
            .collect();
        let color = chart::color(c);
        curves.push(Series::new(points.clone(), color, Style::Curve));
        curves.push(Series::new(points, color, Style::Dots));
        entries.push(Entry::line(
            match mach {
                Some(m) => format!("Mach {}", chart::tick(m)),
                None => "‖Ĥ − H‖_F / ‖H‖_F".to_string(),
            },
            color,
        ));
    }
    entries.push(Entry::dot("at the data's frequencies", chart::color(0)));
    let all = || curves.iter().flat_map(|s| s.points.iter().copied());
    let x = options
        .frequencies
        .unwrap_or_else(|| chart::padded_log(all().map(|p| p.0)));
    let y = chart::padded_log(all().map(|p| p.1));
    let time = time.unwrap_or(crate::numerics::models::state_space::TimeDomain::Continuous);
    let title = chart::title(
        "Relative error against the data",
        subject.model.name(),
        None,
        time,
    );
    let x_label = chart::frequency_label(unit);
    chart::picture(&title, |area| {
        let axes = Axes {
            x: x_label,
            y: "‖Ĥ − H‖_F / ‖H‖_F",
            notes: Vec::new(),
        };
        chart::panel(
            area,
            (x.0..x.1).log_scale(),
            (y.0..y.1).log_scale(),
            (x, y),
            &axes,
            &curves,
        )?;
        Ok(entries)
    })
}
