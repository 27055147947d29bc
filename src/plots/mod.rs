//! SVG pictures of a model (issue 13 item 3): Bode diagram, singular values over frequency,
//! pole map, the Loewner singular-value decay, the relative error against the data, and for
//! a parametric model one entry's gain at several Mach numbers.
//!
//! The numbers come from the engine (`series`: evaluation and poles of model instances); the
//! files beside it only draw them, with plotters' SVG backend (text stays `<text>`, so no
//! font files are needed). The service (`GET /v1/models/{id}/plots/{kind}.svg`) and
//! `aerorom realize --plot DIR` both call [`render`].
//!
//! What a test may count: every model curve is a `<polyline>` of stroke width 2 (grid lines
//! and axes have width 1), every data point and every pole a `<circle>`, and legend swatches
//! are `<rect>`s, so curves and points are told apart without knowing the layout.

mod bode;
mod chart;
mod error;
pub mod flutter;
mod mach_sweep;
mod options;
mod poles;
mod series;
mod sigma;
mod singular_values;

use crate::contract::model::{Realizations, StoredModel};
use crate::contract::Problem;
use crate::numerics::FrequencyData;

pub use options::{parse_options, PlotOptions};

/// The kinds of plot, by the name in the URL.
#[derive(Debug, Clone, Copy, PartialEq, Eq, utoipa::ToSchema)]
#[schema(rename_all = "kebab-case")]
pub enum PlotKind {
    Bode,
    Sigma,
    Poles,
    SingularValues,
    Error,
    MachSweep,
}

pub const KINDS: [PlotKind; 6] = [
    PlotKind::Bode,
    PlotKind::Sigma,
    PlotKind::Poles,
    PlotKind::SingularValues,
    PlotKind::Error,
    PlotKind::MachSweep,
];

impl PlotKind {
    pub fn parse(text: &str) -> Option<PlotKind> {
        KINDS.into_iter().find(|k| k.as_str() == text)
    }

    pub fn as_str(self) -> &'static str {
        match self {
            PlotKind::Bode => "bode",
            PlotKind::Sigma => "sigma",
            PlotKind::Poles => "poles",
            PlotKind::SingularValues => "singular-values",
            PlotKind::Error => "error",
            PlotKind::MachSweep => "mach-sweep",
        }
    }

    /// Whether the kind depends on one Mach number of a parametric model.
    pub fn needs_one_mach(self) -> bool {
        matches!(self, PlotKind::Bode | PlotKind::Sigma | PlotKind::Poles)
    }
}

/// What a plot is drawn from: the stored model and, when the model was realized from a
/// dataset that still exists, that dataset's samples.
pub struct Subject<'a> {
    pub model: &'a StoredModel,
    pub data: Option<&'a FrequencyData>,
    /// why `data` is None, in words, for the problem of a plot that needs it
    pub no_data: String,
}

impl Subject<'_> {
    pub fn is_parametric(&self) -> bool {
        matches!(self.model.realizations, Realizations::Parametric(_))
    }

    /// The Loewner order r the model was built with: the order of its descriptor
    /// realization (the truncated pencil), or of the projected local realizations.
    pub fn loewner_order(&self) -> Option<usize> {
        match &self.model.realizations {
            Realizations::StateSpace { descriptor, .. } => descriptor.as_ref().map(|d| d.n_states),
            Realizations::Parametric(p) => p.local.first().map(|l| l.n_states),
        }
    }
}

/// The SVG of one plot, or a problem naming the option (or `kind`) that prevents it.
pub fn render(kind: PlotKind, subject: &Subject, options: &PlotOptions) -> Result<String, Problem> {
    options::check(kind, subject, options)?;
    match kind {
        PlotKind::Bode => bode::draw(subject, options),
        PlotKind::Sigma => sigma::draw(subject, options),
        PlotKind::Poles => poles::draw(subject, options),
        PlotKind::SingularValues => singular_values::draw(subject),
        PlotKind::Error => error::draw(subject, options),
        PlotKind::MachSweep => mach_sweep::draw(subject, options),
    }
}

/// The kinds that apply to a subject without options (what `realize --plot` writes).
pub fn applicable(subject: &Subject) -> Vec<PlotKind> {
    KINDS
        .into_iter()
        .filter(|&k| options::applies(k, subject).is_ok())
        .collect()
}
