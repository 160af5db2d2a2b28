//! The one way out: every outgoing message is encoded here (our system and component id, the next
//! sequence number) into a fixed-capacity queue (no heap) that the host drains one frame per
//! `poll_transmit` call, signed on the way out while signing is on ([`super::signing`]). When full, new frames are refused and counted, so a slow host never makes
//! the firmware block or allocate. The autopilot's parts receive it as `&mut Outbox`.

use super::signing::Signing;
use super::text::{Text, STATUSTEXT_LEN};
use super::wire;
use mavlink::dialects::common::{MavMessage, MavSeverity, STATUSTEXT_DATA};
use mavlink::{MAVLinkV2MessageRaw, MavHeader};

/// Link id of the frames [`Outbox::poll_signed`] signs: the host's first link (the SITL's
/// ground-station endpoint).
pub const PRIMARY_LINK_ID: u8 = 0;

/// Frames the queue holds; a burst of streams, acknowledgements and STATUSTEXTs in one step
/// stays well below this.
pub const CAPACITY: usize = 48;

/// Slots beyond [`CAPACITY`] only the vehicle's own messages (HEARTBEAT, telemetry, STATUSTEXT)
/// may take: replies to a flood of requests fill at most `CAPACITY`, so they never crowd out the
/// heartbeat.
pub const OWN_RESERVE: usize = 8;

/// Frames the ring holds: the replies' share and the reserve.
pub const QUEUE_LEN: usize = CAPACITY + OWN_RESERVE;

/// Whether a message id is a reply to a client's request (parameters, commands, missions, files,
/// logs, time sync) rather than one of the vehicle's own messages.
pub fn is_reply(msgid: u32) -> bool {
    matches!(
        msgid,
        4 | 22 | 39 | 40 | 44 | 47 | 51 | 73 | 77 | 110 | 111 | 118 | 120 | 345
    )
}

/// Ring buffer of encoded MAVLink 2 frames.
struct FrameQueue {
    frames: [MAVLinkV2MessageRaw; QUEUE_LEN],
    head: usize,
    len: usize,
    overflowed: u32,
}

impl FrameQueue {
    const fn new() -> Self {
        Self {
            frames: [MAVLinkV2MessageRaw::new(); QUEUE_LEN],
            head: 0,
            len: 0,
            overflowed: 0,
        }
    }

    /// Empty, built in `slot` one frame buffer at a time (the queue is ~13 KB).
    #[allow(unsafe_code)]
    fn init(slot: &mut core::mem::MaybeUninit<Self>) {
        let p = slot.as_mut_ptr();
        // SAFETY: every field is written (the destructuring in `_every_field_is_initialised`
        // stops the build when a field is added); the array element by element.
        unsafe {
            let frames = core::ptr::addr_of_mut!((*p).frames).cast::<MAVLinkV2MessageRaw>();
            for i in 0..CAPACITY {
                frames.add(i).write(MAVLinkV2MessageRaw::new());
            }
            core::ptr::addr_of_mut!((*p).head).write(0);
            core::ptr::addr_of_mut!((*p).len).write(0);
            core::ptr::addr_of_mut!((*p).overflowed).write(0);
        }
    }

    #[allow(dead_code)]
    fn _every_field_is_initialised(self) {
        // A new field must be written by `init` too: this pattern lists them all.
        let Self {
            frames: _,
            head: _,
            len: _,
            overflowed: _,
        } = self;
    }

    /// Queue a frame; false (and counted) when full.
    fn push(&mut self, frame: MAVLinkV2MessageRaw) -> bool {
        if self.len == QUEUE_LEN {
            self.overflowed = self.overflowed.saturating_add(1);
            return false;
        }
        let tail = (self.head + self.len) % QUEUE_LEN;
        self.frames[tail] = frame;
        self.len += 1;
        true
    }

    /// Oldest frame, removed from the queue.
    fn pop(&mut self) -> Option<MAVLinkV2MessageRaw> {
        if self.len == 0 {
            return None;
        }
        let frame = self.frames[self.head];
        self.head = (self.head + 1) % QUEUE_LEN;
        self.len -= 1;
        Some(frame)
    }
}

/// The transmit side: sequence numbers, encoding, the queue, the counters.
pub struct Outbox {
    queue: FrameQueue,
    seq: u8,
    system_id: u8,
    component_id: u8,
    sent: u32,
    not_sent: u32,
    /// Id of the last chunked STATUSTEXT (never 0: 0 means "one chunk only").
    text_id: u16,
}

