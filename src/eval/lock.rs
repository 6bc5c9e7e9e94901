//! One evaluation at a time in an output folder: an exclusive `flock` on `FOLDER/eval.lock`,
//! which holds the holder's pid for the message. The kernel releases it when the holder exits,
//! however it ends, so a killed evaluation never blocks the next. SLURM array tasks each lock
//! their own shard folder, and so run side by side.

use super::EvalError;
use std::io::{Read, Seek, Write};
use std::os::fd::AsRawFd;
use std::path::Path;

/// Held while the folder is being written; released when dropped (the file is closed).
pub struct FolderLock {
    _file: std::fs::File,
}

/// Takes the lock of `folder` (which exists), or says who holds it.
pub fn lock(folder: &Path) -> Result<FolderLock, EvalError> {
    let path = folder.join("eval.lock");
    let mut file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(|e| EvalError::output(&path, "cannot write in the output folder", e))?;
    // SAFETY: flock on a descriptor this function owns; it takes no pointers.
    if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
        let error = std::io::Error::last_os_error();
        if error.raw_os_error() != Some(libc::EWOULDBLOCK) {
            return Err(EvalError::Output {
                path,
                what: format!("cannot lock the output folder ({error})"),
                source: None,
            });
        }
        let mut holder = String::new();
        let _ = file.read_to_string(&mut holder);
        let holder = match holder.trim() {
            "" => "another process".to_string(),
            pid => format!("process {pid}"),
        };
        return Err(EvalError::Locked { folder: folder.to_path_buf(), holder });
    }
    // The pid, for a later process's message; the lock itself is the flock, not the text.
    let pid = std::process::id().to_string();
    let written = file.set_len(0).and_then(|_| file.rewind()).and_then(|_| file.write_all(pid.as_bytes()));
    written.map_err(|e| EvalError::output(&path, "cannot write", e))?;
    Ok(FolderLock { _file: file })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_held_folder_is_refused_and_a_released_or_stale_one_is_taken() {
        let dir = std::env::temp_dir().join(format!("dina-eval-lock-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        // A lock file left by a killed process (its pid, no flock held) does not block.
        std::fs::write(dir.join("eval.lock"), "999999999").unwrap();
        let held = lock(&dir).unwrap();
        assert_eq!(std::fs::read_to_string(dir.join("eval.lock")).unwrap(), std::process::id().to_string());
        // A second open file description conflicts even within one process.
        let err = lock(&dir).err().unwrap().to_string();
        assert!(err.contains(&format!("process {}", std::process::id())) && err.contains("another --out"), "{err}");
        drop(held);
        assert!(lock(&dir).is_ok(), "released when dropped");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
