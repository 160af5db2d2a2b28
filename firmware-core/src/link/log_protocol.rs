//! The log-download protocol (LOG_REQUEST_LIST / LOG_ENTRY / LOG_REQUEST_DATA / LOG_DATA /
//! LOG_REQUEST_END), onboard side, as PX4 answers it (MAVSDK's LogFiles, QGroundControl's log
//! download). The logs live with the host (the SITL's tlogs on its disk, as a flight
//! controller's on its SD card): like MAVLink FTP ([`super::ftp`]) the protocol is the
//! firmware's, and what it cannot hold it asks for. [`LogService::want`] says what the host
//! should read next (the list, or a range of one log); the host hands it in with
//! [`LogService::on_list`] / [`LogService::on_data`] at the step boundary, and the firmware sends
//! the answers through its outbox (its sequence numbers, its signing). Nothing is buffered
//! beyond one step's frames: no heap, a fixed list.
//!
//! Log ids count from 0 in the host's order (oldest first). LOG_ERASE is refused with a
//! STATUSTEXT (the SITL keeps its logs); a request for an unknown log or past its end is
//! answered with a LOG_DATA of count 0 (the protocol's "end of log").

use crate::link::outbox::{Outbox, CAPACITY};
use crate::text;
use mavlink::dialects::common::*;

/// Logs listed at most (the oldest beyond are not offered).
pub const MAX_LOGS: usize = 32;
/// Data bytes in one LOG_DATA.
pub const DATA_LEN: usize = 90;
/// LOG_DATA frames sent per step at most (a tlog of 1 MB downloads in ~1.5 s at 1000 steps/s).
pub const FRAMES_PER_STEP: usize = 8;
/// Outbox frames left free for telemetry and replies.
const MARGIN: usize = 16;

/// One log as the host lists it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LogInfo {
    /// Size [bytes].
    pub size_bytes: u32,
    /// UTC time of its start [s since the UNIX epoch] (0: unknown).
    pub time_utc_s: u32,
}

/// What the host should read for the protocol now.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogWant {
    /// The list of logs ([`LogService::on_list`]).
    List,
    /// Up to `len` bytes of log `id` from byte `ofs` ([`LogService::on_data`]).
    Data {
        /// Log id (index in the host's list).
        id: u16,
        /// First byte.
        ofs: u32,
        /// Bytes wanted at most.
        len: u32,
    },
}

/// A LOG_REQUEST_LIST being answered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct ListJob {
    /// Next id to send.
    next: u16,
    /// Last id asked for (0xffff: the last log).
    last: u16,
    /// The host's list has been read for this request.
    listed: bool,
}

/// A LOG_REQUEST_DATA being answered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct DataJob {
    id: u16,
    /// Next byte to send.
    ofs: u32,
    /// One past the last byte asked for.
    end: u32,
}

/// The protocol's state: the list last read, and what is being answered.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LogService {
    logs: [LogInfo; MAX_LOGS],
    count: u16,
    list: Option<ListJob>,
    data: Option<DataJob>,
}

impl LogService {
    /// Nothing asked yet.
    pub const fn new() -> Self {
        Self {
            logs: [LogInfo {
                size_bytes: 0,
                time_utc_s: 0,
            }; MAX_LOGS],
            count: 0,
            list: None,
            data: None,
        }
    }

    /// A LOG_* request from a ground station (other messages are ignored).
    pub fn handle(&mut self, msg: &MavMessage, tx: &mut Outbox) {
        match msg {
            MavMessage::LOG_REQUEST_LIST(r) => {
                self.list = Some(ListJob {
                    next: r.start,
                    last: r.end.max(r.start),
                    listed: false,
                });
            }
            MavMessage::LOG_REQUEST_DATA(r) => {
                self.data = Some(DataJob {
                    id: r.id,
                    ofs: r.ofs,
                    end: r.ofs.saturating_add(r.count),
                });
            }
            MavMessage::LOG_REQUEST_END(_) => self.data = None,
            MavMessage::LOG_ERASE(_) => tx.statustext(
                MavSeverity::MAV_SEVERITY_WARNING,
                text!("Log erase refused: the SITL keeps its tlogs"),
            ),
            _ => {}
        }
    }