impl Outbox {
    /// An empty outbox sending as `system_id`/`component_id`, sequence numbers from 0.
    pub const fn new(system_id: u8, component_id: u8) -> Self {
        Self {
            queue: FrameQueue::new(),
            seq: 0,
            system_id,
            component_id,
            sent: 0,
            not_sent: 0,
            text_id: 0,
        }
    }

    /// [`Self::new`], built in `slot` (in place: no 13 KB temporary on a flight controller's
    /// stack).
    #[allow(unsafe_code)]
    pub fn init(
        slot: &mut core::mem::MaybeUninit<Self>,
        system_id: u8,
        component_id: u8,
    ) -> &mut Self {
        let p = slot.as_mut_ptr();
        // SAFETY: every field is written before the reference is made (the destructuring in
        // `_every_field_is_initialised` stops the build when a field is added).
        unsafe {
            FrameQueue::init(uninit_field!(p, queue));
            core::ptr::addr_of_mut!((*p).seq).write(0);
            core::ptr::addr_of_mut!((*p).system_id).write(system_id);
            core::ptr::addr_of_mut!((*p).component_id).write(component_id);
            core::ptr::addr_of_mut!((*p).sent).write(0);
            core::ptr::addr_of_mut!((*p).not_sent).write(0);
            core::ptr::addr_of_mut!((*p).text_id).write(0);
            &mut *p
        }
    }

    #[allow(dead_code)]
    fn _every_field_is_initialised(self) {
        // A new field must be written by `init` too: this pattern lists them all.
        let Self {
            queue: _,
            seq: _,
            system_id: _,
            component_id: _,
            sent: _,
            not_sent: _,
            text_id: _,
        } = self;
    }

    /// Frames queued (or handed out), and frames that could not be: refused by the full queue
    /// (counted by the queue and by the push that failed) or too long for the host's buffer.
    pub fn counts(&self) -> (u32, u32) {
        (self.sent, self.not_sent.wrapping_add(self.queue.overflowed))
    }

    /// Frames waiting.
    pub fn len(&self) -> usize {
        self.queue.len
    }

    /// True when nothing waits.
    pub fn is_empty(&self) -> bool {
        self.queue.len == 0
    }

