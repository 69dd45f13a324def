//! Files that a reader sees whole or not at all: reports, checkpoints, CSVs and pictures.

use std::ffi::OsString;
use std::fs::{self, File};
use std::io::{self, Write as _};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

/// Writes `bytes` to `path` through a temporary sibling file, an fsync and a rename, creating the
/// parent directory first.
///
/// The temporary lives in the same directory because a rename is only atomic within one file
/// system; its name carries the process id and a counter so concurrent writers (parallel tests,
/// two runs into one directory, a restarted process) never share one. On failure the temporary is
/// removed and whatever was at `path` before is left untouched. The directory is synced after the
/// rename (best effort: not every file system lets a directory be opened for it) so that a
/// checkpoint survives a power cut, not only a crash.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name =
        path.file_name().ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, format!("{} does not name a file", path.display())))?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    fs::create_dir_all(dir)?;
    let mut tmp_name = OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".{}.{}.tmp", std::process::id(), COUNTER.fetch_add(1, Ordering::Relaxed)));
    let tmp = dir.join(tmp_name);

    let result = (|| -> io::Result<()> {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        // Flush to disk before the rename, otherwise a crash can leave a renamed but empty file.
        f.sync_all()?;
        drop(f);
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
        return result;
    }
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temporaries(dir: &Path) -> usize {
        fs::read_dir(dir).unwrap().filter_map(|e| e.ok()).filter(|e| e.file_name().to_string_lossy().ends_with(".tmp")).count()
    }

    #[test]
    fn creates_the_directory_replaces_the_file_and_leaves_no_temporary() {
        let root = std::env::temp_dir().join(format!("runtime-atomic-write-{}", std::process::id()));
        let _ = fs::remove_dir_all(&root);
        let path = root.join("nested").join("report.json");
        write_atomic(&path, b"first").unwrap();
        write_atomic(&path, b"second").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"second");
        assert_eq!(temporaries(path.parent().unwrap()), 0);
        let _ = fs::remove_dir_all(&root);
    }

    #[test]
    fn a_failed_write_keeps_the_old_file_and_removes_its_temporary() {
        let root = std::env::temp_dir().join(format!("runtime-atomic-fail-{}", std::process::id()));
        let _ = fs::remove_dir_all(&root);
        fs::create_dir_all(root.join("target_is_a_dir")).unwrap();
        fs::write(root.join("target_is_a_dir").join("keep"), b"kept").unwrap();
        // Renaming a file over a non-empty directory fails after the temporary was written.
        assert!(write_atomic(&root.join("target_is_a_dir"), b"new").is_err());
        assert_eq!(fs::read(root.join("target_is_a_dir").join("keep")).unwrap(), b"kept");
        assert_eq!(temporaries(&root), 0);
        assert!(write_atomic(Path::new("/"), b"x").is_err(), "a path without a file name is refused");
        let _ = fs::remove_dir_all(&root);
    }
}
