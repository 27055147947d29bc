//! Held-out error: leave interior frequencies out, refit with the same options, measure the
//! relative error ‖Ĥ(iωᵢ) − H(iωᵢ)‖_F / ‖H(iωᵢ)‖_F at them (issue 8's definition), worst over i.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

use faer::{c64, Mat};

use crate::numerics::models::data::Response;
use crate::numerics::models::evaluate::Evaluator;
use crate::numerics::models::metrics::relative_errors;
pub use crate::numerics::models::quality::{HeldOut, Scheme};
use crate::numerics::monitor::check_cancelled;
use crate::numerics::{Error, Monitor};

/// Up to this many interior frequencies every one is left out in turn (exactly issue 8's
/// figures); above, `FOLDS` interleaved folds, so that the cost stays that of ten refits.
pub const LEAVE_ONE_OUT_LIMIT: usize = 40;
/// Ten folds: the usual choice of cross-validation (Hastie, Tibshirani & Friedman §7.10).
pub const FOLDS: usize = 10;

/// The scheme for `n` frequencies: the first and last are never left out (the fit would have
/// to extrapolate), so there are n − 2 interior ones.
pub fn scheme_for(n: usize) -> Option<Scheme> {
    let interior = n.saturating_sub(2);
    if interior == 0 {
        None
    } else if interior <= LEAVE_ONE_OUT_LIMIT {
        Some(Scheme::LeaveOneOut)
    } else {
        Some(Scheme::Interleaved { folds: FOLDS })
    }
}

/// A fit the held-out error refits: from a sample set to a model to evaluate.
pub type Refit<'a> = dyn Fn(&Response) -> Result<Evaluator, Error> + Sync + 'a;
/// A fit that yields several models at once (the stages of one fit), each measured on its own;
/// a stage a refit could not make is None.
pub type Refits<'a> = dyn Fn(&Response) -> Result<Vec<Option<Evaluator>>, Error> + Sync + 'a;

/// Refits `fit` on each fold's complement and measures it at the fold, the folds spread over
/// the machine's cores. None when the data have no interior frequency.
pub fn held_out_error(
    response: &Response,
    fit: &Refit<'_>,
    monitor: &dyn Monitor,
) -> Result<Option<HeldOut>, Error> {
    let refits =
        |kept: &Response| -> Result<Vec<Option<Evaluator>>, Error> { Ok(vec![Some(fit(kept)?)]) };
    Ok(held_out_errors(response, &refits, 1, monitor)?.and_then(|mut all| all.pop().flatten()))
}

/// The held-out error of each of the `count` models `fit` yields, from the same refits: None
/// for a model some fold could not make.
pub fn held_out_errors(
    response: &Response,
    fit: &Refits<'_>,
    count: usize,
    monitor: &dyn Monitor,
) -> Result<Option<Vec<Option<HeldOut>>>, Error> {
    Ok(
        match held_out_errors_unless(response, fit, count, &|_| false, monitor)? {
            Some(Ok(all)) => Some(all),
            Some(Err(_)) | None => None,
        },
    )
}

/// What the folds refitted so far measured of each model: its worst error and the sum of its
/// errors over the points left out so far (None for a model one of them could not make).
#[derive(Debug, Clone)]
pub struct Partial {
    pub worst: Vec<Option<f64>>,
    pub sum: Vec<Option<f64>>,
    /// points left out so far, and in all folds
    pub points: usize,
    pub total_points: usize,
}

/// The held-out errors of every model (`Ok`), or what the folds refitted before they were
/// abandoned measured (`Err`).
pub type Outcome = Result<Vec<Option<HeldOut>>, Partial>;

