//! Bounded LRU cache of model instances keyed by (model, Mach, form).
//!
//! Instantiating a parametric model at a Mach number is the expensive step of a state-space
//! or evaluate request; a hit makes the second request at the same Mach free of it.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct InstanceKey {
    pub model_id: String,
    /// Bits of the Mach number (with -0 folded into +0), so equal numbers share an entry.
    pub mach_bits: Option<u64>,
    pub form: Option<String>,
    /// the tenant that may be served the entry (issue 12: no instance crosses tenants)
    pub tenant: String,
}

impl InstanceKey {
    pub fn new(model_id: &str, mach: Option<f64>, form: Option<&str>) -> InstanceKey {
        InstanceKey {
            model_id: model_id.to_string(),
            mach_bits: mach.map(|m| (m + 0.0).to_bits()),
            form: form.map(str::to_string),
            tenant: String::new(),
        }
    }

    pub fn for_tenant(mut self, tenant: &str) -> InstanceKey {
        self.tenant = tenant.to_string();
        self
    }
}

struct Inner<V> {
    entries: HashMap<InstanceKey, (Arc<V>, u64)>,
    /// Use stamp → key: the smallest stamp is the least recently used entry.
    order: BTreeMap<u64, InstanceKey>,
    tick: u64,
    /// Deleted models: an instantiation that finishes after the delete must not come back.
    deleted: HashSet<String>,
}

pub struct Cache<V> {
    capacity: usize,
    inner: Mutex<Inner<V>>,
    hits: AtomicU64,
    misses: AtomicU64,
}

impl<V> Cache<V> {
    pub fn new(capacity: usize) -> Cache<V> {
        Cache {
            capacity,
            inner: Mutex::new(Inner {
                entries: HashMap::new(),
                order: BTreeMap::new(),
                tick: 0,
                deleted: HashSet::new(),
            }),
            hits: AtomicU64::new(0),
            misses: AtomicU64::new(0),
        }
    }

    fn lock(&self) -> MutexGuard<'_, Inner<V>> {
        // A panic while holding the lock cannot leave the maps inconsistent in a way that
        // matters for a cache, so a poisoned lock is still used.
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Looks the key up, counting a hit or a miss and refreshing the entry's recency.
    pub fn get(&self, key: &InstanceKey) -> Option<Arc<V>> {
        let mut inner = self.lock();
        inner.tick += 1;
        let tick = inner.tick;
        let found = match inner.entries.get_mut(key) {
            Some((value, stamp)) => {
                let old = std::mem::replace(stamp, tick);
                Some((value.clone(), old))
            }
            None => None,
        };
        match found {
            Some((value, old)) => {
                inner.order.remove(&old);
                inner.order.insert(tick, key.clone());
                self.hits.fetch_add(1, Ordering::Relaxed);
                Some(value)
            }
            None => {
                self.misses.fetch_add(1, Ordering::Relaxed);
                None
            }
        }
    }

    pub fn insert(&self, key: InstanceKey, value: Arc<V>) {
        if self.capacity == 0 {
            return;
        }
        let mut inner = self.lock();
        if inner.deleted.contains(&key.model_id) {
            return;
        }
        inner.tick += 1;
        let tick = inner.tick;
        if let Some((_, old)) = inner.entries.insert(key.clone(), (value, tick)) {
            inner.order.remove(&old);
        }
        inner.order.insert(tick, key);
        while inner.entries.len() > self.capacity {
            let Some((_, oldest)) = inner.order.pop_first() else {
                break;
            };
            inner.entries.remove(&oldest);
        }
    }

    /// Drops every entry of a model and keeps it out from now on.
    pub fn remove_model(&self, model_id: &str) {
        let mut inner = self.lock();
        inner.deleted.insert(model_id.to_string());
        let stale: Vec<(InstanceKey, u64)> = inner
            .entries
            .iter()
            .filter(|(k, _)| k.model_id == model_id)
            .map(|(k, (_, stamp))| (k.clone(), *stamp))
            .collect();
        for (key, stamp) in stale {
            inner.entries.remove(&key);
            inner.order.remove(&stamp);
        }
    }

    /// Drops every entry (the deletions of other instances may have been missed).
    pub fn clear(&self) {
        let mut inner = self.lock();
        inner.entries.clear();
        inner.order.clear();
    }

    pub fn len(&self) -> usize {
        self.lock().entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn hits(&self) -> u64 {
        self.hits.load(Ordering::Relaxed)
    }

    pub fn misses(&self) -> u64 {
        self.misses.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(model: &str, mach: f64) -> InstanceKey {
        InstanceKey::new(model, Some(mach), None)
    }

    #[test]
    fn evicts_least_recently_used_and_counts() {
        let cache = Cache::new(2);
        cache.insert(key("a", 0.1), Arc::new(1));
        cache.insert(key("a", 0.2), Arc::new(2));
        assert_eq!(cache.get(&key("a", 0.1)).as_deref(), Some(&1));
        cache.insert(key("b", 0.3), Arc::new(3));
        assert!(cache.get(&key("a", 0.2)).is_none());
        assert_eq!(cache.get(&key("b", 0.3)).as_deref(), Some(&3));
        assert_eq!((cache.hits(), cache.misses(), cache.len()), (2, 1, 2));
    }

    #[test]
    fn removing_a_model_drops_and_bars_its_entries() {
        let cache = Cache::new(8);
        cache.insert(key("a", 0.1), Arc::new(1));
        cache.insert(key("b", 0.1), Arc::new(2));
        cache.remove_model("a");
        assert!(cache.get(&key("a", 0.1)).is_none());
        cache.insert(key("a", 0.1), Arc::new(1));
        assert_eq!(cache.len(), 1);
        assert_eq!(key("x", -0.0), key("x", 0.0));
    }
}