    /// The header of the next frame (takes its sequence number).
    pub fn header(&mut self) -> MavHeader {
        let h = MavHeader {
            system_id: self.system_id as u32,
            component_id: self.component_id,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        h
    }

    /// Encode and queue `msg`.
    pub fn send(&mut self, msg: &MavMessage) {
        let h = self.header();
        self.push(wire::encode(h, msg));
    }

    /// Queue a frame already encoded with a header from [`Self::header`] (payloads the typed
    /// dialect cannot express).
    pub fn push(&mut self, frame: MAVLinkV2MessageRaw) {
        if is_reply(frame.message_id()) && self.queue.len >= CAPACITY {
            self.queue.overflowed = self.queue.overflowed.saturating_add(1);
            self.not_sent = self.not_sent.wrapping_add(1);
        } else if self.queue.push(frame) {
            self.sent = self.sent.wrapping_add(1);
        } else {
            self.not_sent = self.not_sent.wrapping_add(1);
        }
    }

    /// Queue a STATUSTEXT: one frame (id 0) for a text of up to 50 bytes, else one frame per
    /// chunk under a fresh id, `chunk_seq` from 0 (see [`Text::chunks`]).
    pub fn statustext(&mut self, severity: MavSeverity, text: Text) {
        let id = if text.len() > STATUSTEXT_LEN {
            self.text_id = self.text_id.checked_add(1).unwrap_or(1);
            self.text_id
        } else {
            0
        };
        for (seq, field) in text.chunks().enumerate() {
            self.send(&MavMessage::STATUSTEXT(STATUSTEXT_DATA {
                severity,
                text: field.into(),
                id,
                chunk_seq: seq as u8,
            }));
        }
    }

    /// The next frame for the host, written into `out` (at least [`wire::MAX_FRAME_LEN`] bytes);
    /// returns its length. Queued frames first; when none wait, `paced` may supply a message
    /// sent behind the queue (a parameter list, one per call). A frame longer than `out` is
    /// dropped and counted.
    pub fn poll(
        &mut self,
        out: &mut [u8],
        paced: &mut dyn FnMut() -> Option<MavMessage>,
    ) -> Option<usize> {
        self.poll_signed(out, paced, None)
    }

    /// [`Self::poll`], and while `signing` is on the frame is signed for link
    /// [`PRIMARY_LINK_ID`] at clock timestamp `clock` (13 bytes longer; the host signs it again
    /// for its other links).
    pub fn poll_signed(
        &mut self,
        out: &mut [u8],
        paced: &mut dyn FnMut() -> Option<MavMessage>,
        mut signing: Option<(&mut Signing, u64)>,
    ) -> Option<usize> {
        let room = match &signing {
            Some((s, _)) if s.is_on() => wire::SIGNATURE_LEN,
            _ => 0,
        };
        loop {
            let frame = match self.queue.pop() {
                Some(f) => f,
                None => {
                    let msg = paced()?;
                    let h = self.header();
                    self.sent = self.sent.wrapping_add(1);
                    wire::encode(h, &msg)
                }
            };
            let bytes = frame.raw_bytes();
            if out.len() < bytes.len() + room {
                self.not_sent = self.not_sent.wrapping_add(1);
                continue;
            }
            out[..bytes.len()].copy_from_slice(bytes);
            return Some(match signing.as_mut() {
                Some((s, clock)) => s.sign(out, bytes.len(), PRIMARY_LINK_ID, *clock),
                None => bytes.len(),
            });
        }
    }

    /// Every queued message, decoded (tests of the parts that send).
    #[cfg(test)]
    pub fn drain_messages(&mut self) -> std::vec::Vec<MavMessage> {
        let mut out = std::vec::Vec::new();
        let mut buf = [0u8; wire::MAX_FRAME_LEN];
        while let Some(n) = self.poll(&mut buf, &mut || None) {
            for f in wire::Frames::new(&buf[..n]).flatten() {
                if let Ok(m) = f.parse() {
                    out.push(m);
                }
            }
        }
        out
    }

    /// The texts of every queued STATUSTEXT, chunks joined, drained (tests of the parts that
    /// send).
    #[cfg(test)]
    pub fn drain_texts(&mut self) -> std::vec::Vec<std::string::String> {
        join_texts(&self.drain_messages())
    }
}

/// The texts of the STATUSTEXTs among `msgs`, chunks (same non-zero id, in order) joined.
#[cfg(test)]
pub fn join_texts(msgs: &[MavMessage]) -> std::vec::Vec<std::string::String> {
    let mut out: std::vec::Vec<std::string::String> = std::vec::Vec::new();
    let mut open: Option<u16> = None;
    for m in msgs {
        if let MavMessage::STATUSTEXT(t) = m {
            let bytes: [u8; STATUSTEXT_LEN] = t.text.into();
            let end = bytes.iter().position(|b| *b == 0).unwrap_or(STATUSTEXT_LEN);
            let part = core::str::from_utf8(&bytes[..end]).unwrap_or("");
            match open {
                Some(id) if t.id == id && t.chunk_seq > 0 => out.last_mut().unwrap().push_str(part),
                _ => out.push(part.into()),
            }
            open = (t.id != 0 && end == STATUSTEXT_LEN).then_some(t.id);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{MavAutopilot, MavModeFlag, MavState, MavType, HEARTBEAT_DATA};

    fn frame(tag: u8) -> MAVLinkV2MessageRaw {
        let mut bytes = [0u8; mavlink::consts::MAX_FRAME_SIZE];
        bytes[0] = tag;
        MAVLinkV2MessageRaw::from_bytes_unparsed(bytes)
    }

    fn heartbeat() -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_GENERIC,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_STANDBY,
            mavlink_version: 3,
        })
    }

    #[test]
    fn test_full_queue_refuses_and_keeps_order() {
        let mut q = FrameQueue::new();
        for i in 0..QUEUE_LEN {
            assert!(q.push(frame(i as u8)));
        }
        assert!(!q.push(frame(255)));
        assert_eq!(q.overflowed, 1);
        for i in 0..QUEUE_LEN {
            assert_eq!(q.pop().unwrap().as_slice()[0], i as u8);
        }
        assert!(q.pop().is_none());
        assert!(q.push(frame(9)));
        assert_eq!(q.len, 1);
    }

    #[test]
    fn test_empty_outbox_send_numbers_frames_and_drains_in_order() {
        // GIVEN an empty outbox of system 7
        let mut tx = Outbox::new(7, 1);
        // WHEN two messages are sent
        tx.send(&heartbeat());
        tx.statustext(MavSeverity::MAV_SEVERITY_INFO, Text::of("hello"));
        // THEN they come out in order, numbered 0 and 1, as 7/1
        let mut buf = [0u8; wire::MAX_FRAME_LEN];
        let mut seen = std::vec::Vec::new();
        while let Some(n) = tx.poll(&mut buf, &mut || None) {
            let f = wire::Frames::new(&buf[..n]).next().unwrap().unwrap();
            seen.push((f.sysid, f.compid, f.seq, f.msgid));
        }
        assert_eq!(seen, [(7, 1, 0, 0), (7, 1, 1, 253)]);
        assert_eq!(tx.counts(), (2, 0));
    }