/// `held_out_errors`, abandoned as soon as `abandon` says of the folds refitted so far that
/// the rest cannot matter (a size of a sweep that already loses): then what they measured,
/// as `Err`. The folds run in parallel, so how many are done when it stops may vary; whether
/// it stops is for `abandon` to make certain.
pub fn held_out_errors_unless(
    response: &Response,
    fit: &Refits<'_>,
    count: usize,
    abandon: &(dyn Fn(&Partial) -> bool + Sync),
    monitor: &dyn Monitor,
) -> Result<Option<Outcome>, Error> {
    let Some(scheme) = scheme_for(response.omegas.len()) else {
        return Ok(None);
    };
    let interior = interior_by_frequency(&response.omegas);
    let folds: Vec<Vec<usize>> = match scheme {
        // scheme_for gives frequency schemes only; leave-one-Mach-out is the parametric one
        Scheme::LeaveOneOut | Scheme::LeaveOneMachOut => {
            interior.iter().map(|&k| vec![k]).collect()
        }
        Scheme::Interleaved { folds } => (0..folds)
            .map(|f| interior.iter().skip(f).step_by(folds).copied().collect())
            .filter(|fold: &Vec<usize>| !fold.is_empty())
            .collect(),
    };
    let total_points: usize = folds.iter().map(Vec::len).sum();
    // per fold, per model: the relative errors at the left-out frequencies
    type FoldErrors = Vec<Option<Vec<f64>>>;
    let one_fold = |fold: &Vec<usize>| -> Result<FoldErrors, Error> {
        check_cancelled(monitor)?;
        let (kept, left_out) = split(response, fold);
        let models = fit(&kept)?;
        (0..count)
            .map(|m| match models.get(m) {
                Some(Some(model)) => {
                    let predicted = model.eval_imaginary_axis(&left_out.omegas)?;
                    Ok(Some(relative_errors(&left_out.values, &predicted)?))
                }
                _ => Ok(None),
            })
            .collect()
    };
    let partial_of = |done: &[FoldErrors]| -> Partial {
        let mut partial = Partial {
            worst: vec![Some(0.0); count],
            sum: vec![Some(0.0); count],
            points: 0,
            total_points,
        };
        for fold in done {
            partial.points += fold.iter().flatten().map(Vec::len).next().unwrap_or(0);
            for (m, errors) in fold.iter().enumerate() {
                match errors {
                    Some(errors) => {
                        if let (Some(w), Some(s)) = (&mut partial.worst[m], &mut partial.sum[m]) {
                            *w = errors.iter().copied().fold(*w, f64::max);
                            *s += errors.iter().sum::<f64>();
                        }
                    }
                    None => (partial.worst[m], partial.sum[m]) = (None, None),
                }
            }
        }
        partial
    };
    let done: Mutex<Vec<FoldErrors>> = Mutex::new(Vec::new());
    let stop = AtomicBool::new(false);
    let total_threads = crate::numerics::threads::budget();
    let threads = total_threads.min(folds.len()).max(1);
    // each fold thread's own parallel parts (a fit's starts) share the rest of the budget
    let share = (total_threads / threads).max(1);
    let chunk = folds.len().div_ceil(threads);
    let per_thread: Vec<Result<Vec<(usize, FoldErrors)>, Error>> = std::thread::scope(|scope| {
        let (done, stop, one_fold, partial_of) = (&done, &stop, &one_fold, &partial_of);
        let handles: Vec<_> = folds
            .chunks(chunk)
            .enumerate()
            .map(|(c, part)| {
                scope.spawn(move || {
                    crate::numerics::threads::with_budget(share, || {
                        let mut mine = Vec::with_capacity(part.len());
                        for (n, fold) in part.iter().enumerate() {
                            if stop.load(Ordering::Relaxed) {
                                break;
                            }
                            let errors = one_fold(fold)?;
                            let mut all = done.lock().unwrap_or_else(|p| p.into_inner());
                            all.push(errors.clone());
                            if abandon(&partial_of(&all)) {
                                stop.store(true, Ordering::Relaxed);
                            }
                            drop(all);
                            mine.push((c * chunk + n, errors));
                        }
                        Ok(mine)
                    })
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or(Err(Error::NoConvergence("a held-out refit (it panicked)")))
            })
            .collect()
    });
    let mut by_fold: Vec<(usize, FoldErrors)> = Vec::with_capacity(folds.len());
    for part in per_thread {
        by_fold.extend(part?);
    }
    if stop.load(Ordering::Relaxed) {
        let done = done.into_inner().unwrap_or_else(|p| p.into_inner());
        return Ok(Some(Err(partial_of(&done))));
    }
    by_fold.sort_by_key(|(n, _)| *n);
    let summary = (0..count)
        .map(|m| {
            let errors: Option<Vec<f64>> = by_fold
                .iter()
                .map(|(_, fold)| fold[m].clone())
                .collect::<Option<Vec<Vec<f64>>>>()
                .map(|e| e.concat());
            errors.map(|e| summarize(&e, scheme, folds.len()))
        })
        .collect();
    Ok(Some(Ok(summary)))
}

fn summarize(errors: &[f64], scheme: Scheme, refits: usize) -> HeldOut {
    let worst = errors.iter().copied().fold(0.0, f64::max);
    let n = errors.len().max(1) as f64;
    let mean = errors.iter().sum::<f64>() / n;
    let variance = errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    HeldOut {
        error: worst,
        mean,
        standard_error: (variance / n).sqrt(),
        scheme,
        refits,
        points: errors.len(),
        refinement: None,
        alternatives: Vec::new(),
    }
}

/// Indices of all but the lowest and highest frequency, in increasing frequency.
fn interior_by_frequency(omegas: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..omegas.len()).collect();
    order.sort_by(|&a, &b| omegas[a].total_cmp(&omegas[b]));
    if order.len() < 2 {
        return Vec::new();
    }
    order[1..order.len() - 1].to_vec()
}

fn split(response: &Response, fold: &[usize]) -> (Response, Response) {
    let pick = |keep: &dyn Fn(usize) -> bool| -> Response {
        let idx: Vec<usize> = (0..response.omegas.len()).filter(|&k| keep(k)).collect();
        Response {
            omegas: idx.iter().map(|&k| response.omegas[k]).collect(),
            values: idx
                .iter()
                .map(|&k| response.values[k].clone())
                .collect::<Vec<Mat<c64>>>(),
        }
    };
    (pick(&|k| !fold.contains(&k)), pick(&|k| fold.contains(&k)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::models::pole_residue::{PoleResidue, RealTerm};
    use crate::numerics::NoMonitor;

    /// A "fit" that always returns 1/(s + 1) on data of 2/(s + 1): the relative error at
    /// every left-out point is exactly 1/2, the first and last frequency are never left out,
    /// and above the limit ten interleaved folds cover every interior frequency once.
    #[test]
    fn folds_and_the_error_they_measure() {
        let model = PoleResidue {
            real_terms: vec![RealTerm {
                pole: -1.0,
                c: Mat::from_fn(1, 1, |_, _| 1.0),
                b: Mat::from_fn(1, 1, |_, _| 1.0),
            }],
            pair_terms: vec![],
            d0: Mat::zeros(1, 1),
            d1: Mat::zeros(1, 1),
            d2: Mat::zeros(1, 1),
        };
        for n in [3, 12, 42, 100] {
            let omegas: Vec<f64> = (0..n).rev().map(|k| k as f64 * 0.1).collect();
            let values = omegas
                .iter()
                .map(|&w| Mat::from_fn(1, 1, |_, _| 2.0 / c64::new(1.0, w)))
                .collect();
            let response = Response { omegas, values };
            let seen = std::sync::Mutex::new(Vec::new());
            let fit = |kept: &Response| {
                seen.lock().unwrap().push(kept.omegas.len());
                Ok(Evaluator::from_pole_residue(&model))
            };
            let held = held_out_error(&response, &fit, &NoMonitor)
                .unwrap()
                .unwrap();
            assert!((held.error - 0.5).abs() < 1e-14 && (held.mean - 0.5).abs() < 1e-14);
            assert_eq!(held.points, n - 2);
            let expected_refits = if n - 2 <= LEAVE_ONE_OUT_LIMIT {
                n - 2
            } else {
                FOLDS
            };
            assert_eq!(held.refits, expected_refits);
            assert_eq!(
                seen.lock().unwrap().iter().sum::<usize>(),
                held.refits * n - (n - 2)
            );
        }
    }

    /// Several models from the same refits: on data of 2/(s + 1), the models g/(s + 1) have
    /// the relative error |g − 2|/2 at every frequency, whatever is left out; a model one fold
    /// cannot make has no held-out error.
    #[test]
    fn several_models_from_the_same_refits() {
        let gain = |g: f64| {
            Evaluator::from_pole_residue(&PoleResidue {
                real_terms: vec![RealTerm {
                    pole: -1.0,
                    c: Mat::from_fn(1, 1, |_, _| g),
                    b: Mat::from_fn(1, 1, |_, _| 1.0),
                }],
                pair_terms: vec![],
                d0: Mat::zeros(1, 1),
                d1: Mat::zeros(1, 1),
                d2: Mat::zeros(1, 1),
            })
        };
        let omegas: Vec<f64> = (0..9).map(|k| k as f64 * 0.25).collect();
        let values = omegas
            .iter()
            .map(|&w| Mat::from_fn(1, 1, |_, _| 2.0 / c64::new(1.0, w)))
            .collect();
        let response = Response { omegas, values };
        let refits = |kept: &Response| -> Result<Vec<Option<Evaluator>>, Error> {
            // the fold that leaves out ω = 1 cannot make the third model
            let third = kept.omegas.contains(&1.0).then(|| gain(2.5));
            Ok(vec![Some(gain(1.0)), Some(gain(1.8)), third])
        };
        let all = held_out_errors(&response, &refits, 3, &NoMonitor)
            .unwrap()
            .unwrap();
        assert_eq!(all.len(), 3);
        let first = all[0].as_ref().unwrap();
        let second = all[1].as_ref().unwrap();
        assert!((first.error - 0.5).abs() < 1e-14 && (second.error - 0.1).abs() < 1e-14);
        assert_eq!((first.points, second.points), (7, 7));
        assert!(all[2].is_none());
    }
}
