//! Fixed-capacity plan storage: the active mission, geofence and rally points, each item kept
//! as uploaded and as decoded ([`StoredItem`]), and the buffer type an upload is staged in (as
//! uploaded) until it has been validated whole.

use super::item::{MissionItem, StoredItem};
use super::validate::{validate_mission, Refusal};
use super::MissionLimits;
use core::mem::MaybeUninit;
use core::ptr::addr_of_mut;

/// Mission capacity in items (compile-time; the MissionLimits item limit may only lower it).
pub const MAX_ITEMS: usize = 256;
/// Geofence capacity in items (polygon vertices and circles), as PX4's fence storage.
pub const MAX_FENCE_ITEMS: usize = 64;
/// Rally point capacity.
pub const MAX_RALLY_POINTS: usize = 16;

/// A fixed array of up to `N` items (default [`MAX_ITEMS`]), used for the stores and for
/// staging an upload.
#[derive(Clone)]
pub struct MissionBuffer<T, const N: usize = MAX_ITEMS> {
    items: [T; N],
    len: u16,
}

impl<T: Copy, const N: usize> MissionBuffer<T, N> {
    /// An empty buffer, its slots filled with `empty`.
    pub const fn new(empty: T) -> Self {
        Self {
            items: [empty; N],
            len: 0,
        }
    }

    /// Build an empty buffer in `slot`, one item at a time: on a flight controller the
    /// buffer is too large to be built on the stack and moved (see docs/pil.md).
    #[allow(unsafe_code)]
    pub fn init(slot: &mut MaybeUninit<Self>, empty: T) -> &mut Self {
        let p = slot.as_mut_ptr();
        // SAFETY: every field is written before the reference is made; `items` element by
        // element (an array of T has T's layout, N in a row).
        unsafe {
            let items = addr_of_mut!((*p).items).cast::<T>();
            for i in 0..N {
                items.add(i).write(empty);
            }
            addr_of_mut!((*p).len).write(0);
            &mut *p
        }
    }

    /// Drop every item.
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Append an item; false (and nothing stored) when full.
    pub fn push(&mut self, item: T) -> bool {
        match self.items.get_mut(self.len as usize) {
            Some(slot) => {
                *slot = item;
                self.len += 1;
                true
            }
            None => false,
        }
    }

    /// Number of items.
    pub fn len(&self) -> u16 {
        self.len
    }

    /// True when there are no items.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The items, in sequence order.
    pub fn items(&self) -> &[T] {
        &self.items[..self.len as usize]
    }

    /// Item `seq`, if present.
    pub fn get(&self, seq: u16) -> Option<&T> {
        self.items().get(seq as usize)
    }
}

/// A first-in first-out queue of up to `N` events; when nobody drains it, the oldest is dropped
/// to make room for the newest.
#[derive(Clone, Copy, Debug)]
pub struct Fifo<T, const N: usize> {
    slots: [Option<T>; N],
}

impl<T: Copy, const N: usize> Fifo<T, N> {
    /// Empty.
    pub const fn new() -> Self {
        Self { slots: [None; N] }
    }

    /// Add `e` at the end (dropping the oldest when full).
    pub fn push(&mut self, e: T) {
        match self.slots.iter_mut().find(|s| s.is_none()) {
            Some(slot) => *slot = Some(e),
            None => {
                self.slots.rotate_left(1);
                if let Some(last) = self.slots.last_mut() {
                    *last = Some(e);
                }
            }
        }
    }

    /// The oldest event, removed.
    pub fn pop(&mut self) -> Option<T> {
        let e = self.slots.first_mut()?.take();
        self.slots.rotate_left(1);
        e
    }
}

impl<T: Copy, const N: usize> Default for Fifo<T, N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> Default for MissionBuffer<StoredItem, N> {
    fn default() -> Self {
        Self::new(StoredItem::EMPTY)
    }
}

impl<const N: usize> Default for MissionBuffer<MissionItem, N> {
    fn default() -> Self {
        Self::new(MissionItem::EMPTY)
    }
}

