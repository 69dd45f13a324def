//! A process's resume point: the latest state it published, kept where its restarted successor
//! finds it even after a `kill -9`.
//!
//! The flight log cannot be that place: it is written by a thread of its own and flushed once a
//! second, so that a slow disk never stalls an IPC thread, and a killed process loses up to its
//! last second of records. A restarted plant that resumed from the log's last record rewound the
//! vehicle by that much (a real vehicle never rewinds). The resume point is a small file mapped
//! into memory: recording a state is a few stores into the page cache, no system call, and the
//! page outlives the process (the kernel owns it).
//!
//! Layout (`u64` words): magic, the committed generation `g`, then two slots of
//! `[generation, WORDS words of data]`. A write fills the slot the next generation owns, then
//! commits it by storing `g + 1`; a process killed in the middle of a write leaves the committed
//! slot as it was, so the reader always gets a whole record, the last one committed.

use std::fs::OpenOptions;
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Words of data a record holds.
pub const WORDS: usize = 16;
const MAGIC: u64 = u64::from_le_bytes(*b"SARRESU1");
const HEADER: usize = 2;
const SLOT: usize = 1 + WORDS;
const TOTAL: usize = HEADER + 2 * SLOT;
const BYTES: usize = TOTAL * 8;

/// Failures opening a resume point (each names the file).
#[derive(Debug, thiserror::Error)]
pub enum ResumePointError {
    #[error("{path}: cannot open the resume point: {source}")]
    Open { path: PathBuf, source: std::io::Error },
    #[error("{path}: cannot map the resume point: {source}")]
    Map { path: PathBuf, source: std::io::Error },
}

/// The writer's (and reader's) handle on one resume-point file.
pub struct ResumePoint {
    words: *mut AtomicU64,
    generation: u64,
}

// SAFETY: the mapping is owned by this handle alone within the process and only accessed through
// atomics; moving the handle to another thread moves that ownership.
unsafe impl Send for ResumePoint {}

impl ResumePoint {
    /// Opens (creating) the file at `path` and maps it; a file of another layout starts empty.
    pub fn open(path: &Path) -> Result<Self, ResumePointError> {
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .map_err(|source| ResumePointError::Open { path: path.into(), source })?;
        if file.metadata().map(|m| m.len()).unwrap_or(0) != BYTES as u64 {
            file.set_len(0)
                .and_then(|_| file.set_len(BYTES as u64))
                .map_err(|source| ResumePointError::Open { path: path.into(), source })?;
        }
        // SAFETY: a fresh shared mapping of BYTES bytes of a file that is at least that long; the
        // result is checked before use. The file descriptor may be closed after mmap.
        let ptr =
            unsafe { libc::mmap(std::ptr::null_mut(), BYTES, libc::PROT_READ | libc::PROT_WRITE, libc::MAP_SHARED, file.as_raw_fd(), 0) };
        if ptr == libc::MAP_FAILED {
            return Err(ResumePointError::Map { path: path.into(), source: std::io::Error::last_os_error() });
        }
        let mut point = ResumePoint { words: ptr as *mut AtomicU64, generation: 0 };
        if point.word(0).load(Ordering::Acquire) != MAGIC {
            for k in 0..TOTAL {
                point.word(k).store(0, Ordering::Relaxed);
            }
            point.word(0).store(MAGIC, Ordering::Release);
        }
        point.generation = point.word(1).load(Ordering::Acquire);
        Ok(point)
    }

    fn word(&self, k: usize) -> &AtomicU64 {
        assert!(k < TOTAL);
        // SAFETY: `words` points at TOTAL page-aligned u64 words mapped for the handle's life;
        // AtomicU64 has u64's size and alignment.
        unsafe { &*self.words.add(k) }
    }

    /// The last record committed (by this process or a predecessor), if any.
    pub fn load(&self) -> Option<[u64; WORDS]> {
        let g = self.word(1).load(Ordering::Acquire);
        if g == 0 {
            return None;
        }
        let slot = HEADER + (g % 2) as usize * SLOT;
        if self.word(slot).load(Ordering::Acquire) != g {
            return None;
        }
        Some(std::array::from_fn(|k| self.word(slot + 1 + k).load(Ordering::Relaxed)))
    }

    /// Records `data` as the latest state: stores only, no system call.
    pub fn store(&mut self, data: &[u64; WORDS]) {
        let g = self.generation + 1;
        let slot = HEADER + (g % 2) as usize * SLOT;
        for (k, w) in data.iter().enumerate() {
            self.word(slot + 1 + k).store(*w, Ordering::Relaxed);
        }
        self.word(slot).store(g, Ordering::Release);
        self.word(1).store(g, Ordering::Release);
        self.generation = g;
    }
}

impl Drop for ResumePoint {
    fn drop(&mut self) {
        // SAFETY: the mapping made in `open`, unmapped once.
        unsafe { libc::munmap(self.words as *mut libc::c_void, BYTES) };
    }
}

/// The resume point of the report at `report`: `X_report.json` -> `X_report.resume`.
pub fn resume_point_path(report: &Path) -> PathBuf {
    report.with_extension("resume")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let p = std::env::temp_dir().join(format!("sar-resume-{name}-{}", std::process::id()));
        let _ = std::fs::remove_file(&p);
        p
    }

    #[test]
    fn the_last_record_survives_the_handle_and_a_torn_write_keeps_the_one_before() {
        let path = scratch("torn");
        let mut w = ResumePoint::open(&path).unwrap();
        assert_eq!(w.load(), None, "a new file holds no record");
        let rec = |x: u64| std::array::from_fn::<u64, WORDS, _>(|k| x * 100 + k as u64);
        w.store(&rec(1));
        w.store(&rec(2));
        drop(w);
        let r = ResumePoint::open(&path).unwrap();
        assert_eq!(r.load(), Some(rec(2)));
        // A writer killed after filling half of the next slot, before its commit.
        let next_slot = HEADER + ((r.generation + 1) % 2) as usize * SLOT;
        for k in 0..WORDS / 2 {
            r.word(next_slot + 1 + k).store(999, Ordering::Relaxed);
        }
        drop(r);
        let mut again = ResumePoint::open(&path).unwrap();
        assert_eq!(again.load(), Some(rec(2)), "the committed record, not the torn one");
        again.store(&rec(3));
        assert_eq!(ResumePoint::open(&path).unwrap().load(), Some(rec(3)));
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn a_file_of_another_layout_starts_empty() {
        let path = scratch("foreign");
        std::fs::write(&path, b"not a resume point").unwrap();
        let r = ResumePoint::open(&path).unwrap();
        assert_eq!(r.load(), None);
        let _ = std::fs::remove_file(&path);
    }
}
