//! The normalized singular values σᵢ/σ₁ of the Loewner pencil (as the model's quality stores
//! them), on a logarithmic axis against their index, with the order the model was built
//! with marked: the picture users choose an order from (paper 000 §3.2).

use plotters::prelude::*;

use crate::contract::Problem;
use crate::numerics::models::state_space::TimeDomain;
use crate::plots::chart::{self, Axes, Entry, Series, Style};
use crate::plots::{options, Subject};

pub fn draw(subject: &Subject) -> Result<String, Problem> {
    let values = options::singular_values(subject).unwrap_or_default();
    let points: Vec<(f64, f64)> = values
        .iter()
        .enumerate()
        .map(|(k, v)| ((k + 1) as f64, *v))
        .filter(|(_, v)| *v > 0.0)
        .collect();
    let x = (0.0, values.len() as f64 + 1.0);
    let y = chart::padded_log(points.iter().map(|p| p.1));
    let mut series = vec![
        Series::new(points.clone(), chart::color(0), Style::Curve),
        Series::new(points, chart::color(0), Style::Dots),
    ];
    let mut entries = vec![Entry::line("σᵢ/σ₁", chart::color(0))];
    let mut notes = Vec::new();
    if let Some(r) = subject.loewner_order() {
        // between the last kept and the first dropped value
        let at = r as f64 + 0.5;
        series.push(Series::new(
            vec![(at, y.0), (at, y.1)],
            RGBColor(0, 0, 0),
            Style::Reference,
        ));
        // at the top, where the decay has not yet come near the line
        notes.push((format!(" order r = {r}"), (at, y.1)));
        entries.push(Entry::line(
            format!("chosen order r = {r} (dashed)"),
            RGBColor(0, 0, 0),
        ));
    }
    let time = match subject.model.sampling_time() {
        Some(h) => TimeDomain::Discrete { sampling_time: h },
        None => TimeDomain::Continuous,
    };
    let title = chart::title("Loewner singular values", subject.model.name(), None, time);
    chart::picture(&title, |area| {
        let axes = Axes {
            x: "index i",
            y: "σᵢ / σ₁",
            notes,
        };
        chart::panel(
            area,
            x.0..x.1,
            (y.0..y.1).log_scale(),
            (x, y),
            &axes,
            &series,
        )?;
        Ok(entries)
    })
}