/// One plan of up to `N` items: the mission ([`MissionStore`]), the geofence ([`FenceStore`])
/// or the rally points ([`RallyStore`]). It changes only as a whole: a completed upload (or
/// [`MissionStore::load`]) replaces it after validation, [`ItemStore::clear`] empties it; a
/// refused upload leaves it untouched.
#[derive(Clone)]
pub struct ItemStore<const N: usize> {
    buf: MissionBuffer<StoredItem, N>,
    start_seq: u16,
    opaque_id: u32,
    generation: u32,
}

/// The active mission.
pub type MissionStore = ItemStore<MAX_ITEMS>;
/// The active geofence (polygon vertices and circles, in upload order).
pub type FenceStore = ItemStore<MAX_FENCE_ITEMS>;
/// The active rally points.
pub type RallyStore = ItemStore<MAX_RALLY_POINTS>;

impl<const N: usize> ItemStore<N> {
    /// Capacity in items.
    pub const CAPACITY: usize = N;

    /// An empty store.
    pub const fn new() -> Self {
        Self {
            buf: MissionBuffer::new(StoredItem::EMPTY),
            start_seq: 0,
            opaque_id: 0,
            generation: 0,
        }
    }

    /// Build an empty store in `slot` (in place, see [`MissionBuffer::init`]).
    #[allow(unsafe_code)]
    pub fn init(slot: &mut MaybeUninit<Self>) -> &mut Self {
        let p = slot.as_mut_ptr();
        // SAFETY: every field is written before the reference is made (the destructuring in
        // `_every_field_is_initialised` stops the build when a field is added).
        unsafe {
            MissionBuffer::<StoredItem, N>::init(uninit_field!(p, buf), StoredItem::EMPTY);
            addr_of_mut!((*p).start_seq).write(0);
            addr_of_mut!((*p).opaque_id).write(0);
            addr_of_mut!((*p).generation).write(0);
            &mut *p
        }
    }

    #[allow(dead_code)]
    fn _every_field_is_initialised(self) {
        // A new field must be written by `init` too: this pattern lists them all.
        let Self {
            buf: _,
            start_seq: _,
            opaque_id: _,
            generation: _,
        } = self;
    }

    /// Number of items.
    pub fn len(&self) -> u16 {
        self.buf.len()
    }

    /// True when there is no mission.
    pub fn is_empty(&self) -> bool {
        self.buf.is_empty()
    }

    /// The items, in sequence order.
    pub fn items(&self) -> &[StoredItem] {
        self.buf.items()
    }

    /// Item `seq`, if present.
    pub fn get(&self, seq: u16) -> Option<&StoredItem> {
        self.buf.get(seq)
    }

    /// The item flagged `current` at upload (0 if none): where a fresh start begins.
    pub fn start_seq(&self) -> u16 {
        self.start_seq
    }

    /// Checksum of the stored items (MISSION_ACK / MISSION_COUNT `opaque_id`, MISSION_CURRENT
    /// `mission_id`); 0 when empty, never 0 otherwise.
    pub fn opaque_id(&self) -> u32 {
        self.opaque_id
    }

    /// Bumped on every replace or clear, so the executor notices a changed mission.
    pub fn generation(&self) -> u32 {
        self.generation
    }

    /// Replace the plan with already validated items (at most `N`: the rest are dropped).
    pub(crate) fn commit(&mut self, items: impl IntoIterator<Item = StoredItem>, start_seq: u16) {
        self.buf.clear();
        for item in items {
            self.buf.push(item);
        }
        self.committed(start_seq);
    }

    /// Remove every item.
    pub fn clear(&mut self) {
        self.buf.clear();
        self.committed(0);
    }

    fn committed(&mut self, start_seq: u16) {
        self.start_seq = if start_seq < self.buf.len() {
            start_seq
        } else {
            0
        };
        self.opaque_id = if self.buf.is_empty() {
            0
        } else {
            checksum(self.buf.items().iter().map(|i| &i.uploaded)).max(1)
        };
        self.generation = self.generation.wrapping_add(1);
    }
}

