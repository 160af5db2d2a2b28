//! The transmit side: sequence numbers, encoding, the outgoing queue, and the host's
//! [`Autopilot::poll_transmit`] (one frame per call; a requested parameter list is paced out
//! behind the queue).

use super::{Autopilot, COMPONENT_ID};
use crate::link::outbox::Outbox;
use crate::link::text::Text;
use crate::link::wire;
use mavlink::dialects::common::*;
use mavlink::MavHeader;

/// Transmit side: sequence numbers, encoding, the queue.
pub(super) struct Tx {
    outbox: Outbox,
    seq: u8,
    system_id: u8,
    sent: u32,
    not_sent: u32,
}

impl Tx {
    pub(super) fn new(system_id: u8) -> Self {
        Self {
            outbox: Outbox::new(),
            seq: 0,
            system_id,
            sent: 0,
            not_sent: 0,
        }
    }

    /// Frames queued, and frames that could not be (queue full, host buffer too small).
    pub(super) fn counts(&self) -> (u32, u32) {
        (
            self.sent,
            self.not_sent.wrapping_add(self.outbox.overflowed()),
        )
    }

    pub(super) fn header(&mut self) -> MavHeader {
        let h = MavHeader {
            system_id: self.system_id as u32,
            component_id: COMPONENT_ID,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        h
    }

    pub(super) fn send(&mut self, msg: &MavMessage) {
        let h = self.header();
        self.push(wire::encode(h, msg));
    }

    pub(super) fn push(&mut self, frame: mavlink::MAVLinkV2MessageRaw) {
        if self.outbox.push(frame) {
            self.sent = self.sent.wrapping_add(1);
        } else {
            self.not_sent = self.not_sent.wrapping_add(1);
        }
    }

    pub(super) fn statustext(&mut self, severity: MavSeverity, text: Text) {
        self.send(&MavMessage::STATUSTEXT(STATUSTEXT_DATA {
            severity,
            text: text.to_field().into(),
            id: 0,
            chunk_seq: 0,
        }));
    }
}

impl Autopilot {
    /// Next outgoing MAVLink frame, written into `out` (at least 280 bytes); returns its length.
    /// The host sends every frame to every known peer.
    pub fn poll_transmit(&mut self, out: &mut [u8]) -> Option<usize> {
        loop {
            let frame = match self.tx.outbox.pop() {
                Some(f) => f,
                None => {
                    let msg = self.param_list.next(&self.params)?;
                    let h = self.tx.header();
                    self.tx.sent = self.tx.sent.wrapping_add(1);
                    wire::encode(h, &msg)
                }
            };
            let bytes = frame.raw_bytes();
            if out.len() < bytes.len() {
                self.tx.not_sent = self.tx.not_sent.wrapping_add(1);
                continue;
            }
            out[..bytes.len()].copy_from_slice(bytes);
            return Some(bytes.len());
        }
    }
}