    /// What the host should read now, if anything: the list first, then data.
    pub fn want(&self) -> Option<LogWant> {
        if self.list.is_some_and(|l| !l.listed) {
            return Some(LogWant::List);
        }
        let d = self.data?;
        Some(LogWant::Data {
            id: d.id,
            ofs: d.ofs,
            len: (d.end - d.ofs).min((FRAMES_PER_STEP * DATA_LEN) as u32),
        })
    }

    /// The host's list of logs (oldest first; beyond [`MAX_LOGS`] ignored): LOG_ENTRY for each
    /// id asked for, as many as the outbox has room for this step (the rest in later steps,
    /// from [`LogService::poll`]).
    pub fn on_list(&mut self, logs: &[LogInfo], tx: &mut Outbox) {
        let n = logs.len().min(MAX_LOGS);
        self.logs[..n].copy_from_slice(&logs[..n]);
        self.count = n as u16;
        if let Some(l) = self.list.as_mut() {
            l.listed = true;
        }
        self.poll(tx);
    }

    /// Continue a listing the outbox had no room for.
    pub fn poll(&mut self, tx: &mut Outbox) {
        let Some(mut job) = self.list.filter(|l| l.listed) else {
            return;
        };
        if self.count == 0 {
            // No logs: one entry saying so (MAVSDK and QGroundControl wait for it).
            tx.send(&self.entry(0));
            self.list = None;
            return;
        }
        let last = job.last.min(self.count - 1);
        while job.next <= last && tx.len() + MARGIN < CAPACITY {
            tx.send(&self.entry(job.next));
            job.next += 1;
        }
        self.list = (job.next <= last).then_some(job);
    }

    fn entry(&self, id: u16) -> MavMessage {
        let info = self.logs.get(id as usize).copied().unwrap_or_default();
        MavMessage::LOG_ENTRY(LOG_ENTRY_DATA {
            time_utc: info.time_utc_s,
            size: if self.count == 0 { 0 } else { info.size_bytes },
            id,
            num_logs: self.count,
            last_log_num: self.count.saturating_sub(1),
        })
    }

    /// The bytes the host read for [`LogWant::Data`] (`None`: no such log). Each 90 bytes is
    /// one LOG_DATA; fewer bytes than wanted is the end of the log: a LOG_DATA of count 0 when
    /// nothing was left, and the request is done.
    pub fn on_data(&mut self, id: u16, ofs: u32, bytes: Option<&[u8]>, tx: &mut Outbox) {
        let Some(mut job) = self.data.filter(|d| d.id == id && d.ofs == ofs) else {
            return;
        };
        let wanted = (job.end - job.ofs).min((FRAMES_PER_STEP * DATA_LEN) as u32) as usize;
        let bytes = bytes.unwrap_or(&[]);
        let bytes = &bytes[..bytes.len().min(wanted)];
        if bytes.is_empty() {
            tx.send(&data_frame(id, ofs, &[]));
            self.data = None;
            return;
        }
        for chunk in bytes.chunks(DATA_LEN) {
            tx.send(&data_frame(id, job.ofs, chunk));
            job.ofs += chunk.len() as u32;
        }
        let done = bytes.len() < wanted || job.ofs >= job.end;
        self.data = (!done).then_some(job);
    }
}

