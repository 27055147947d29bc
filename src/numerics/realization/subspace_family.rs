//! The subspace family's entry (paper 001 §III.A, §IV, §V, §VI.A): the checks of the imposed
//! poles, McKelvey's observability step, then A and C by the chosen member, B and D last.

use crate::numerics::models::data::Response;
use crate::numerics::monitor::{check_cancelled, Monitor};
use crate::numerics::realization::subspace::{
    finish, observability, real_states, unpaired, upper_half, SubspaceFit, SubspaceMethod,
    SubspaceOptions,
};
use crate::numerics::realization::{sidort, sidpev, stable_subspace};
use crate::numerics::Error;

/// Identifies a model of the chosen method from one response.
pub fn identify(
    response: &Response,
    options: &SubspaceOptions,
    monitor: &dyn Monitor,
) -> Result<SubspaceFit, Error> {
    check_imposed(options)?;
    let observed = observability(response, options, monitor)?;
    check_cancelled(monitor)?;
    let (a, c) = match options.method {
        SubspaceMethod::Subspace => observed.unconstrained()?,
        SubspaceMethod::Stable => stable_subspace::state_and_output(&observed, monitor)?,
        SubspaceMethod::Sidort => sidort::state_and_output(&observed, options)?,
        SubspaceMethod::Sidpev => sidpev::state_and_output(&observed, options, monitor)?,
    };
    check_cancelled(monitor)?;
    finish(response, a, c, observed.singular_values)
}

fn check_imposed(options: &SubspaceOptions) -> Result<(), Error> {
    if !options.method.imposes_poles() && !options.imposed.is_empty() {
        return Err(Error::option(
            "imposed_poles",
            "goes with \"method\": \"sidort\" or \"sidpev\"",
        ));
    }
    if options
        .imposed
        .iter()
        .any(|p| !(p.re.is_finite() && p.im.is_finite()))
    {
        return Err(Error::option("imposed_poles", "every pole must be finite"));
    }
    if let Some(p) = unpaired(&options.imposed) {
        return Err(Error::option(
            "imposed_poles",
            format!(
                "{} {:+}i is given without its conjugate while other pairs are given both \
                 ways: a real model has both or, given once, each pole stands for its pair",
                p.re, p.im
            ),
        ));
    }
    let states = real_states(&upper_half(&options.imposed));
    match options.order {
        Some(order) if states > order => Err(Error::option(
            "imposed_poles",
            format!("{states} imposed states (a pair takes two) on a model of order {order}"),
        )),
        _ => Ok(()),
    }
}
