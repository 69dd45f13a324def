//! Mission progress that survives a crash of the planner process (`planner node --checkpoint FILE`).
//!
//! The planner writes a [`Checkpoint`] whenever its progress changes (a cuboid visited, the
//! assessment finished, a new map): JSON to `FILE.tmp`, `fsync`, `rename` over `FILE`, `fsync` of
//! the directory, so the file is always a whole checkpoint (the old or the new one), even after a
//! `kill -9` or a power cut. The writes run on their own thread ([`CheckpointWriter`]): the IPC
//! thread never waits for the disk. A restarted planner loads it ([`load`]) and resumes: P1 is not
//! flown again once it was done, and the cuboids of the checkpoint are matched, box by box, with
//! the cuboids of the map it receives, so a checkpoint from another map marks nothing.

use std::path::{Path, PathBuf};
use std::thread::JoinHandle;

use crossbeam::channel::{unbounded, Sender};
use serde::{Deserialize, Serialize};

/// Bumped when the checkpoint's fields change; another format is ignored (the mission restarts).
pub const CHECKPOINT_FORMAT: u32 = 1;

/// One search cuboid of the planner's map and whether it was visited.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CheckpointCuboid {
    pub min: [f64; 3],
    pub max: [f64; 3],
    pub visited: bool,
}

/// The planner's mission progress.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// [`CHECKPOINT_FORMAT`].
    pub format: u32,
    /// Name of the scenario of the mission; a checkpoint of another scenario is ignored.
    pub scenario: String,
    /// The assessment (P1) is over: a restarted planner goes straight to the search.
    pub assessment_done: bool,
    /// `version` of the map the cuboids belong to (informative: cuboids are matched by their boxes).
    pub map_version: u32,
    /// Search steps flown so far (counted against `search.max_steps` across restarts).
    pub search_steps: usize,
    /// The cuboids of that map with their visited flags.
    pub cuboids: Vec<CheckpointCuboid>,
}

impl Checkpoint {
    pub fn visited_count(&self) -> usize {
        self.cuboids.iter().filter(|c| c.visited).count()
    }
}

/// Writes `cp` to `path` atomically (temporary file, fsync, rename, fsync of the directory).
pub fn write_atomic(path: &Path, cp: &Checkpoint) -> std::io::Result<()> {
    let text = serde_json::to_vec(cp).map_err(std::io::Error::other)?;
    runtime::write_atomic(path, &text)
}

/// Why a checkpoint was not taken over (the planner then starts the mission afresh and says why).
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("{path}: {source}")]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    Parse {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    #[error("{path}: format {found} (this planner writes {CHECKPOINT_FORMAT})")]
    Format { path: PathBuf, found: u32 },
    #[error("{path}: checkpoint of scenario {found:?}, not {expected:?}")]
    OtherScenario { path: PathBuf, found: String, expected: String },
}

/// The checkpoint at `path`: `Ok(None)` when there is none (a fresh mission), `Err` when it cannot be
/// read or parsed, or belongs to another scenario or format.
pub fn load(path: &Path, scenario: &str) -> Result<Option<Checkpoint>, CheckpointError> {
    let text = match std::fs::read(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(CheckpointError::Read { path: path.to_path_buf(), source }),
    };
    let parse_error = |source| CheckpointError::Parse { path: path.to_path_buf(), source };
    // The format first: another format's fields may differ, and then the reason is the format,
    // not whichever field fails to parse.
    #[derive(Deserialize)]
    struct Format {
        format: u32,
    }
    let found = serde_json::from_slice::<Format>(&text).map_err(parse_error)?.format;
    if found != CHECKPOINT_FORMAT {
        return Err(CheckpointError::Format { path: path.to_path_buf(), found });
    }
    let cp: Checkpoint = serde_json::from_slice(&text).map_err(parse_error)?;
    if cp.scenario != scenario {
        return Err(CheckpointError::OtherScenario { path: path.to_path_buf(), found: cp.scenario, expected: scenario.to_string() });
    }
    Ok(Some(cp))
}

/// Writes checkpoints on its own thread; when several are queued only the newest is written.
pub(crate) struct CheckpointWriter {
    tx: Option<Sender<Checkpoint>>,
    thread: Option<JoinHandle<()>>,
}

impl CheckpointWriter {
    pub fn spawn(path: PathBuf) -> std::io::Result<Self> {
        let (tx, rx) = unbounded::<Checkpoint>();
        let thread = std::thread::Builder::new().name("checkpoint".into()).spawn(move || {
            runtime::realtime::normal_current_thread();
            while let Ok(mut cp) = rx.recv() {
                while let Ok(newer) = rx.try_recv() {
                    cp = newer;
                }
                if let Err(e) = write_atomic(&path, &cp) {
                    eprintln!("[planner] checkpoint {}: {e}", path.display());
                }
            }
        })?;
        Ok(Self { tx: Some(tx), thread: Some(thread) })
    }

