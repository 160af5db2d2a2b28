//! The parameter store's writer thread: the loop hands it every new store text and goes on; the
//! thread writes it durably ([`ParamFile::write`]: fsync of the file and of the directory,
//! ~12 ms on the dev machine's ext4) and reports which generation is on disk. The loop holds the
//! PARAM_VALUE frames queued since a change until that change's generation is written
//! ([`AckGate`]), so an acknowledged value is on disk and the control loop never waits for an
//! fsync. Texts coalesce: a newer one replaces one whose write has not started (each text is the
//! whole store, so the newer one carries every older change).

use super::param_store::ParamFile;
use std::collections::VecDeque;
use std::net::SocketAddr;
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Most datagrams held for a save at once; beyond, the newest are dropped (and counted): a
/// ground station that gets no acknowledgement retries.
pub const MAX_HELD_DATAGRAMS: usize = 8192;

/// How far the writer has got.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Progress {
    /// Highest generation on disk.
    pub written: u64,
    /// Highest generation whose write failed (its acknowledgements are dropped).
    pub failed: u64,
    /// Successful writes.
    pub saves: u64,
    /// Failed writes.
    pub errors: u64,
}

#[derive(Default)]
struct State {
    pending: Option<(u64, String)>,
    busy: bool,
    stop: bool,
    progress: Progress,
}

struct Shared {
    state: Mutex<State>,
    wake: Condvar,
}

/// The writer thread.
pub struct ParamWriter {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

impl ParamWriter {
    /// Start the thread writing to `file`'s path.
    pub fn start(file: ParamFile) -> std::io::Result<Self> {
        let shared = Arc::new(Shared {
            state: Mutex::new(State::default()),
            wake: Condvar::new(),
        });
        let worker = shared.clone();
        let thread = std::thread::Builder::new()
            .name("sitl-params".into())
            .spawn(move || run(&worker, &file))?;
        Ok(Self {
            shared,
            thread: Some(thread),
        })
    }

    /// Write generation `generation`'s store `text` (replacing a text not yet started).
    pub fn submit(&self, generation: u64, text: String) {
        let mut s = lock(&self.shared);
        s.pending = Some((generation, text));
        self.shared.wake.notify_all();
    }

    /// How far the writer has got.
    pub fn progress(&self) -> Progress {
        lock(&self.shared).progress
    }

