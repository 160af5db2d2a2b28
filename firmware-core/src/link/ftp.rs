//! MAVLink FTP (FILE_TRANSFER_PROTOCOL), onboard side: a read-only file system of one virtual
//! file, `@PARAM/param.pck` (the parameter table, [`ParamPck`]; `?withdefaults=1` adds the
//! defaults), which MAVProxy and QGroundControl download at connect instead of the slower
//! PARAM_REQUEST_LIST. Every request gets an answer at once: ACK, or NAK with the reason (file not
//! found, read-only, unknown opcode...), so no client waits for a timeout.
//!
//! Sessions are the client's: a reply carries the session id of its request (MAVProxy picks its
//! own ids; QGroundControl uses the one the ACK of its open carries, which is its own). A few
//! sessions are open at once; when all are taken, opening evicts the least recently used one (a
//! client that went away never terminates its session). Replies go to the requester.

use crate::link::outbox::{Outbox, CAPACITY};
use crate::link::param_protocol::ParamPck;
use crate::params::ParamStore;
use mavlink::dialects::common::{MavMessage, FILE_TRANSFER_PROTOCOL_DATA};

/// Bytes of the FTP header inside FILE_TRANSFER_PROTOCOL.payload.
const HEADER_LEN: usize = 12;
/// Data bytes after the header.
pub const DATA_LEN: usize = 251 - HEADER_LEN;
/// Sessions open at once.
pub const MAX_SESSIONS: usize = 4;
/// Frames one BurstReadFile request answers with at most (the client asks for the next burst).
const BURST_FRAMES: usize = 8;
/// Outbox frames a burst leaves free for telemetry and replies.
const BURST_MARGIN: usize = 16;

/// Opcodes (MAVLink FTP).
mod op {
    pub const TERMINATE_SESSION: u8 = 1;
    pub const RESET_SESSIONS: u8 = 2;
    pub const LIST_DIRECTORY: u8 = 3;
    pub const OPEN_FILE_RO: u8 = 4;
    pub const READ_FILE: u8 = 5;
    pub const CREATE_FILE: u8 = 6;
    pub const WRITE_FILE: u8 = 7;
    pub const REMOVE_FILE: u8 = 8;
    pub const CREATE_DIRECTORY: u8 = 9;
    pub const REMOVE_DIRECTORY: u8 = 10;
    pub const OPEN_FILE_WO: u8 = 11;
    pub const TRUNCATE_FILE: u8 = 12;
    pub const RENAME: u8 = 13;
    pub const BURST_READ_FILE: u8 = 15;
    pub const ACK: u8 = 128;
    pub const NAK: u8 = 129;
}

/// NAK error codes (MAVLink FTP).
mod err {
    pub const INVALID_SESSION: u8 = 4;
    pub const END_OF_FILE: u8 = 6;
    pub const UNKNOWN_COMMAND: u8 = 7;
    pub const FILE_PROTECTED: u8 = 9;
    pub const FILE_NOT_FOUND: u8 = 10;
}

/// A request, as the header and data of FILE_TRANSFER_PROTOCOL.payload carry it.
struct Request<'a> {
    seq: u16,
    session: u8,
    opcode: u8,
    size: u8,
    offset: u32,
    /// The data the size names (a path, for opens and listings).
    data: &'a [u8],
}

impl<'a> Request<'a> {
    fn parse(payload: &'a [u8; 251]) -> Self {
        let size = payload[4];
        Self {
            seq: u16::from_le_bytes([payload[0], payload[1]]),
            session: payload[2],
            opcode: payload[3],
            size,
            offset: u32::from_le_bytes([payload[8], payload[9], payload[10], payload[11]]),
            data: &payload[HEADER_LEN..HEADER_LEN + usize::from(size).min(DATA_LEN)],
        }
    }

    /// The data as a path: up to the first NUL, without a leading '/'.
    fn path(&self) -> &'a [u8] {
        let end = self
            .data
            .iter()
            .position(|b| *b == 0)
            .unwrap_or(self.data.len());
        let p = &self.data[..end];
        p.strip_prefix(b"/").unwrap_or(p)
    }
}

