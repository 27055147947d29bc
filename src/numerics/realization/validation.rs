//! Held-out error: leave interior frequencies out, refit with the same options, measure the
//! relative error ‖Ĥ(iωᵢ) − H(iωᵢ)‖_F / ‖H(iωᵢ)‖_F at them (issue 8's definition), worst over i.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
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
    // the folds most likely to settle an abandonment first, each thread taking the next one
    // when it is free: the order changes when a refit is made, never what it measures
    let order = hardest_first(response, &folds);
    let next = AtomicUsize::new(0);
    let total_threads = crate::numerics::threads::budget();
    let threads = total_threads.min(folds.len()).max(1);
    // each fold thread's own parallel parts (a fit's starts) share the rest of the budget
    let share = (total_threads / threads).max(1);
    let per_thread: Vec<Result<Vec<(usize, FoldErrors)>, Error>> = std::thread::scope(|scope| {
        let (done, stop, one_fold, partial_of) = (&done, &stop, &one_fold, &partial_of);
        let (order, next, folds) = (&order, &next, &folds);
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(move || {
                    crate::numerics::threads::with_budget(share, || {
                        let mut mine = Vec::new();
                        while !stop.load(Ordering::Relaxed) {
                            let Some(&f) = order.get(next.fetch_add(1, Ordering::Relaxed)) else {
                                break;
                            };
                            let errors = one_fold(&folds[f])?;
                            let mut all = done.lock().unwrap_or_else(|p| p.into_inner());
                            all.push(errors.clone());
                            if abandon(&partial_of(&all)) {
                                stop.store(true, Ordering::Relaxed);
                            }
                            drop(all);
                            mine.push((f, errors));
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

/// The folds' indices, those whose points the data's neighbours predict worst first: the
/// relative error ‖H_k − L_k‖_F/‖H_k‖_F of the straight line L_k in ω through the samples
/// on either side of k, the worst over the fold's points. Where a straight line predicts badly
/// a refit without the point usually does too, so an abandonment (`held_out_errors_unless`),
/// which waits for an error above a bound, is settled by the first refits.
fn hardest_first(response: &Response, folds: &[Vec<usize>]) -> Vec<usize> {
    let mut by_frequency: Vec<usize> = (0..response.omegas.len()).collect();
    by_frequency.sort_by(|&a, &b| response.omegas[a].total_cmp(&response.omegas[b]));
    let mut difficulty = vec![0.0; response.omegas.len()];
    for window in by_frequency.windows(3) {
        let (lo, k, hi) = (window[0], window[1], window[2]);
        let (w_lo, w, w_hi) = (response.omegas[lo], response.omegas[k], response.omegas[hi]);
        let t = if w_hi > w_lo {
            (w - w_lo) / (w_hi - w_lo)
        } else {
            0.5
        };
        let (h_lo, h, h_hi) = (
            &response.values[lo],
            &response.values[k],
            &response.values[hi],
        );
        let line = h_lo + (h_hi - h_lo) * faer::Scale(c64::new(t, 0.0));
        let scale = h.norm_l2();
        difficulty[k] = if scale > 0.0 {
            (h - line).norm_l2() / scale
        } else {
            (h - line).norm_l2()
        };
    }
    let worst = |fold: &Vec<usize>| fold.iter().map(|&k| difficulty[k]).fold(0.0, f64::max);
    let mut order: Vec<usize> = (0..folds.len()).collect();
    order.sort_by(|&a, &b| worst(&folds[b]).total_cmp(&worst(&folds[a])));
    order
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

    /// g/(s + 1)
    fn first_order(g: f64) -> PoleResidue {
        PoleResidue {
            real_terms: vec![RealTerm {
                pole: -1.0,
                c: Mat::from_fn(1, 1, |_, _| g),
                b: Mat::from_fn(1, 1, |_, _| 1.0),
            }],
            pair_terms: vec![],
            d0: Mat::zeros(1, 1),
            d1: Mat::zeros(1, 1),
            d2: Mat::zeros(1, 1),
        }
    }

    /// A "fit" that always returns 1/(s + 1) on data of 2/(s + 1): the relative error at
    /// every left-out point is exactly 1/2, the first and last frequency are never left out,
    /// and above the limit ten interleaved folds cover every interior frequency once.
    #[test]
    fn folds_and_the_error_they_measure() {
        let model = first_order(1.0);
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
        let gain = |g: f64| Evaluator::from_pole_residue(&first_order(g));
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

    /// Data of 1/(s + 1) at 12 frequencies but for a bump (1.5 times the value) at the fifth:
    /// the straight line through its neighbours misses it by a third of its value, theirs by a
    /// quarter (and the others by less than a percent), so its fold is refitted first, and an
    /// abandonment waiting for an error above 0.3 stops after that one refit. Without the
    /// abandonment every fold is refitted once, whatever the order.
    #[test]
    fn the_fold_the_neighbours_predict_worst_is_refitted_first() {
        let bump = 4;
        let omegas: Vec<f64> = (0..12).map(|k| 0.1 * k as f64).collect();
        let values = omegas
            .iter()
            .enumerate()
            .map(|(k, &w)| {
                let gain = if k == bump { 1.5 } else { 1.0 };
                Mat::from_fn(1, 1, |_, _| gain / c64::new(1.0, w))
            })
            .collect();
        let response = Response { omegas, values };
        let folds: Vec<Vec<usize>> = (1..11).map(|k| vec![k]).collect();
        let order = hardest_first(&response, &folds);
        assert_eq!(folds[order[0]], vec![bump]);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..folds.len()).collect::<Vec<_>>());

        let model = first_order(1.0);
        let refits_made = std::sync::atomic::AtomicUsize::new(0);
        let refits = |_: &Response| -> Result<Vec<Option<Evaluator>>, Error> {
            refits_made.fetch_add(1, Ordering::Relaxed);
            Ok(vec![Some(Evaluator::from_pole_residue(&model))])
        };
        // the model misses the bump by 1/3 of its value and the other points not at all
        let above = |partial: &Partial| partial.worst[0].is_some_and(|w| w > 0.3);
        let outcome = crate::numerics::threads::with_budget(1, || {
            held_out_errors_unless(&response, &refits, 1, &above, &NoMonitor)
        });
        let Some(Err(partial)) = outcome.unwrap() else {
            panic!("the bump's fold settles the abandonment");
        };
        assert_eq!(refits_made.load(Ordering::Relaxed), 1);
        assert!((partial.worst[0].unwrap() - 1.0 / 3.0).abs() < 1e-14);
        let all = held_out_errors(&response, &refits, 1, &NoMonitor)
            .unwrap()
            .unwrap();
        assert_eq!(refits_made.load(Ordering::Relaxed), 1 + folds.len());
        assert!((all[0].as_ref().unwrap().error - 1.0 / 3.0).abs() < 1e-14);
    }
}
