//! Files of the data folder: atomic writes, the folder's lock, names.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::Path;

use super::{Result, StoreError, io_error};

/// Writes `bytes` to `path` so that a crash at any point leaves either no file or the whole
/// file, never part of it: a temporary file in the same folder, fsync, a rename that refuses to
/// replace an existing file, then fsync of the folder (so the rename itself is durable).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let mut tmp = tempfile::Builder::new()
        .prefix(".writing-")
        .tempfile_in(dir)
        .map_err(io_error(dir))?;
    tmp.write_all(bytes).map_err(io_error(tmp.path()))?;
    tmp.as_file().sync_all().map_err(io_error(tmp.path()))?;
    tmp.persist_noclobber(path).map_err(|e| {
        if e.error.kind() == std::io::ErrorKind::AlreadyExists {
            StoreError::Exists {
                what: "file",
                name: path.display().to_string(),
            }
        } else {
            io_error(path)(e.error)
        }
    })?;
    File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(io_error(dir))
}

/// Opens `path` and takes an exclusive, non-blocking lock on it (`flock` on Linux); the lock lasts as long as
/// the returned file is open (and ends with the process, however it ends).
pub(super) fn lock_exclusive(path: &Path) -> Result<File> {
    let file = OpenOptions::new()
        .create(true)
        .truncate(false)
        .read(true)
        .write(true)
        .open(path)
        .map_err(io_error(path))?;
    match file.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => {
            return Err(StoreError::InUse(
                path.parent()
                    .map(|p| p.display().to_string())
                    .unwrap_or_default(),
            ));
        }
        Err(std::fs::TryLockError::Error(e)) => return Err(io_error(path)(e)),
    }
    Ok(file)
}

/// Names of stored things become file names: 1–100 letters, digits, '-' or '_'.
pub fn check_name(what: &str, name: &str) -> Result<()> {
    let ok = !name.is_empty()
        && name.len() <= 100
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if ok {
        Ok(())
    } else {
        Err(StoreError::Invalid(format!(
            "{what} name '{name}' must be 1–100 letters, digits, '-' or '_'"
        )))
    }
}
