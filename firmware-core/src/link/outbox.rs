//! The fixed-capacity queue of encoded outgoing frames (no heap): the autopilot pushes, the
//! host drains one frame per `poll_transmit` call. When full, new frames are refused and counted
//! so a slow host never makes the firmware block or allocate.

use mavlink::MAVLinkV2MessageRaw;

/// Frames the queue holds; a burst of streams, acknowledgements and STATUSTEXTs in one step
/// stays well below this.
pub const CAPACITY: usize = 48;

/// Ring buffer of encoded MAVLink 2 frames.
pub struct Outbox {
    frames: [MAVLinkV2MessageRaw; CAPACITY],
    head: usize,
    len: usize,
    overflowed: u32,
}

impl Default for Outbox {
    fn default() -> Self {
        Self::new()
    }
}

impl Outbox {
    /// An empty queue.
    pub const fn new() -> Self {
        Self {
            frames: [MAVLinkV2MessageRaw::new(); CAPACITY],
            head: 0,
            len: 0,
            overflowed: 0,
        }
    }

    /// Queue a frame; false (and counted) when full.
    pub fn push(&mut self, frame: MAVLinkV2MessageRaw) -> bool {
        if self.len == CAPACITY {
            self.overflowed = self.overflowed.saturating_add(1);
            return false;
        }
        let tail = (self.head + self.len) % CAPACITY;
        self.frames[tail] = frame;
        self.len += 1;
        true
    }

    /// Oldest frame, removed from the queue.
    pub fn pop(&mut self) -> Option<MAVLinkV2MessageRaw> {
        if self.len == 0 {
            return None;
        }
        let frame = self.frames[self.head];
        self.head = (self.head + 1) % CAPACITY;
        self.len -= 1;
        Some(frame)
    }

    /// Frames waiting.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when nothing waits.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Free slots.
    pub fn free(&self) -> usize {
        CAPACITY - self.len
    }

    /// Frames refused because the queue was full.
    pub fn overflowed(&self) -> u32 {
        self.overflowed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(tag: u8) -> MAVLinkV2MessageRaw {
        let mut bytes = [0u8; mavlink::consts::MAX_FRAME_SIZE];
        bytes[0] = tag;
        MAVLinkV2MessageRaw::from_bytes_unparsed(bytes)
    }

    #[test]
    fn test_full_queue_refuses_and_keeps_order() {
        let mut q = Outbox::new();
        for i in 0..CAPACITY {
            assert!(q.push(frame(i as u8)));
        }
        assert!(!q.push(frame(255)));
        assert_eq!(q.overflowed(), 1);
        for i in 0..CAPACITY {
            assert_eq!(q.pop().unwrap().as_slice()[0], i as u8);
        }
        assert!(q.pop().is_none());
        assert!(q.push(frame(9)));
        assert_eq!(q.len(), 1);
    }
}
