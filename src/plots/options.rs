//! The query options of a plot: parsed strictly (a name a kind does not take is a 422 naming
//! it, so a typo never falls back silently) and checked against the model.
//!
//! - `mach`: a Mach number in the model's range (bode, sigma, poles of a parametric model:
//!   required); for `mach-sweep` and `error` a comma-separated list (default: five values
//!   spread over the range, or every Mach of the data).
//! - `frequencies=lo,hi`: the range, in the model's frequency unit, 0 < lo < hi (≤ π/h for a
//!   discrete-time model). Default: the data's range, else a decade beyond the poles.
//! - `channels=1-2,3-1`: output-input pairs, from 1 (bode; default: every pair up to 16).
//! - `entry=i-j`: the output-input pair of a `mach-sweep` (default 1-1).

use crate::contract::Problem;
use crate::plots::series::{self, nyquist, unit};
use crate::plots::{PlotKind, Subject};

/// Bode plots draw every pair up to this many unless `channels` asks.
pub const DEFAULT_CHANNELS: usize = 16;
/// At most this many pairs may be asked (a legend line each).
pub const MAX_CHANNELS: usize = 25;
/// At most this many Mach numbers in one list.
pub const MAX_MACH: usize = 12;

#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlotOptions {
    pub mach: Vec<f64>,
    pub frequencies: Option<(f64, f64)>,
    /// zero-based (output, input)
    pub channels: Option<Vec<(usize, usize)>>,
    pub entry: Option<(usize, usize)>,
}

fn allowed(kind: PlotKind) -> &'static [&'static str] {
    match kind {
        PlotKind::Bode => &["mach", "frequencies", "channels"],
        PlotKind::Sigma => &["mach", "frequencies"],
        PlotKind::Poles => &["mach"],
        PlotKind::SingularValues => &[],
        PlotKind::Error => &["mach", "frequencies"],
        PlotKind::MachSweep => &["mach", "frequencies", "entry"],
    }
}

/// Parses the query pairs of a plot of `kind`.
pub fn parse_options(kind: PlotKind, pairs: &[(String, String)]) -> Result<PlotOptions, Problem> {
    let known = allowed(kind);
    let mut options = PlotOptions::default();
    for (i, (name, value)) in pairs.iter().enumerate() {
        if !known.contains(&name.as_str()) {
            let message = if known.is_empty() {
                format!("the {} plot takes no options", kind.as_str())
            } else {
                format!(
                    "not an option of the {} plot (it takes: {})",
                    kind.as_str(),
                    known.join(", ")
                )
            };
            return Err(Problem::invalid_field(name.clone(), message));
        }
        if pairs[..i].iter().any(|(n, _)| n == name) {
            return Err(Problem::invalid_field(name.clone(), "given more than once"));
        }
        match name.as_str() {
            "mach" => options.mach = mach_list(value)?,
            "frequencies" => options.frequencies = Some(range(value)?),
            "channels" => options.channels = Some(channels(value)?),
            _ => options.entry = Some(pair(value).ok_or_else(|| bad_entry(value))?),
        }
    }
    Ok(options)
}

fn mach_list(text: &str) -> Result<Vec<f64>, Problem> {
    let values: Option<Vec<f64>> = text
        .split(',')
        .map(|t| t.trim().parse::<f64>().ok().filter(|m| m.is_finite()))
        .collect();
    match values {
        Some(v) if !v.is_empty() && v.len() <= MAX_MACH => Ok(v),
        Some(v) if v.len() > MAX_MACH => Err(Problem::invalid_field(
            "mach",
            format!("{} values; at most {MAX_MACH}", v.len()),
        )),
        _ => Err(Problem::invalid_field(
            "mach",
            format!("{text:?}: must be a finite number, or for mach-sweep and error a comma-separated list"),
        )),
    }
}

fn range(text: &str) -> Result<(f64, f64), Problem> {
    let parts: Vec<Option<f64>> = text
        .split(',')
        .map(|t| t.trim().parse::<f64>().ok().filter(|x| x.is_finite()))
        .collect();
    match parts.as_slice() {
        [Some(lo), Some(hi)] if *lo > 0.0 && hi > lo => Ok((*lo, *hi)),
        _ => Err(Problem::invalid_field(
            "frequencies",
            format!("{text:?}: must be two numbers lo,hi with 0 < lo < hi (the axis is logarithmic), in the model's frequency unit"),
        )),
    }
}

/// "i-j" with i, j ≥ 1, zero-based.
fn pair(text: &str) -> Option<(usize, usize)> {
    let (i, j) = text.trim().split_once('-')?;
    let i: usize = i.trim().parse().ok()?;
    let j: usize = j.trim().parse().ok()?;
    (i >= 1 && j >= 1).then(|| (i - 1, j - 1))
}

fn bad_entry(text: &str) -> Problem {
    Problem::invalid_field(
        "entry",
        format!("{text:?}: must be output-input, counted from 1, e.g. 1-2"),
    )
}