    #[test]
    fn test_full_outbox_send_counts_not_sent_and_paced_waits_behind_the_queue() {
        // GIVEN a full outbox
        let mut tx = Outbox::new(1, 1);
        for _ in 0..QUEUE_LEN {
            tx.send(&heartbeat());
        }
        // WHEN one more is sent
        tx.send(&heartbeat());
        // THEN it is refused and counted (by the push and by the queue)
        assert_eq!(tx.counts(), (QUEUE_LEN as u32, 2));
        // AND a paced message only comes out once the queue is empty
        let mut paced = 1;
        let mut next = || {
            (paced > 0).then(|| {
                paced -= 1;
                MavMessage::STATUSTEXT(STATUSTEXT_DATA::default())
            })
        };
        let mut buf = [0u8; wire::MAX_FRAME_LEN];
        let mut ids = std::vec::Vec::new();
        while let Some(n) = tx.poll(&mut buf, &mut next) {
            ids.push(wire::Frames::new(&buf[..n]).next().unwrap().unwrap().msgid);
        }
        assert_eq!(ids.len(), QUEUE_LEN + 1);
        assert!(ids[..QUEUE_LEN].iter().all(|&id| id == 0));
        assert_eq!(ids[QUEUE_LEN], 253);
    }

    #[test]
    fn test_replies_leave_room_for_the_heartbeat() {
        // GIVEN an outbox filled with replies (COMMAND_ACKs to a flood of commands)
        let mut tx = Outbox::new(1, 1);
        let ack = MavMessage::COMMAND_ACK(mavlink::dialects::common::COMMAND_ACK_DATA::default());
        for _ in 0..QUEUE_LEN {
            tx.send(&ack);
        }
        // THEN the replies stop at their share, the rest counted as not sent
        assert_eq!(tx.len(), CAPACITY);
        assert_eq!(tx.counts(), (CAPACITY as u32, 2 * OWN_RESERVE as u32));
        // AND the vehicle's own heartbeats still fit
        for _ in 0..OWN_RESERVE {
            tx.send(&heartbeat());
        }
        assert_eq!(tx.len(), QUEUE_LEN);
        let ids: std::vec::Vec<u32> = tx
            .drain_messages()
            .iter()
            .map(mavlink::Message::message_id)
            .collect();
        assert_eq!(ids.iter().filter(|&&id| id == 0).count(), OWN_RESERVE);
    }

    #[test]
    fn test_long_statustext_goes_out_in_chunks_under_fresh_ids() {
        // GIVEN texts of 30, 120 and 60 bytes
        let mut tx = Outbox::new(1, 1);
        let long = "x".repeat(120);
        tx.statustext(MavSeverity::MAV_SEVERITY_INFO, Text::of(&"s".repeat(30)));
        tx.statustext(MavSeverity::MAV_SEVERITY_WARNING, Text::of(&long));
        tx.statustext(MavSeverity::MAV_SEVERITY_INFO, Text::of(&"y".repeat(60)));
        // WHEN they go out
        let out = tx.drain_messages();
        let parts: std::vec::Vec<_> = out
            .iter()
            .map(|m| match m {
                MavMessage::STATUSTEXT(t) => (t.id, t.chunk_seq, t.severity),
                other => panic!("{other:?}"),
            })
            .collect();
        // THEN the short one is a single id-0 frame, each long one chunks under its own id
        use MavSeverity::*;
        assert_eq!(
            parts,
            [
                (0, 0, MAV_SEVERITY_INFO),
                (1, 0, MAV_SEVERITY_WARNING),
                (1, 1, MAV_SEVERITY_WARNING),
                (1, 2, MAV_SEVERITY_WARNING),
                (2, 0, MAV_SEVERITY_INFO),
                (2, 1, MAV_SEVERITY_INFO),
            ]
        );
        // AND they join to the texts
        assert_eq!(join_texts(&out), ["s".repeat(30), long, "y".repeat(60)]);
    }

    #[test]
    fn test_small_host_buffer_poll_drops_and_counts() {
        // GIVEN one queued frame
        let mut tx = Outbox::new(1, 1);
        tx.send(&heartbeat());
        // WHEN the host offers a buffer too small for it
        let mut buf = [0u8; 8];
        // THEN nothing comes out and the frame counts as not sent
        assert_eq!(tx.poll(&mut buf, &mut || None), None);
        assert_eq!(tx.counts(), (1, 1));
        assert!(tx.is_empty());
    }
}
