//! Concurrent requests for the same uncached instance compute it once (issue 12, item 5).
//!
//! The first caller of a key runs the computation; callers arriving meanwhile wait for its
//! result instead of starting their own. If the first caller is dropped (its client went away)
//! or fails, the next waiter computes in its place, so one bad or cancelled request cannot
//! fail the others. Once a flight has landed its entry is removed: later callers find the
//! result in the cache, not here.

use std::collections::HashMap;
use std::future::Future;
use std::hash::Hash;
use std::sync::{Arc, Mutex};

use tokio::sync::OnceCell;

pub struct SingleFlight<K, V> {
    flights: Mutex<HashMap<K, Arc<OnceCell<V>>>>,
}

impl<K: Eq + Hash + Clone, V: Clone> Default for SingleFlight<K, V> {
    fn default() -> Self {
        SingleFlight {
            flights: Mutex::new(HashMap::new()),
        }
    }
}

impl<K: Eq + Hash + Clone, V: Clone> SingleFlight<K, V> {
    /// The value of `key`: computed by `compute` unless a flight for the key is under way, in
    /// which case its value.
    pub async fn run<E, F, Fut>(&self, key: &K, compute: F) -> Result<V, E>
    where
        F: FnOnce() -> Fut,
        Fut: Future<Output = Result<V, E>>,
    {
        let cell = self
            .lock()
            .entry(key.clone())
            .or_insert_with(|| Arc::new(OnceCell::new()))
            .clone();
        // the entry leaves on every way out, a dropped (cancelled) caller's too
        let _leave = Leave {
            flights: self,
            key,
            cell: &cell,
        };
        cell.get_or_try_init(compute).await.cloned()
    }

    /// Keys with a flight under way.
    pub fn in_flight(&self) -> usize {
        self.lock().len()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HashMap<K, Arc<OnceCell<V>>>> {
        self.flights.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// Removes the key's entry when its flight has landed or when no other caller waits on it
/// (a failed or cancelled flight nobody else joined), so failing keys do not accumulate.
struct Leave<'a, K: Eq + Hash + Clone, V: Clone> {
    flights: &'a SingleFlight<K, V>,
    key: &'a K,
    cell: &'a Arc<OnceCell<V>>,
}

impl<K: Eq + Hash + Clone, V: Clone> Drop for Leave<'_, K, V> {
    fn drop(&mut self) {
        let mut flights = self.flights.lock();
        let ours = flights
            .get(self.key)
            .is_some_and(|c| Arc::ptr_eq(c, self.cell));
        // clones are taken under this lock: the map's and ours are the only two when alone
        if ours && (self.cell.initialized() || Arc::strong_count(self.cell) <= 2) {
            flights.remove(self.key);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::time::Duration;

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn concurrent_callers_share_one_computation() {
        let flights: Arc<SingleFlight<&str, u32>> = Arc::default();
        let computed = Arc::new(AtomicUsize::new(0));
        let callers: Vec<_> = (0..16)
            .map(|_| {
                let (flights, computed) = (flights.clone(), computed.clone());
                tokio::spawn(async move {
                    flights
                        .run(&"key", || async {
                            computed.fetch_add(1, Ordering::SeqCst);
                            tokio::time::sleep(Duration::from_millis(100)).await;
                            Ok::<u32, String>(7)
                        })
                        .await
                })
            })
            .collect();
        for c in callers {
            assert_eq!(c.await.unwrap(), Ok(7));
        }
        assert_eq!(computed.load(Ordering::SeqCst), 1);
        assert_eq!(flights.in_flight(), 0);
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_failed_flight_is_retried_by_the_next_caller() {
        let flights: SingleFlight<&str, u32> = SingleFlight::default();
        let failed: Result<u32, String> = flights.run(&"k", || async { Err("no".into()) }).await;
        assert_eq!(failed, Err("no".to_string()));
        assert_eq!(flights.in_flight(), 0, "a failed key does not stay");
        let next: Result<u32, String> = flights.run(&"k", || async { Ok(3) }).await;
        assert_eq!(next, Ok(3));
        assert_eq!(flights.in_flight(), 0);
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn a_cancelled_leader_leaves_the_waiter_to_compute() {
        let flights: Arc<SingleFlight<&str, u32>> = Arc::default();
        let leader = {
            let flights = flights.clone();
            tokio::spawn(async move {
                flights
                    .run(&"k", || async {
                        tokio::time::sleep(Duration::from_secs(3600)).await;
                        Ok::<u32, String>(1)
                    })
                    .await
            })
        };
        tokio::time::sleep(Duration::from_millis(50)).await;
        let waiter = {
            let flights = flights.clone();
            tokio::spawn(async move { flights.run(&"k", || async { Ok::<u32, String>(2) }).await })
        };
        tokio::time::sleep(Duration::from_millis(50)).await;
        leader.abort();
        assert_eq!(waiter.await.unwrap(), Ok(2));
        assert_eq!(flights.in_flight(), 0);
    }
}
