//! Bounded LRU cache of model instances keyed by (model, Mach, form, tenant).
//!
//! Instantiating a parametric model at a Mach number is the expensive step of a state-space
//! or evaluate request; a hit makes the second request at the same Mach free of it. The bound
//! is in bytes (each value's estimated size) as well as in entries: one 2 000-state instance
//! weighs as much as thousands of small ones.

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

/// What a cached value occupies in memory, estimated from its arrays.
pub trait Weight {
    fn weight_bytes(&self) -> u64;
}

impl Weight for u64 {
    fn weight_bytes(&self) -> u64 {
        *self
    }
}

struct Entry<V> {
    value: Arc<V>,
    stamp: u64,
    bytes: u64,
}

struct Inner<V> {
    entries: HashMap<InstanceKey, Entry<V>>,
    /// the sum of the entries' bytes
    bytes: u64,
    /// Use stamp → key: the smallest stamp is the least recently used entry.
    order: BTreeMap<u64, InstanceKey>,
    tick: u64,
    /// Deleted models: an instantiation that finishes after the delete must not come back.
    deleted: HashSet<String>,
}

pub struct Cache<V> {
    capacity: usize,
    capacity_bytes: u64,
    inner: Mutex<Inner<V>>,
    hits: AtomicU64,
    misses: AtomicU64,
}

impl<V: Weight> Cache<V> {
    /// At most `capacity` entries of together at most `capacity_bytes`.
    pub fn new(capacity: usize, capacity_bytes: u64) -> Cache<V> {
        Cache {
            capacity,
            capacity_bytes,
            inner: Mutex::new(Inner {
                entries: HashMap::new(),
                bytes: 0,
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
            Some(entry) => {
                let old = std::mem::replace(&mut entry.stamp, tick);
                Some((entry.value.clone(), old))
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

    /// The entry of `key` if present, counting neither a hit nor a miss (a second look by a
    /// request that already missed).
    pub fn peek(&self, key: &InstanceKey) -> Option<Arc<V>> {
        self.lock().entries.get(key).map(|e| e.value.clone())
    }

    /// Keeps the value, evicting the least recently used entries until both bounds hold; a
    /// value larger than the byte bound by itself is not kept.
    pub fn insert(&self, key: InstanceKey, value: Arc<V>) {
        let bytes = value.weight_bytes();
        if self.capacity == 0 || bytes > self.capacity_bytes {
            return;
        }
        let mut inner = self.lock();
        if inner.deleted.contains(&key.model_id) {
            return;
        }
        inner.tick += 1;
        let stamp = inner.tick;
        let entry = Entry {
            value,
            stamp,
            bytes,
        };
        inner.bytes += bytes;
        if let Some(old) = inner.entries.insert(key.clone(), entry) {
            inner.order.remove(&old.stamp);
            inner.bytes -= old.bytes;
        }
        inner.order.insert(stamp, key);
        while inner.entries.len() > self.capacity || inner.bytes > self.capacity_bytes {
            let Some((_, oldest)) = inner.order.pop_first() else {
                break;
            };
            if let Some(evicted) = inner.entries.remove(&oldest) {
                inner.bytes -= evicted.bytes;
            }
        }
    }

    /// Drops every entry of a model and keeps it out from now on.
    pub fn remove_model(&self, model_id: &str) {
        let mut inner = self.lock();
        inner.deleted.insert(model_id.to_string());
        let stale: Vec<InstanceKey> = inner
            .entries
            .keys()
            .filter(|k| k.model_id == model_id)
            .cloned()
            .collect();
        for key in stale {
            if let Some(entry) = inner.entries.remove(&key) {
                inner.order.remove(&entry.stamp);
                inner.bytes -= entry.bytes;
            }
        }
    }

    /// Drops every entry (the deletions of other instances may have been missed).
    pub fn clear(&self) {
        let mut inner = self.lock();
        inner.entries.clear();
        inner.order.clear();
        inner.bytes = 0;
    }

    pub fn len(&self) -> usize {
        self.lock().entries.len()
    }

    /// The estimated bytes of every entry together.
    pub fn bytes(&self) -> u64 {
        self.lock().bytes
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
        let cache: Cache<u64> = Cache::new(2, u64::MAX);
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
        let cache: Cache<u64> = Cache::new(8, u64::MAX);
        cache.insert(key("a", 0.1), Arc::new(1));
        cache.insert(key("b", 0.1), Arc::new(2));
        cache.remove_model("a");
        assert!(cache.get(&key("a", 0.1)).is_none());
        cache.insert(key("a", 0.1), Arc::new(1));
        assert_eq!(cache.len(), 1);
        assert_eq!(key("x", -0.0), key("x", 0.0));
        assert_eq!(cache.bytes(), 2);
    }

    #[test]
    fn the_byte_bound_evicts_by_weight_and_refuses_a_value_above_it() {
        // values are their own weights: 60 + 30 fit in 100, a third of 30 evicts the oldest
        let cache: Cache<u64> = Cache::new(100, 100);
        cache.insert(key("a", 0.1), Arc::new(60));
        cache.insert(key("b", 0.1), Arc::new(30));
        assert_eq!((cache.len(), cache.bytes()), (2, 90));
        cache.insert(key("c", 0.1), Arc::new(30));
        assert!(cache.get(&key("a", 0.1)).is_none());
        assert_eq!((cache.len(), cache.bytes()), (2, 60));
        cache.insert(key("d", 0.1), Arc::new(101));
        assert!(cache.get(&key("d", 0.1)).is_none());
        assert_eq!(cache.bytes(), 60);
        // replacing an entry counts its new weight only
        cache.insert(key("b", 0.1), Arc::new(40));
        assert_eq!((cache.len(), cache.bytes()), (2, 70));
    }
}