fn data_frame(id: u16, ofs: u32, chunk: &[u8]) -> MavMessage {
    let mut data = [0u8; DATA_LEN];
    data[..chunk.len()].copy_from_slice(chunk);
    MavMessage::LOG_DATA(LOG_DATA_DATA {
        ofs,
        id,
        count: chunk.len() as u8,
        data,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::vec::Vec;

    fn drain(tx: &mut Outbox) -> Vec<MavMessage> {
        tx.drain_messages()
    }

    fn list(start: u16, end: u16) -> MavMessage {
        MavMessage::LOG_REQUEST_LIST(LOG_REQUEST_LIST_DATA {
            start,
            end,
            target_system: 1,
            target_component: 1,
        })
    }

    fn data(id: u16, ofs: u32, count: u32) -> MavMessage {
        MavMessage::LOG_REQUEST_DATA(LOG_REQUEST_DATA_DATA {
            id,
            ofs,
            count,
            target_system: 1,
            target_component: 1,
        })
    }

    #[test]
    fn test_list_answers_each_entry_or_one_saying_none() {
        let mut s = LogService::new();
        let mut tx = Outbox::new(1, 1);
        assert_eq!(s.want(), None);
        s.handle(&list(0, 0xffff), &mut tx);
        assert_eq!(s.want(), Some(LogWant::List));
        let logs = [
            LogInfo {
                size_bytes: 1000,
                time_utc_s: 5,
            },
            LogInfo {
                size_bytes: 20,
                time_utc_s: 6,
            },
        ];
        s.on_list(&logs, &mut tx);
        assert_eq!(s.want(), None);
        let got = drain(&mut tx);
        let entries: Vec<_> = got
            .iter()
            .map(|m| match m {
                MavMessage::LOG_ENTRY(e) => (e.id, e.num_logs, e.last_log_num, e.size),
                other => panic!("{other:?}"),
            })
            .collect();
        assert_eq!(entries, [(0, 2, 1, 1000), (1, 2, 1, 20)]);
        s.handle(&list(0, 0xffff), &mut tx);
        s.on_list(&[], &mut tx);
        assert!(matches!(
            drain(&mut tx)[..],
            [MavMessage::LOG_ENTRY(LOG_ENTRY_DATA { num_logs: 0, .. })]
        ));
    }

    #[test]
    fn test_data_in_90_byte_frames_until_the_end_of_the_log() {
        let mut s = LogService::new();
        let mut tx = Outbox::new(1, 1);
        let log: Vec<u8> = (0..1000u32).map(|i| i as u8).collect();
        s.handle(&data(0, 0, u32::MAX), &mut tx);
        let mut got = Vec::new();
        let mut steps = 0;
        while let Some(LogWant::Data { id, ofs, len }) = s.want() {
            assert_eq!(id, 0);
            assert!(len as usize <= FRAMES_PER_STEP * DATA_LEN);
            let from = (ofs as usize).min(log.len());
            let to = (ofs as usize + len as usize).min(log.len());
            s.on_data(id, ofs, Some(&log[from..to]), &mut tx);
            for m in drain(&mut tx) {
                let MavMessage::LOG_DATA(d) = m else {
                    panic!("{m:?}")
                };
                assert_eq!(d.ofs as usize, got.len());
                got.extend_from_slice(&d.data[..d.count as usize]);
            }
            steps += 1;
        }
        assert_eq!(got, log);
        assert_eq!(steps, 2);
        // Past the end, or a log that is not there: count 0.
        s.handle(&data(0, 1000, 90), &mut tx);
        s.on_data(0, 1000, Some(&[]), &mut tx);
        s.handle(&data(9, 0, 90), &mut tx);
        s.on_data(9, 0, None, &mut tx);
        let ends: Vec<_> = drain(&mut tx)
            .into_iter()
            .map(|m| match m {
                MavMessage::LOG_DATA(d) => (d.id, d.ofs, d.count),
                other => panic!("{other:?}"),
            })
            .collect();
        assert_eq!(ends, [(0, 1000, 0), (9, 0, 0)]);
        assert_eq!(s.want(), None);
        // LOG_REQUEST_END stops a transfer.
        s.handle(&data(0, 0, 500), &mut tx);
        s.handle(
            &MavMessage::LOG_REQUEST_END(LOG_REQUEST_END_DATA {
                target_system: 1,
                target_component: 1,
            }),
            &mut tx,
        );
        assert_eq!(s.want(), None);
    }
}