    pub fn write(&self, cp: Checkpoint) {
        if let Some(tx) = &self.tx {
            let _ = tx.send(cp);
        }
    }
}

impl Drop for CheckpointWriter {
    /// Writes what is queued, then stops.
    fn drop(&mut self) {
        self.tx = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cp() -> Checkpoint {
        Checkpoint {
            format: CHECKPOINT_FORMAT,
            scenario: "s".into(),
            assessment_done: true,
            map_version: 2,
            search_steps: 7,
            cuboids: vec![CheckpointCuboid { min: [0.0; 3], max: [1.0, 2.0, 3.0], visited: true }],
        }
    }

    #[test]
    fn round_trip_and_mismatches() {
        let dir = std::env::temp_dir().join(format!("sar-checkpoint-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("cp.json");
        assert!(matches!(load(&path, "s"), Ok(None)));
        write_atomic(&path, &cp()).expect("write");
        assert_eq!(load(&path, "s").expect("loads"), Some(cp()));
        assert!(!dir.join("cp.json.tmp").exists());
        assert!(matches!(load(&path, "other"), Err(CheckpointError::OtherScenario { .. })), "another scenario's checkpoint");
        std::fs::write(&path, "{\"format\": 1, \"scen").expect("write");
        assert!(matches!(load(&path, "s"), Err(CheckpointError::Parse { .. })), "a truncated file");
        {
            let w = CheckpointWriter::spawn(path.clone()).expect("writer");
            let mut c = cp();
            w.write(c.clone());
            c.search_steps = 8;
            w.write(c);
        }
        assert_eq!(load(&path, "s").expect("loads").map(|c| c.search_steps), Some(8), "the newest is on disk after drop");
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A fresh directory for one test, and the checkpoint path in it.
    fn scratch(tag: &str) -> (PathBuf, PathBuf) {
        let dir = std::env::temp_dir().join(format!("sar-checkpoint-unit-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("cp.json");
        (dir, path)
    }

    #[test]
    fn a_checkpoint_of_another_format_is_refused_naming_both_formats() {
        let (dir, path) = scratch("format");
        // Same fields, another format number (an older planner, or a newer one).
        for other in [0, CHECKPOINT_FORMAT + 1, u32::MAX] {
            write_atomic(&path, &Checkpoint { format: other, ..cp() }).expect("write");
            let e = load(&path, "s").expect_err("another format must be refused").to_string();
            assert!(e.contains(&path.display().to_string()), "{e}");
            assert!(e.contains(&format!("format {other}")) && e.contains(&format!("writes {CHECKPOINT_FORMAT}")), "{e}");
        }
        // Another format whose fields changed (one renamed, one added): refused for its format,
        // not as a parse error about some field.
        let later = format!(
            r#"{{"format": {}, "scenario": "s", "assessment_done": true, "map_version": 2, "steps": 7, "cells": [], "vehicle": 3}}"#,
            CHECKPOINT_FORMAT + 1
        );
        std::fs::write(&path, later).expect("write");
        let e = load(&path, "s").expect_err("another format must be refused").to_string();
        assert!(e.contains(&format!("format {}", CHECKPOINT_FORMAT + 1)) && e.contains(&format!("writes {CHECKPOINT_FORMAT}")), "{e}");
        // Another format of another scenario: the format is the reason (its other fields may mean
        // something else).
        write_atomic(&path, &Checkpoint { format: CHECKPOINT_FORMAT + 1, scenario: "other".into(), ..cp() }).expect("write");
        let e = load(&path, "s").expect_err("refused").to_string();
        assert!(e.contains("format"), "{e}");
        // No format at all: refused, naming the file and the missing field.
        std::fs::write(&path, r#"{"scenario": "s"}"#).expect("write");
        let e = load(&path, "s").expect_err("refused").to_string();
        assert!(e.contains(&path.display().to_string()) && e.contains("format"), "{e}");
        // The format this planner writes, with the same fields: accepted.
        write_atomic(&path, &cp()).expect("write");
        assert_eq!(load(&path, "s").expect("loads"), Some(cp()));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_checkpoint_of_another_scenario_is_refused_naming_both_scenarios() {
        let (dir, path) = scratch("scenario");
        write_atomic(&path, &Checkpoint { scenario: "paper-fig5".into(), ..cp() }).expect("write");
        assert!(load(&path, "paper-fig5").expect("loads").is_some());
        // The names must match exactly: another scenario, or one that differs only in case or
        // surrounding space, is refused.
        for other in ["paper-fig6", "Paper-fig5", "paper-fig5 ", ""] {
            let e = load(&path, other).expect_err("another scenario's checkpoint must be refused").to_string();
            assert!(e.contains(&path.display().to_string()), "{e}");
            assert!(e.contains("\"paper-fig5\"") && e.contains(&format!("not {other:?}")), "{other:?}: {e}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
