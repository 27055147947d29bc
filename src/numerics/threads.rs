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
}
