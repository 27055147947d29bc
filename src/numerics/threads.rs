//! How many threads the engine's own parallel parts (the held-out refits of model selection)
//! may use on the calling thread: every core by default, as on a desk; the service sets a
//! budget per job (`jobs.threads_per_job`) so that its workers bound the cores jobs take.

use std::cell::Cell;

thread_local! {
    static BUDGET: Cell<Option<usize>> = const { Cell::new(None) };
}

/// The threads the calling thread's engine work may use.
pub fn budget() -> usize {
    BUDGET
        .with(Cell::get)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1)
}

/// faer's products and factorizations run on the calling thread. The engine's parallel parts
/// are its own (the held-out refits, the service's workers), and on the small matrices of a fit
/// faer's thread pool costs more than it gives: the default realize of a 12-frequency 4 × 4
/// wing set took 40 s with it and 20 s without on 2 cores, the same model (most of the
/// difference was threads yielding and waking). Every engine entry point (`numerics::jobs`)
/// and the service call this; it is a store to one atomic.
pub fn sequential_kernels() {
    faer::set_global_parallelism(faer::Par::Seq);
}

/// Runs `work` with at most `threads` threads for its parallel parts, then restores the
/// previous budget.
pub fn with_budget<R>(threads: usize, work: impl FnOnce() -> R) -> R {
    let previous = BUDGET.with(|b| b.replace(Some(threads.max(1))));
    struct Restore(Option<usize>);
    impl Drop for Restore {
        fn drop(&mut self) {
            BUDGET.with(|b| b.set(self.0));
        }
    }
    let _restore = Restore(previous);
    work()
}

/// `f` of every item, in order, the items shared out in contiguous chunks over at most
/// `budget()` scoped threads, each of which gets an equal share of the budget for its own
/// parallel parts (a thread spawned here would otherwise see every core again). A panic in `f`
/// is the `panicked` value for the items of its chunk.
pub fn map_parallel<T: Sync, R: Send>(
    items: &[T],
    f: impl Fn(&T) -> R + Sync,
    panicked: impl Fn() -> R + Sync,
) -> Vec<R> {
    let total = budget();
    let threads = total.min(items.len()).max(1);
    if threads == 1 {
        return items.iter().map(f).collect();
    }
    let share = (total / threads).max(1);
    let chunk = items.len().div_ceil(threads);
    let (f, panicked) = (&f, &panicked);
    std::thread::scope(|scope| {
        let handles: Vec<_> = items
            .chunks(chunk)
            .map(|part| {
                let len = part.len();
                (
                    len,
                    scope.spawn(move || with_budget(share, || part.iter().map(f).collect())),
                )
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|(len, h)| {
                h.join()
                    .unwrap_or_else(|_| (0..len).map(|_| panicked()).collect::<Vec<R>>())
            })
            .collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_budget_holds_inside_and_is_restored_after() {
        let outside = budget();
        assert!(outside >= 1);
        assert_eq!(with_budget(1, budget), 1);
        assert_eq!(with_budget(3, || with_budget(0, budget)), 1);
        assert_eq!(budget(), outside);
    }

    /// In order, every item once, on at most the budget's threads, each with its share; a
    /// panicking item gives the fallback for its chunk.
    #[test]
    fn map_parallel_keeps_the_order_and_shares_the_budget() {
        let items: Vec<usize> = (0..7).collect();
        let squares = with_budget(2, || {
            map_parallel(&items, |&k| (k * k, budget()), || (0, 0))
        });
        assert_eq!(
            squares.iter().map(|s| s.0).collect::<Vec<_>>(),
            vec![0, 1, 4, 9, 16, 25, 36]
        );
        assert!(squares.iter().all(|s| s.1 == 1));
        let alone = with_budget(1, || map_parallel(&items, |_| budget(), || 0));
        assert_eq!(alone, vec![1; 7]);
        let broken = with_budget(2, || {
            map_parallel(
                &items,
                |&k| if k == 6 { panic!("item 6") } else { k as i64 },
                || -1,
            )
        });
        assert_eq!(broken, vec![0, 1, 2, 3, -1, -1, -1]);
    }
}
