//! The `realize` job for one non-parametric sample set: the data checks, then the model the
//! selection (`model_selection`) chooses among the fits.

use crate::numerics::models::data::Response;
use crate::numerics::realization::model_selection::realize_selected;
use crate::numerics::realization::options::{RealizeOptions, RealizedModel};
use crate::numerics::{Error, FrequencyData, Monitor};

/// Realizes a non-parametric data set.
pub fn realize(
    data: &FrequencyData,
    options: &RealizeOptions,
    monitor: &dyn Monitor,
) -> Result<RealizedModel, Error> {
    options.check()?;
    if data.is_parametric() {
        return Err(Error::option(
            "parametric",
            "a parametric data set needs the `parametric` option",
        ));
    }
    let mut model = realize_selected(&Response::from_data(data, 0), options, monitor)?;
    model.quality.warnings.extend(data.warnings.iter().cloned());
    Ok(model)
}
