//! Sampled frequency responses: the engine's input type (API.md, datasets; paper 000 eqs. 4 and 9).

use faer::{c64, Mat};

use crate::numerics::Error;

/// What the numbers in `frequencies` are, and so which complex variable a model lives in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrequencyUnit {
    /// f in Hz: s = 2πi·f, model in seconds.
    Hz,
    /// ω in rad/s: s = i·ω.
    RadPerS,
    /// reduced frequency k: s̄ = i·k, model in reduced time.
    Reduced,
}

impl FrequencyUnit {
    pub fn as_str(self) -> &'static str {
        match self {
            FrequencyUnit::Hz => "hz",
            FrequencyUnit::RadPerS => "rad/s",
            FrequencyUnit::Reduced => "reduced",
        }
    }

    pub fn parse(text: &str) -> Option<Self> {
        match text {
            "hz" => Some(FrequencyUnit::Hz),
            "rad/s" => Some(FrequencyUnit::RadPerS),
            "reduced" => Some(FrequencyUnit::Reduced),
            _ => None,
        }
    }

    /// Imaginary part of the sample point s = i·(this) for a frequency in this unit.
    pub fn angular(self, frequency: f64) -> f64 {
        match self {
            FrequencyUnit::Hz => std::f64::consts::TAU * frequency,
            FrequencyUnit::RadPerS | FrequencyUnit::Reduced => frequency,
        }
    }

    /// Factor that converts a frequency in `self` to one in `target`, when both are physical.
    pub fn conversion_to(self, target: FrequencyUnit) -> Option<f64> {
        use FrequencyUnit::*;
        match (self, target) {
            (a, b) if a == b => Some(1.0),
            (Hz, RadPerS) => Some(std::f64::consts::TAU),
            (RadPerS, Hz) => Some(1.0 / std::f64::consts::TAU),
            _ => None,
        }
    }
}

/// One transfer-matrix sample set: `values[k]` is H(s_k), n_y × n_u.
#[derive(Debug, Clone)]
pub struct Sample {
    pub mach: Option<f64>,
    pub values: Vec<Mat<c64>>,
}

/// Validated frequency data: strictly increasing non-negative frequencies, equal shapes.
#[derive(Debug, Clone)]
pub struct FrequencyData {
    pub unit: FrequencyUnit,
    pub frequencies: Vec<f64>,
    pub samples: Vec<Sample>,
    /// what was changed in the data to make it usable, in words (reported in the quality)
    pub warnings: Vec<String>,
}

/// The response of a real system at s = 0 is real. An imaginary part there up to this fraction
/// of the sample's largest |H| is rounding of the solver that produced it (about √ε: one half
/// of double precision's digits) and is set to zero; a larger one is an error in the data.
pub const REAL_AT_ZERO_TOLERANCE: f64 = 1.5e-8;

/// For each sample, the largest |Im H(0)| relative to the sample's largest |H|, if any
/// frequency is 0; None when the data have no s = 0 point.
pub fn imaginary_at_zero(frequencies: &[f64], values: &[Mat<c64>]) -> Option<f64> {
    let k = frequencies.iter().position(|&f| f == 0.0)?;
    let largest = values
        .iter()
        .flat_map(|h| {
            (0..h.ncols()).flat_map(move |j| (0..h.nrows()).map(move |i| h[(i, j)].norm()))
        })
        .fold(0.0f64, f64::max);
    let h = &values[k];
    let imaginary = (0..h.ncols())
        .flat_map(|j| (0..h.nrows()).map(move |i| h[(i, j)].im.abs()))
        .fold(0.0f64, f64::max);
    Some(if largest > 0.0 {
        imaginary / largest
    } else {
        0.0
    })
}