impl MissionStore {
    /// Validate `items` whole and, only if every check passes, make them the active mission
    /// (`start_seq` clamped into range). On refusal the stored mission is unchanged.
    pub fn load(
        &mut self,
        items: &[StoredItem],
        start_seq: u16,
        limits: &MissionLimits,
    ) -> Result<(), Refusal> {
        validate_mission(items.iter().map(|i| i.nav), limits)?;
        self.commit(items.iter().copied(), start_seq);
        Ok(())
    }
}

impl<const N: usize> Default for ItemStore<N> {
    fn default() -> Self {
        Self::new()
    }
}

/// FNV-1a (32 bit) over every uploaded field: cheap, and changes with any edit of the plan.
fn checksum<'a>(items: impl Iterator<Item = &'a MissionItem>) -> u32 {
    let mut h: u32 = 0x811c_9dc5;
    let mut eat = |word: u32| {
        for b in word.to_le_bytes() {
            h ^= b as u32;
            h = h.wrapping_mul(0x0100_0193);
        }
    };
    for it in items {
        eat(it.command as u32);
        eat(it.frame as u32);
        eat(it.param1.to_bits());
        eat(it.param2.to_bits());
        eat(it.param3.to_bits());
        eat(it.param4.to_bits());
        eat(it.x as u32);
        eat(it.y as u32);
        eat(it.z.to_bits());
        eat(it.autocontinue as u32);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::item::test_items::{stored, stored_all, waypoint};

    #[test]
    fn test_empty_load_replaces_and_bumps_generation() {
        let mut s = MissionStore::new();
        assert!(s.is_empty());
        assert_eq!(s.opaque_id(), 0);
        let items = [stored(waypoint(0.0, 0.0, -2.0)); 3];
        assert_eq!(s.load(&items, 1, &MissionLimits::default()), Ok(()));
        assert_eq!((s.len(), s.start_seq(), s.generation()), (3, 1, 1));
        assert_ne!(s.opaque_id(), 0);
        s.clear();
        assert_eq!((s.len(), s.opaque_id(), s.generation()), (0, 0, 2));
    }

    #[test]
    fn test_loaded_refusal_keeps_old_mission() {
        let mut s = MissionStore::new();
        let good = stored_all(&[waypoint(0.0, 0.0, -2.0); 2]);
        s.load(&good, 0, &MissionLimits::default()).unwrap();
        let (id, gen) = (s.opaque_id(), s.generation());
        let deep = [stored(waypoint(0.0, 0.0, -500.0))];
        assert!(s.load(&deep, 0, &MissionLimits::default()).is_err());
        assert_eq!((s.len(), s.opaque_id(), s.generation()), (2, id, gen));
        assert_eq!(s.items(), &good[..]);
    }

    #[test]
    fn test_fifo_full_drops_the_oldest() {
        let mut q: Fifo<u8, 2> = Fifo::new();
        assert_eq!(q.pop(), None);
        q.push(1);
        q.push(2);
        q.push(3);
        assert_eq!((q.pop(), q.pop(), q.pop()), (Some(2), Some(3), None));
    }

    #[test]
    fn test_buffer_full_push_refused() {
        let mut b: MissionBuffer<StoredItem> = MissionBuffer::new(StoredItem::EMPTY);
        for _ in 0..MAX_ITEMS {
            assert!(b.push(StoredItem::EMPTY));
        }
        assert!(!b.push(StoredItem::EMPTY));
        assert_eq!(b.len() as usize, MAX_ITEMS);
        assert!(b.get(MAX_ITEMS as u16).is_none());
    }

    #[test]
    fn test_checksum_changes_with_any_field() {
        let a = MissionItem {
            x: 388_670_000,
            y: 1_215_310_000,
            z: -2.0,
            ..MissionItem::EMPTY
        };
        let b = MissionItem { z: -2.5, ..a };
        assert_ne!(checksum([a].iter()), checksum([b].iter()));
        let c = MissionItem {
            autocontinue: 0,
            ..a
        };
        assert_ne!(checksum([a].iter()), checksum([c].iter()));
    }
}