fn channels(text: &str) -> Result<Vec<(usize, usize)>, Problem> {
    let list: Option<Vec<(usize, usize)>> = text.split(',').map(pair).collect();
    match list {
        Some(l) if !l.is_empty() && l.len() <= MAX_CHANNELS => Ok(l),
        Some(l) if l.len() > MAX_CHANNELS => Err(Problem::invalid_field(
            "channels",
            format!("{} pairs; at most {MAX_CHANNELS}", l.len()),
        )),
        _ => Err(Problem::invalid_field(
            "channels",
            format!("{text:?}: must be output-input pairs counted from 1, e.g. 1-2,3-1"),
        )),
    }
}

/// Whether a kind can be drawn for the subject at all (the problem names `kind` if not).
pub fn applies(kind: PlotKind, subject: &Subject) -> Result<(), Problem> {
    let refuse = |why: String| Err(Problem::invalid_field("kind", why));
    match kind {
        PlotKind::MachSweep if !subject.is_parametric() => {
            refuse("mach-sweep is for a parametric model; this one has no Mach dependence".into())
        }
        PlotKind::SingularValues if singular_values(subject).is_none() => refuse(format!(
            "this model's quality stores no Loewner singular values ({})",
            match subject.model.quality.as_ref() {
                None => "it was imported, not realized from data",
                Some(_) => "it was made by a reduce or discretize job, or by a fit that builds no Loewner pencil",
            }
        )),
        PlotKind::Error if subject.data.is_none() => refuse(format!(
            "the error plot compares the model with the data it was realized from: {}",
            subject.no_data
        )),
        _ => Ok(()),
    }
}

/// σᵢ/σ₁ as the model's quality stores them.
pub fn singular_values(subject: &Subject) -> Option<Vec<f64>> {
    let list = subject
        .model
        .quality
        .as_ref()?
        .get("singular_values")?
        .as_array()?;
    let values: Vec<f64> = list.iter().filter_map(|v| v.as_f64()).collect();
    (!values.is_empty()).then_some(values)
}

/// The options against the model: Mach rules, channel indices, the frequency range.
pub fn check(kind: PlotKind, subject: &Subject, options: &PlotOptions) -> Result<(), Problem> {
    applies(kind, subject)?;
    check_mach(kind, subject, &options.mach)?;
    let (n_y, n_u) = (subject.model.n_outputs(), subject.model.n_inputs());
    let within = |&(i, j): &(usize, usize)| i < n_y && j < n_u;
    if let Some(list) = &options.channels {
        if let Some(&(i, j)) = list.iter().find(|p| !within(p)) {
            return Err(Problem::invalid_field(
                "channels",
                format!(
                    "{}-{} is outside the model's {n_y} outputs × {n_u} inputs",
                    i + 1,
                    j + 1
                ),
            ));
        }
    }
    if let Some((i, j)) = options.entry {
        if !within(&(i, j)) {
            return Err(Problem::invalid_field(
                "entry",
                format!(
                    "{}-{} is outside the model's {n_y} outputs × {n_u} inputs",
                    i + 1,
                    j + 1
                ),
            ));
        }
    }
    if let (Some((_, hi)), Some(h)) = (options.frequencies, subject.model.sampling_time()) {
        let time = crate::numerics::models::state_space::TimeDomain::Discrete { sampling_time: h };
        if let Some(n) = nyquist(time, unit(subject)) {
            if hi > n * (1.0 + 1e-12) {
                return Err(Problem::invalid_field(
                    "frequencies",
                    format!(
                        "{hi} is above the Nyquist frequency π/h = {n} of this discrete-time model"
                    ),
                ));
            }
        }
    }
    Ok(())
}

fn check_mach(kind: PlotKind, subject: &Subject, mach: &[f64]) -> Result<(), Problem> {
    let Some([lo, hi]) = subject.model.mach_range() else {
        if mach.is_empty() {
            return Ok(());
        }
        return Err(Problem::invalid_field(
            "mach",
            "only for a parametric model",
        ));
    };
    if kind.needs_one_mach() && mach.len() != 1 {
        return Err(Problem::invalid_field(
            "mach",
            format!(
                "one Mach number in [{lo}, {hi}] is required for the {} plot of a parametric model",
                kind.as_str()
            ),
        ));
    }
    if let Some(m) = mach.iter().find(|m| !(lo..=hi).contains(*m)) {
        return Err(Problem::invalid_field(
            "mach",
            format!("{m} is outside the model's mach_range [{lo}, {hi}]"),
        ));
    }
    if kind == PlotKind::Error {
        let known = series::data_machs(subject);
        if let Some(m) = mach
            .iter()
            .find(|m| !known.iter().any(|k| (*k - **m).abs() <= 1e-9))
        {
            return Err(Problem::invalid_field(
                "mach",
                format!("{m}: the data have samples only at Mach {known:?}"),
            ));
        }
    }
    Ok(())
}
