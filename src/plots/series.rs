//! The numbers the plots draw, all from the engine: the model evaluated on a frequency grid
//! (in the model's variable: s = iω, or z = e^{iωh}), its poles, singular values of the
//! response, the data at a Mach number, and the relative error against the data.

use faer::{c64, Mat};

use crate::contract::instance::Instance;
use crate::contract::Problem;
use crate::numerics::models::state_space::TimeDomain;
use crate::numerics::FrequencyUnit;
use crate::plots::Subject;

/// Points of a model curve over frequency.
pub const GRID_POINTS: usize = 400;

/// A Mach number within this of a dataset's sample Mach is that sample's.
const SAME_MACH: f64 = 1e-9;

/// The model at a Mach number (None for a non-parametric model).
pub fn instance(subject: &Subject, mach: Option<f64>) -> Result<Instance, Problem> {
    subject.model.instantiate(mach, None)
}

pub fn unit(subject: &Subject) -> FrequencyUnit {
    FrequencyUnit::parse(subject.model.frequency_unit()).unwrap_or(FrequencyUnit::RadPerS)
}

/// The Nyquist frequency π/h of a discrete-time model, in the model's frequency unit.
pub fn nyquist(time: TimeDomain, unit: FrequencyUnit) -> Option<f64> {
    time.sampling_time()
        .map(|h| std::f64::consts::PI / h / unit.angular(1.0))
}

/// `points` frequencies spaced evenly in log between lo and hi (both > 0).
pub fn log_grid(lo: f64, hi: f64, points: usize) -> Vec<f64> {
    let (a, b) = (lo.ln(), hi.ln());
    (0..points)
        .map(|k| (a + (b - a) * k as f64 / (points - 1) as f64).exp())
        .map(|f| f.clamp(lo, hi))
        .collect()
}

/// H at each frequency (in the model's unit); a frequency where the model is singular (a
/// pole on the axis) is left out rather than drawn as a spike to infinity.
pub fn responses(
    instance: &Instance,
    unit: FrequencyUnit,
    frequencies: &[f64],
) -> Vec<(f64, Mat<c64>)> {
    frequencies
        .iter()
        .filter_map(|&f| {
            instance
                .engine
                .response_at(unit.angular(f))
                .ok()
                .map(|h| (f, h))
        })
        .collect()
}

/// The frequency range a plot shows unless asked: the data's positive frequencies; without
/// data, a decade beyond the poles' natural frequencies on either side; for a discrete model
/// never beyond π/h.
pub fn default_range(instance: &Instance, unit: FrequencyUnit, data: Option<&[f64]>) -> (f64, f64) {
    let nyq = nyquist(instance.engine.time, unit);
    if let Some(freqs) = data {
        let positive: Vec<f64> = freqs.iter().copied().filter(|f| *f > 0.0).collect();
        if let (Some(&lo), Some(&hi)) = (positive.first(), positive.last()) {
            if hi > lo {
                return (lo, hi);
            }
        }
    }
    let scale = unit.angular(1.0);
    let natural: Vec<f64> = instance
        .engine
        .poles
        .iter()
        .map(|p| match instance.engine.time {
            TimeDomain::Continuous => p.norm(),
            TimeDomain::Discrete { sampling_time } => p.ln().norm() / sampling_time,
        })
        .map(|w| w / scale)
        .filter(|w| w.is_finite() && *w > 0.0)
        .collect();
    let lo = natural.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = natural.iter().copied().fold(0.0, f64::max);
    let (mut lo, mut hi) = if lo.is_finite() && hi > 0.0 {
        (lo / 10.0, hi * 10.0)
    } else {
        (1e-2, 1e2)
    };
    if let Some(n) = nyq {
        hi = hi.min(n);
        lo = lo.min(n * 1e-3);
    }
    if hi <= lo {
        lo = hi * 1e-3;
    }
    (lo, hi)
}

/// The dataset's frequencies and values at a Mach number (None for a non-parametric
/// dataset), converted to the model's unit; None when the data have no sample there.
pub fn data_at(subject: &Subject, mach: Option<f64>) -> Option<(Vec<f64>, Vec<Mat<c64>>)> {
    let data = subject.data?;
    let factor = data.unit.conversion_to(unit(subject))?;
    let sample = data.samples.iter().find(|s| match (s.mach, mach) {
        (None, None) => true,
        (Some(a), Some(b)) => (a - b).abs() <= SAME_MACH,
        _ => false,
    })?;
    let freqs = data.frequencies.iter().map(|f| f * factor).collect();
    Some((freqs, sample.values.clone()))
}

/// The Mach numbers of the dataset's samples.
pub fn data_machs(subject: &Subject) -> Vec<f64> {
    subject
        .data
        .map(|d| d.samples.iter().filter_map(|s| s.mach).collect())
        .unwrap_or_default()
}

pub fn gain_db(z: c64) -> f64 {
    20.0 * z.norm().log10()
}

/// Phases in degrees along a curve, unwrapped so that it does not jump by 360°.
pub fn unwrapped_phase(values: impl Iterator<Item = c64>) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for z in values {
        let mut p = z.arg().to_degrees();
        if let Some(&last) = out.last() {
            p += 360.0 * ((last - p) / 360.0).round();
        }
        out.push(p);
    }
    out
}

/// A phase in degrees shifted by whole turns to lie nearest `reference`.
pub fn phase_near(z: c64, reference: f64) -> f64 {
    let p = z.arg().to_degrees();
    p + 360.0 * ((reference - p) / 360.0).round()
}

/// Singular values of H, largest first (an empty list if the decomposition fails).
pub fn singular_values(h: &Mat<c64>) -> Vec<f64> {
    h.singular_values().unwrap_or_default()
}

/// ‖Ĥ − H‖_F / ‖H‖_F (‖Ĥ‖_F where H = 0).
pub fn relative_error(model: &Mat<c64>, data: &Mat<c64>) -> f64 {
    let diff = (model - data).norm_l2();
    let scale = data.norm_l2();
    if scale > 0.0 {
        diff / scale
    } else {
        model.norm_l2()
    }
}
