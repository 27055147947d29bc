//! Progress reporting and cancellation: the engine calls a monitor at its checkpoints.

use crate::numerics::Error;

/// Receives progress (0..=1) and the name of the stage being worked on, and is asked at every
/// checkpoint whether to stop.
pub trait Monitor: Sync {
    fn progress(&self, fraction: f64);
    fn is_cancelled(&self) -> bool;
    /// A new stage begins ("pencil", "singular values", "ODE form", …).
    fn stage(&self, _name: &'static str) {}
}

/// A monitor that ignores progress and never cancels.
pub struct NoMonitor;

impl Monitor for NoMonitor {
    fn progress(&self, _fraction: f64) {}
    fn is_cancelled(&self) -> bool {
        false
    }
}

/// Report progress and stop with `Error::Cancelled` if the caller asked for it.
pub fn checkpoint(monitor: &dyn Monitor, fraction: f64) -> Result<(), Error> {
    if monitor.is_cancelled() {
        return Err(Error::Cancelled);
    }
    monitor.progress(fraction.clamp(0.0, 1.0));
    Ok(())
}

/// A checkpoint that also starts the named stage.
pub fn begin_stage(monitor: &dyn Monitor, name: &'static str, fraction: f64) -> Result<(), Error> {
    monitor.stage(name);
    checkpoint(monitor, fraction)
}

/// Inside a long loop: stop with `Error::Cancelled` if the caller asked for it, without
/// reporting progress.
pub fn check_cancelled(monitor: &dyn Monitor) -> Result<(), Error> {
    if monitor.is_cancelled() {
        return Err(Error::Cancelled);
    }
    Ok(())
}

/// Passes the caller's cancellation through to a step whose own progress would not fit the
/// caller's bar (a start computed inside a larger fit).
pub struct CancelOnly<'a>(pub &'a dyn Monitor);

impl Monitor for CancelOnly<'_> {
    fn progress(&self, _fraction: f64) {}
    fn is_cancelled(&self) -> bool {
        self.0.is_cancelled()
    }
}