    /// Wait until every submitted text is written (or failed).
    pub fn flush(&self) -> Progress {
        let mut s = lock(&self.shared);
        while s.pending.is_some() || s.busy {
            s = self
                .shared
                .wake
                .wait(s)
                .unwrap_or_else(|poisoned| poisoned.into_inner());
        }
        s.progress
    }
}

impl Drop for ParamWriter {
    fn drop(&mut self) {
        self.flush();
        lock(&self.shared).stop = true;
        self.shared.wake.notify_all();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn lock(shared: &Shared) -> std::sync::MutexGuard<'_, State> {
    shared
        .state
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn run(shared: &Shared, file: &ParamFile) {
    loop {
        let (generation, text) = {
            let mut s = lock(shared);
            loop {
                if let Some(job) = s.pending.take() {
                    s.busy = true;
                    break job;
                }
                if s.stop {
                    return;
                }
                s = shared
                    .wake
                    .wait(s)
                    .unwrap_or_else(|poisoned| poisoned.into_inner());
            }
        };
        let result = file.write(&text);
        let mut s = lock(shared);
        match result {
            Ok(()) => {
                s.progress.written = generation;
                s.progress.saves += 1;
            }
            Err(e) => {
                tracing::warn!(
                    "cannot save parameters to {}: {e}; their PARAM_VALUE replies are dropped \
                     (the ground station retries), the values stay in effect until exit",
                    file.path().display()
                );
                s.progress.failed = generation;
                s.progress.errors += 1;
            }
        }
        s.busy = false;
        shared.wake.notify_all();
    }
}

/// One datagram waiting for a generation to be on disk.
struct Held {
    generation: u64,
    since: Instant,
    endpoint: usize,
    addr: SocketAddr,
    bytes: Vec<u8>,
}

/// The loop's side: which generation the latest change is, the datagrams held for it, and what
/// became of them.
#[derive(Default)]
pub struct AckGate {
    submitted: u64,
    held: VecDeque<Held>,
    /// Datagrams that waited for a save.
    pub held_total: u64,
    /// Datagrams dropped: their save failed, or too many were waiting.
    pub dropped: u64,
    /// Longest wait of a released datagram.
    pub longest_wait: Duration,
}

impl AckGate {
    /// A new generation: the store changed this step. Returns its number.
    pub fn next_generation(&mut self) -> u64 {
        self.submitted += 1;
        self.submitted
    }

    /// Whether a PARAM_VALUE queued now must wait: a generation is not yet on disk.
    pub fn must_hold(&self, p: &Progress) -> bool {
        self.submitted > p.written.max(p.failed)
    }

    /// Hold a datagram for the latest generation.
    pub fn hold(&mut self, endpoint: usize, addr: SocketAddr, bytes: &[u8]) {
        if self.held.len() >= MAX_HELD_DATAGRAMS {
            self.dropped += 1;
            return;
        }
        self.held_total += 1;
        self.held.push_back(Held {
            generation: self.submitted,
            since: Instant::now(),
            endpoint,
            addr,
            bytes: bytes.to_vec(),
        });
    }

    /// Datagrams whose generation is on disk, in order, for `send`; those whose write failed are
    /// dropped.
    pub fn release(&mut self, p: &Progress, mut send: impl FnMut(usize, SocketAddr, &[u8])) {
        while let Some(h) = self.held.front() {
            if h.generation <= p.written {
                self.longest_wait = self.longest_wait.max(h.since.elapsed());
                send(h.endpoint, h.addr, &h.bytes);
            } else if h.generation <= p.failed {
                self.dropped += 1;
            } else {
                break;
            }
            self.held.pop_front();
        }
    }

    /// Datagrams waiting now.
    pub fn waiting(&self) -> usize {
        self.held.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::param_store::{ParamFile, FILE_NAME};
    use firmware_core::params::ParamStore;

    fn addr() -> SocketAddr {
        "127.0.0.1:1".parse().unwrap()
    }

    #[test]
    fn test_gate_releases_in_order_once_written_and_drops_failed() {
        let mut g = AckGate::default();
        let p0 = Progress::default();
        assert!(!g.must_hold(&p0));
        let first = g.next_generation();
        assert!(g.must_hold(&p0));
        g.hold(0, addr(), b"a");
        let second = g.next_generation();
        g.hold(0, addr(), b"b");
        let mut sent = Vec::new();
        // Nothing on disk yet: nothing goes.
        g.release(&p0, |_, _, b| sent.push(b.to_vec()));
        assert!(sent.is_empty());
        // The first generation written: its datagram goes, the second waits.
        let p1 = Progress {
            written: first,
            ..p0
        };
        g.release(&p1, |_, _, b| sent.push(b.to_vec()));
        assert_eq!(sent, [b"a".to_vec()]);
        assert!(g.must_hold(&p1));
        // The second failed: dropped, counted, and nothing is held any more.
        let p2 = Progress {
            failed: second,
            ..p1
        };
        g.release(&p2, |_, _, b| sent.push(b.to_vec()));
        assert_eq!(sent.len(), 1);
        assert_eq!((g.dropped, g.waiting(), g.held_total), (1, 0, 2));
        assert!(!g.must_hold(&p2));
    }

    #[test]
    fn test_writer_writes_the_newest_text_and_reports_it() {
        let dir = tempfile::tempdir().unwrap();
        let file = ParamFile::new(dir.path(), ParamStore::new());
        let w = ParamWriter::start(file).unwrap();
        for g in 1..=20u64 {
            w.submit(g, format!("# {g}\n"));
        }
        let p = w.flush();
        assert_eq!((p.written, p.errors), (20, 0));
        assert!(p.saves >= 1 && p.saves <= 20);
        let text = std::fs::read_to_string(dir.path().join(FILE_NAME)).unwrap();
        assert_eq!(text, "# 20\n");
    }

    #[test]
    fn test_writer_failure_is_reported_not_written() {
        let dir = tempfile::tempdir().unwrap();
        // The data directory is a file: nothing can be written under it.
        let blocked = dir.path().join("blocked");
        std::fs::write(&blocked, "x").unwrap();
        let w = ParamWriter::start(ParamFile::new(&blocked, ParamStore::new())).unwrap();
        w.submit(1, String::from("# 1\n"));
        let p = w.flush();
        assert_eq!((p.written, p.failed, p.errors), (0, 1, 1));
    }
}