/// The one file there is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum File {
    /// `@PARAM/param.pck`.
    ParamPck(ParamPck),
}

/// Directory of the parameter file, and its name in it.
const PARAM_DIR: &[u8] = b"@PARAM";
const PARAM_FILE: &[u8] = b"param.pck";

impl File {
    /// The file at `path` ("@PARAM/param.pck", with an optional "?withdefaults=0|1").
    fn at(path: &[u8]) -> Option<File> {
        let (name, query) = match path.iter().position(|b| *b == b'?') {
            Some(q) => (&path[..q], Some(&path[q + 1..])),
            None => (path, None),
        };
        let file = name.strip_prefix(PARAM_DIR)?.strip_prefix(b"/")?;
        if file != PARAM_FILE {
            return None;
        }
        let with_defaults = match query {
            None | Some(b"withdefaults=0") => false,
            Some(b"withdefaults=1") => true,
            Some(_) => return None,
        };
        Some(File::ParamPck(ParamPck { with_defaults }))
    }

    fn len(&self, store: &ParamStore) -> usize {
        match self {
            File::ParamPck(p) => p.len(store),
        }
    }

    fn read(&self, store: &ParamStore, offset: usize, out: &mut [u8]) -> usize {
        match self {
            File::ParamPck(p) => p.read(store, offset, out),
        }
    }
}

/// An open session.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Session {
    /// The client (system, component) and its session id.
    client: (u8, u8),
    id: u8,
    file: File,
    /// For eviction: the server's use counter when last used.
    last_used: u32,
}

/// The FTP server: its open sessions.
#[derive(Clone, Debug, Default)]
pub struct FtpServer {
    sessions: [Option<Session>; MAX_SESSIONS],
    uses: u32,
}

/// A reply to `req`: `opcode` (ACK or NAK) with `data`, at `offset`.
fn reply(
    req: &Request<'_>,
    to: (u8, u8),
    opcode: u8,
    offset: u32,
    burst_complete: bool,
    data: &[u8],
) -> MavMessage {
    let mut payload = [0u8; 251];
    payload[..2].copy_from_slice(&req.seq.wrapping_add(1).to_le_bytes());
    payload[2] = req.session;
    payload[3] = opcode;
    payload[4] = data.len() as u8;
    payload[5] = req.opcode;
    payload[6] = u8::from(burst_complete);
    payload[8..12].copy_from_slice(&offset.to_le_bytes());
    payload[HEADER_LEN..HEADER_LEN + data.len()].copy_from_slice(data);
    MavMessage::FILE_TRANSFER_PROTOCOL(FILE_TRANSFER_PROTOCOL_DATA {
        target_network: 0,
        target_system: to.0,
        target_component: to.1,
        payload,
    })
}

fn nak(req: &Request<'_>, to: (u8, u8), error: u8) -> MavMessage {
    reply(req, to, op::NAK, req.offset, false, &[error])
}

fn ack(req: &Request<'_>, to: (u8, u8), data: &[u8]) -> MavMessage {
    reply(req, to, op::ACK, req.offset, false, data)
}

impl FtpServer {
    /// No session open.
    pub const fn new() -> Self {
        Self {
            sessions: [None; MAX_SESSIONS],
            uses: 0,
        }
    }

    /// Sessions open.
    pub fn open_sessions(&self) -> usize {
        self.sessions.iter().flatten().count()
    }