impl FrequencyData {
    /// Checks the invariants the engine relies on (the contract layer reports field paths;
    /// this is the engine's own guard for callers that build data in code).
    pub fn new(
        unit: FrequencyUnit,
        frequencies: Vec<f64>,
        samples: Vec<Sample>,
    ) -> Result<Self, Error> {
        if frequencies.len() < 2 {
            return Err(Error::InvalidData(
                "at least 2 frequencies are needed".into(),
            ));
        }
        let increasing = frequencies.windows(2).all(|w| w[1] > w[0]);
        if !increasing || frequencies[0] < 0.0 || frequencies.iter().any(|f| !f.is_finite()) {
            return Err(Error::InvalidData(
                "frequencies must be finite, non-negative and strictly increasing".into(),
            ));
        }
        let first = samples
            .first()
            .ok_or_else(|| Error::InvalidData("no samples".into()))?;
        let shape = first
            .values
            .first()
            .map(|m| (m.nrows(), m.ncols()))
            .unwrap_or((0, 0));
        if shape.0 == 0 || shape.1 == 0 {
            return Err(Error::InvalidData("empty transfer matrices".into()));
        }
        for sample in &samples {
            if sample.values.len() != frequencies.len()
                || sample
                    .values
                    .iter()
                    .any(|m| (m.nrows(), m.ncols()) != shape)
            {
                return Err(Error::InvalidData("sample shapes differ".into()));
            }
        }
        let mut samples = samples;
        let mut warnings = Vec::new();
        for (index, sample) in samples.iter_mut().enumerate() {
            if let Some(warning) = make_real_at_zero(&frequencies, sample, index)? {
                warnings.push(warning);
            }
        }
        Ok(FrequencyData {
            unit,
            frequencies,
            samples,
            warnings,
        })
    }

    pub fn n_outputs(&self) -> usize {
        self.samples[0].values[0].nrows()
    }

    /// Values in the data: n_f · n_y · n_u per sample.
    pub fn points(&self) -> usize {
        self.frequencies.len() * self.n_outputs() * self.n_inputs() * self.samples.len()
    }

    pub fn n_inputs(&self) -> usize {
        self.samples[0].values[0].ncols()
    }

    /// ω_k = Im s_k in the model's variable.
    pub fn angular_frequencies(&self) -> Vec<f64> {
        self.frequencies
            .iter()
            .map(|&f| self.unit.angular(f))
            .collect()
    }

    pub fn is_parametric(&self) -> bool {
        self.samples.len() > 1 || self.samples[0].mach.is_some()
    }
}

/// Zeroes a rounding-size imaginary part at s = 0 (saying so), refuses a larger one.
fn make_real_at_zero(
    frequencies: &[f64],
    sample: &mut Sample,
    index: usize,
) -> Result<Option<String>, Error> {
    let Some(relative) = imaginary_at_zero(frequencies, &sample.values) else {
        return Ok(None);
    };
    if relative > REAL_AT_ZERO_TOLERANCE {
        return Err(Error::InvalidData(format!(
            "sample {index}: the response at s = 0 has an imaginary part of {relative:.1e} of \
             the largest |H|; a real system's response there is real"
        )));
    }
    if relative == 0.0 {
        return Ok(None);
    }
    if let Some(k) = frequencies.iter().position(|&f| f == 0.0) {
        let h = &mut sample.values[k];
        for j in 0..h.ncols() {
            for i in 0..h.nrows() {
                h[(i, j)].im = 0.0;
            }
        }
    }
    Ok(Some(format!(
        "sample {index}: an imaginary part of {relative:.1e} of the largest |H| at s = 0 was set \
         to zero (a real system's response there is real)"
    )))
}

/// Non-parametric response on the imaginary axis: H(i·ω_k) for increasing ω_k ≥ 0.
#[derive(Debug, Clone)]
pub struct Response {
    pub omegas: Vec<f64>,
    pub values: Vec<Mat<c64>>,
}

impl Response {
    pub fn from_data(data: &FrequencyData, sample: usize) -> Self {
        Response {
            omegas: data.angular_frequencies(),
            values: data.samples[sample].values.clone(),
        }
    }

    pub fn n_outputs(&self) -> usize {
        self.values[0].nrows()
    }

    pub fn n_inputs(&self) -> usize {
        self.values[0].ncols()
    }
}
