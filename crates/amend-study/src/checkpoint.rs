//! Copies the study database's write-ahead log into the database from a thread of its own.
//!
//! SQLite's automatic checkpoint runs inside whichever commit makes the log cross its
//! threshold, with two fsyncs, while the studio's one writing connection is held, so under load
//! every request waits behind it (docs/PERFORMANCE.md, "Studio under load"). Here a second
//! connection checkpoints every [`EVERY`] in PASSIVE mode, which never blocks a writer. The
//! writer's own automatic checkpoint stays as the backstop that lets the log start over (a
//! PASSIVE checkpoint cannot restart a log that is being written to), at a threshold
//! ([`WRITER_PAGES`]) ten times SQLite's default: it fires ten times less often and finds
//! most of the log already copied and synced.

use std::path::Path;
use std::sync::mpsc::{self, RecvTimeoutError, Sender};
use std::thread::JoinHandle;
use std::time::Duration;

use rusqlite::Connection;

use crate::error::{Result, StudyError};

/// How often the background connection checkpoints.
pub const EVERY: Duration = Duration::from_millis(100);

/// The writer's automatic-checkpoint threshold, in pages of the log (SQLite's default is 1000).
pub const WRITER_PAGES: i64 = 10_000;

/// The background checkpointing thread of one database; stopped and joined when dropped.
pub struct Checkpointer {
    stop: Option<Sender<()>>,
    thread: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for Checkpointer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Checkpointer").finish_non_exhaustive()
    }
}

impl Checkpointer {
    /// Starts checkpointing the database at `path` (already open in WAL mode) every `every`.
    pub fn start(path: &Path, every: Duration) -> Result<Self> {
        let conn = Connection::open(path).map_err(StudyError::db(format!(
            "open {} for checkpoints",
            path.display()
        )))?;
        let (stop, stopped) = mpsc::channel::<()>();
        let name = path.display().to_string();
        let thread = std::thread::Builder::new()
            .name("studio-checkpoint".into())
            .spawn(move || {
                let mut warned = false;
                while let Err(RecvTimeoutError::Timeout) = stopped.recv_timeout(every) {
                    // A failed pass loses nothing: the log keeps the data, and the writer's
                    // own checkpoint still runs. Say so once rather than on every tick.
                    if let Err(e) = conn.query_row("PRAGMA wal_checkpoint(PASSIVE)", [], |_| Ok(()))
                        && !warned
                    {
                        eprintln!(
                            "warning: background checkpoint of {name} failed ({e}); the writer's own checkpoints continue"
                        );
                        warned = true;
                    }
                }
            })
            .map_err(|source| StudyError::Io {
                context: "start the checkpoint thread".into(),
                source,
            })?;
        Ok(Checkpointer {
            stop: Some(stop),
            thread: Some(thread),
        })
    }
}

impl Drop for Checkpointer {
    fn drop(&mut self) {
        drop(self.stop.take());
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What the background thread copied is in the database file itself: a copy of that file
    /// alone, without its log, holds every committed row, although the writer's own threshold
    /// was never reached (so no checkpoint ran in a commit).
    #[test]
    fn the_log_reaches_the_database_file_without_the_writer() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("db.sqlite");
        let writer = crate::store::open_connection(&path).unwrap();
        writer
            .pragma_update(None, "wal_autocheckpoint", WRITER_PAGES)
            .unwrap();
        writer
            .execute_batch("CREATE TABLE t (x INTEGER NOT NULL)")
            .unwrap();
        let checkpointer = Checkpointer::start(&path, Duration::from_millis(20)).unwrap();
        for x in 0..200 {
            writer
                .execute("INSERT INTO t (x) VALUES (?1)", [x])
                .unwrap();
        }
        // The log's frames from its size (a 32-byte header, then 24 bytes and a page per frame).
        let page_size: u64 = writer
            .pragma_query_value(None, "page_size", |r| r.get(0))
            .unwrap();
        let wal_len = std::fs::metadata(dir.path().join("db.sqlite-wal"))
            .unwrap()
            .len();
        let wal_frames = (wal_len.saturating_sub(32) / (page_size + 24)) as i64;
        assert!(
            wal_frames < WRITER_PAGES,
            "{wal_frames} frames: the writer's threshold was reached, the test proves nothing"
        );
        // Up to a few seconds on a loaded machine; a pass takes milliseconds.
        let copy = dir.path().join("copy.sqlite");
        let deadline = std::time::Instant::now() + Duration::from_secs(10);
        let rows = loop {
            std::thread::sleep(Duration::from_millis(50));
            std::fs::copy(&path, &copy).unwrap();
            let rows: i64 = Connection::open(&copy)
                .unwrap()
                .query_row("SELECT count(*) FROM t", [], |r| r.get(0))
                .unwrap_or(0);
            if rows == 200 || std::time::Instant::now() > deadline {
                break rows;
            }
        };
        assert_eq!(
            rows, 200,
            "the database file alone holds {rows} of 200 rows"
        );
        drop(checkpointer);
    }
}