    /// One FILE_TRANSFER_PROTOCOL from the client `from` (system, component); the answer goes
    /// out through `tx`. `store` is the parameter table the file shows.
    pub fn handle(
        &mut self,
        msg: &FILE_TRANSFER_PROTOCOL_DATA,
        from: (u8, u8),
        store: &ParamStore,
        tx: &mut Outbox,
    ) {
        let req = Request::parse(&msg.payload);
        self.uses = self.uses.wrapping_add(1);
        match req.opcode {
            op::OPEN_FILE_RO => {
                let m = match File::at(req.path()) {
                    Some(file) => {
                        self.open(from, req.session, file);
                        let len = file.len(store) as u32;
                        reply(&req, from, op::ACK, 0, false, &len.to_le_bytes())
                    }
                    None => nak(&req, from, err::FILE_NOT_FOUND),
                };
                tx.send(&m);
            }
            op::READ_FILE | op::BURST_READ_FILE => self.read(&req, from, store, tx),
            op::TERMINATE_SESSION => {
                let m = match self.find(from, req.session) {
                    Some(i) => {
                        self.sessions[i] = None;
                        ack(&req, from, &[])
                    }
                    None => nak(&req, from, err::INVALID_SESSION),
                };
                tx.send(&m);
            }
            op::RESET_SESSIONS => {
                for s in self.sessions.iter_mut() {
                    if s.is_some_and(|s| s.client == from) {
                        *s = None;
                    }
                }
                tx.send(&ack(&req, from, &[]));
            }
            op::LIST_DIRECTORY => tx.send(&self.list(&req, from, store)),
            op::CREATE_FILE
            | op::WRITE_FILE
            | op::REMOVE_FILE
            | op::CREATE_DIRECTORY
            | op::REMOVE_DIRECTORY
            | op::OPEN_FILE_WO
            | op::TRUNCATE_FILE
            | op::RENAME => tx.send(&nak(&req, from, err::FILE_PROTECTED)),
            // ListDirectoryWithTime, CalcFileCRC32, and anything else: unknown here (MAVProxy
            // falls back to a plain listing).
            _ => tx.send(&nak(&req, from, err::UNKNOWN_COMMAND)),
        }
    }

    /// Open (or reopen) the client's session `id` on `file`; evicts the least recently used
    /// session when all are taken.
    fn open(&mut self, client: (u8, u8), id: u8, file: File) {
        let slot = self.find(client, id).unwrap_or_else(|| {
            self.sessions
                .iter()
                .position(Option::is_none)
                .unwrap_or_else(|| {
                    let mut oldest = 0;
                    for (i, s) in self.sessions.iter().enumerate() {
                        let age = |k: usize| {
                            self.sessions[k].map_or(0, |s| self.uses.wrapping_sub(s.last_used))
                        };
                        if s.is_some() && age(i) > age(oldest) {
                            oldest = i;
                        }
                    }
                    oldest
                })
        });
        self.sessions[slot] = Some(Session {
            client,
            id,
            file,
            last_used: self.uses,
        });
    }

    fn find(&self, client: (u8, u8), id: u8) -> Option<usize> {
        self.sessions
            .iter()
            .position(|s| s.is_some_and(|s| s.client == client && s.id == id))
    }

    /// ReadFile (one reply) or BurstReadFile (replies until the end of the file or of the
    /// burst, the last flagged burst_complete); NAK EndOfFile at or past the end.
    fn read(&mut self, req: &Request<'_>, from: (u8, u8), store: &ParamStore, tx: &mut Outbox) {
        let Some(i) = self.find(from, req.session) else {
            tx.send(&nak(req, from, err::INVALID_SESSION));
            return;
        };
        let session = self.sessions[i].as_mut().expect("found above");
        session.last_used = self.uses;
        let file = session.file;
        let chunk = match usize::from(req.size) {
            0 => DATA_LEN,
            n => n.min(DATA_LEN),
        };
        let len = file.len(store);
        let mut offset = req.offset as usize;
        if offset >= len {
            tx.send(&nak(req, from, err::END_OF_FILE));
            return;
        }
        let frames = if req.opcode == op::BURST_READ_FILE {
            let room = CAPACITY.saturating_sub(tx.len() + BURST_MARGIN);
            room.clamp(1, BURST_FRAMES)
        } else {
            1
        };
        let mut buf = [0u8; DATA_LEN];
        for k in 0..frames {
            let n = file.read(store, offset, &mut buf[..chunk]);
            let end = offset + n >= len;
            let complete = req.opcode == op::BURST_READ_FILE && (end || k + 1 == frames);
            tx.send(&reply(
                req,
                from,
                op::ACK,
                offset as u32,
                complete,
                &buf[..n],
            ));
            offset += n;
            if end {
                break;
            }
        }
    }

    /// ListDirectory: "/" holds the directory @PARAM, which holds param.pck; entries from the
    /// request's offset (an entry index), NAK EndOfFile past the last.
    fn list(&self, req: &Request<'_>, from: (u8, u8), store: &ParamStore) -> MavMessage {
        let path = req.path();
        let mut data = [0u8; DATA_LEN];
        let entry: &[u8] = match path {
            b"" | b"." => PARAM_DIR,
            p if p == PARAM_DIR || p.strip_suffix(b"/") == Some(PARAM_DIR) => PARAM_FILE,
            _ => return nak(req, from, err::FILE_NOT_FOUND),
        };
        if req.offset > 0 {
            return nak(req, from, err::END_OF_FILE);
        }
        let n = if entry == PARAM_DIR {
            data[0] = b'D';
            data[1..1 + entry.len()].copy_from_slice(entry);
            1 + entry.len()
        } else {
            // "F<name>\t<size>"
            let mut w = Cursor {
                buf: &mut data,
                len: 0,
            };
            let size = ParamPck {
                with_defaults: false,
            }
            .len(store);
            let _ = core::fmt::Write::write_fmt(&mut w, format_args!("F{}\t{}", "param.pck", size));
            w.len
        };
        // Entries end with NUL (data is zeroed past n).
        ack(req, from, &data[..n + 1])
    }
}

/// `write!` into a byte buffer (cut when full).
struct Cursor<'a> {
    buf: &'a mut [u8],
    len: usize,
}

impl core::fmt::Write for Cursor<'_> {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        let b = s.as_bytes();
        let n = b.len().min(self.buf.len() - self.len);
        self.buf[self.len..self.len + n].copy_from_slice(&b[..n]);
        self.len += n;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::vec::Vec;

    const CLIENT: (u8, u8) = (255, 190);

    fn request(
        seq: u16,
        session: u8,
        opcode: u8,
        offset: u32,
        data: &[u8],
        size: u8,
    ) -> FILE_TRANSFER_PROTOCOL_DATA {
        let mut payload = [0u8; 251];
        payload[..2].copy_from_slice(&seq.to_le_bytes());
        payload[2] = session;
        payload[3] = opcode;
        payload[4] = size;
        payload[8..12].copy_from_slice(&offset.to_le_bytes());
        payload[HEADER_LEN..HEADER_LEN + data.len()].copy_from_slice(data);
        FILE_TRANSFER_PROTOCOL_DATA {
            target_network: 0,
            target_system: 1,
            target_component: 1,
            payload,
        }
    }

    /// A reply's (seq, session, opcode, size, req_opcode, burst_complete, offset, data).
    type Reply = (u16, u8, u8, u8, u8, u8, u32, Vec<u8>);

    fn replies(tx: &mut Outbox) -> Vec<Reply> {
        tx.drain_messages()
            .into_iter()
            .map(|m| match m {
                MavMessage::FILE_TRANSFER_PROTOCOL(f) => {
                    assert_eq!((f.target_system, f.target_component), CLIENT);
                    let p = f.payload;
                    (
                        u16::from_le_bytes([p[0], p[1]]),
                        p[2],
                        p[3],
                        p[4],
                        p[5],
                        p[6],
                        u32::from_le_bytes([p[8], p[9], p[10], p[11]]),
                        p[12..12 + p[4] as usize].to_vec(),
                    )
                }
                other => panic!("{other:?}"),
            })
            .collect()
    }

    fn path_request(seq: u16, session: u8, opcode: u8, path: &str) -> FILE_TRANSFER_PROTOCOL_DATA {
        request(seq, session, opcode, 0, path.as_bytes(), path.len() as u8)
    }

    #[test]
    fn test_mavproxy_param_download_open_burst_to_eof_terminate() {
        // GIVEN the server and the parameter table
        let store = ParamStore::new();
        let mut ftp = FtpServer::new();
        let mut tx = Outbox::new(1, 1);
        let want_len = ParamPck {
            with_defaults: true,
        }
        .len(&store);
        // WHEN MAVProxy opens @PARAM/param.pck?withdefaults=1 in its session 58
        let open = path_request(0, 58, op::OPEN_FILE_RO, "@PARAM/param.pck?withdefaults=1");
        ftp.handle(&open, CLIENT, &store, &mut tx);
        // THEN ACK with the file size, seq + 1, in its session
        let r = replies(&mut tx);
        assert_eq!(r.len(), 1);
        let (seq, session, opcode, size, req_op, _, _, data) = r[0].clone();
        assert_eq!(
            (seq, session, opcode, size, req_op),
            (1, 58, op::ACK, 4, op::OPEN_FILE_RO)
        );
        assert_eq!(
            u32::from_le_bytes([data[0], data[1], data[2], data[3]]) as usize,
            want_len
        );
        // WHEN it burst-reads from 0, and on from where each burst completed, as MAVProxy does
        let mut file = Vec::new();
        let mut seq = 1u16;
        loop {
            let burst = request(seq, 58, op::BURST_READ_FILE, file.len() as u32, &[], 239);
            ftp.handle(&burst, CLIENT, &store, &mut tx);
            seq += 1;
            let r = replies(&mut tx);
            if r[0].2 == op::NAK {
                assert_eq!(r[0].7, [err::END_OF_FILE]);
                break;
            }
            let mut eof = false;
            for (i, (_, s, opcode, size, req_op, complete, offset, data)) in r.iter().enumerate() {
                assert_eq!((*s, *opcode, *req_op), (58, op::ACK, op::BURST_READ_FILE));
                assert_eq!(*offset as usize, file.len());
                file.extend_from_slice(data);
                assert_eq!(
                    *complete == 1,
                    i + 1 == r.len(),
                    "only the last is complete"
                );
                eof = (*size as usize) < 239;
            }
            if eof {
                break;
            }
        }
        // THEN it has the whole file
        let mut expect = std::vec![0u8; want_len];
        ParamPck {
            with_defaults: true,
        }
        .read(&store, 0, &mut expect);
        assert_eq!(file, expect);
        // AND TerminateSession closes the session, a second time is an invalid session
        ftp.handle(
            &request(seq, 58, op::TERMINATE_SESSION, 0, &[], 0),
            CLIENT,
            &store,
            &mut tx,
        );
        assert_eq!(replies(&mut tx)[0].2, op::ACK);
        assert_eq!(ftp.open_sessions(), 0);
        ftp.handle(
            &request(seq, 58, op::TERMINATE_SESSION, 0, &[], 0),
            CLIENT,
            &store,
            &mut tx,
        );
        assert_eq!(replies(&mut tx)[0].7, [err::INVALID_SESSION]);
    }

    #[test]
    fn test_every_other_request_is_answered_at_once() {
        let store = ParamStore::new();
        let mut ftp = FtpServer::new();
        let mut tx = Outbox::new(1, 1);
        let cases: [(FILE_TRANSFER_PROTOCOL_DATA, u8); 7] = [
            (
                path_request(0, 1, op::OPEN_FILE_RO, "@SYS/uarts.txt"),
                err::FILE_NOT_FOUND,
            ),
            (
                path_request(0, 1, op::OPEN_FILE_RO, "@PARAM/param.pck?x=1"),
                err::FILE_NOT_FOUND,
            ),
            (
                path_request(0, 1, op::CREATE_FILE, "@PARAM/x"),
                err::FILE_PROTECTED,
            ),
            (
                path_request(0, 1, op::REMOVE_FILE, "@PARAM/param.pck"),
                err::FILE_PROTECTED,
            ),
            (path_request(0, 1, 16, "/"), err::UNKNOWN_COMMAND),
            (path_request(0, 1, 200, ""), err::UNKNOWN_COMMAND),
            (
                request(0, 9, op::READ_FILE, 0, &[], 100),
                err::INVALID_SESSION,
            ),
        ];
        for (req, error) in cases {
            ftp.handle(&req, CLIENT, &store, &mut tx);
            let r = replies(&mut tx);
            assert_eq!(r.len(), 1);
            assert_eq!(
                (r[0].2, r[0].7.clone()),
                (op::NAK, std::vec![error]),
                "{:?}",
                req.payload[3]
            );
        }
    }

    #[test]
    fn test_listing_shows_the_parameter_file() {
        let store = ParamStore::new();
        let mut ftp = FtpServer::new();
        let mut tx = Outbox::new(1, 1);
        ftp.handle(
            &path_request(0, 1, op::LIST_DIRECTORY, "/"),
            CLIENT,
            &store,
            &mut tx,
        );
        assert_eq!(replies(&mut tx)[0].7, b"D@PARAM\0");
        ftp.handle(
            &path_request(0, 1, op::LIST_DIRECTORY, "@PARAM"),
            CLIENT,
            &store,
            &mut tx,
        );
        let size = ParamPck {
            with_defaults: false,
        }
        .len(&store);
        assert_eq!(
            replies(&mut tx)[0].7,
            std::format!("Fparam.pck\t{size}\0").as_bytes()
        );
        let mut next = path_request(1, 1, op::LIST_DIRECTORY, "/");
        next.payload[8] = 1;
        ftp.handle(&next, CLIENT, &store, &mut tx);
        assert_eq!(replies(&mut tx)[0].7, [err::END_OF_FILE]);
        ftp.handle(
            &path_request(0, 1, op::LIST_DIRECTORY, "@SYS"),
            CLIENT,
            &store,
            &mut tx,
        );
        assert_eq!(replies(&mut tx)[0].7, [err::FILE_NOT_FOUND]);
    }

    #[test]
    fn test_sessions_are_per_client_and_the_oldest_is_evicted_when_full() {
        let store = ParamStore::new();
        let mut ftp = FtpServer::new();
        let mut tx = Outbox::new(1, 1);
        let open = |id| path_request(0, id, op::OPEN_FILE_RO, "@PARAM/param.pck");
        for id in 0..MAX_SESSIONS as u8 + 1 {
            ftp.handle(&open(id), CLIENT, &store, &mut tx);
        }
        assert_eq!(ftp.open_sessions(), MAX_SESSIONS);
        // Session 0 was the oldest: gone; the newest reads.
        ftp.handle(
            &request(0, 0, op::READ_FILE, 0, &[], 10),
            CLIENT,
            &store,
            &mut tx,
        );
        ftp.handle(
            &request(0, MAX_SESSIONS as u8, op::READ_FILE, 0, &[], 10),
            CLIENT,
            &store,
            &mut tx,
        );
        let r = replies(&mut tx);
        let tail = &r[r.len() - 2..];
        assert_eq!(tail[0].7, [err::INVALID_SESSION]);
        assert_eq!((tail[1].2, tail[1].3), (op::ACK, 10));
        // Another client's session id 1 is not this client's: an invalid session, told to it.
        let mut other = Outbox::new(1, 1);
        ftp.handle(
            &request(0, 1, op::READ_FILE, 0, &[], 10),
            (250, 1),
            &store,
            &mut other,
        );
        match &other.drain_messages()[..] {
            [MavMessage::FILE_TRANSFER_PROTOCOL(f)] => {
                assert_eq!((f.target_system, f.target_component), (250, 1));
                assert_eq!(
                    (f.payload[3], f.payload[12]),
                    (op::NAK, err::INVALID_SESSION)
                );
            }
            other => panic!("{other:?}"),
        }
    }
}
