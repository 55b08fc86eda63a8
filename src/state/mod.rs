//! The daemon's state directory: one daemon per directory (an advisory lock), atomic durable
//! writes (temporary file, fsync, rename, fsync of the directory), and quarantine of damaged files.

pub mod checkpoint;
pub mod envelope;

use nix::fcntl::{Flock, FlockArg};
use std::fs::{self, File, OpenOptions};
use std::io::{self, Read, Write};
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};

/// Name of the lock file inside the state directory.
pub const LOCK_FILE: &str = "gaitd.lock";

/// Why the state directory could not be used.
#[derive(Debug, thiserror::Error)]
pub enum StateError {
    #[error("cannot create state directory {path}: {source}")]
    Create { path: PathBuf, source: io::Error },
    #[error("state directory {path} is in use by another gaitd (pid {pid})")]
    Locked { path: PathBuf, pid: String },
    #[error("cannot lock {path}: {source}")]
    Lock { path: PathBuf, source: io::Error },
    #[error("cannot write {path}: {source}")]
    Write { path: PathBuf, source: io::Error },
    #[error("cannot read {path}: {source}")]
    Read { path: PathBuf, source: io::Error },
}

/// An opened, locked state directory. The lock lasts as long as this value.
#[derive(Debug)]
pub struct StateDir {
    path: PathBuf,
    _lock: Flock<File>,
}

impl StateDir {
    /// Creates the directory if needed and takes its lock without waiting.
    pub fn open(path: &Path) -> Result<StateDir, StateError> {
        fs::create_dir_all(path).map_err(|source| StateError::Create {
            path: path.to_owned(),
            source,
        })?;
        let lock_path = path.join(LOCK_FILE);
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .mode(0o600)
            .open(&lock_path)
            .map_err(|source| StateError::Lock {
                path: lock_path.clone(),
                source,
            })?;
        let mut lock = match Flock::lock(file, FlockArg::LockExclusiveNonblock) {
            Ok(lock) => lock,
            Err((mut file, errno)) if errno == nix::errno::Errno::EWOULDBLOCK => {
                let mut pid = String::new();
                let _ = file.read_to_string(&mut pid);
                return Err(StateError::Locked {
                    path: path.to_owned(),
                    pid: pid.trim().to_string(),
                });
            }
            Err((_, errno)) => {
                return Err(StateError::Lock {
                    path: lock_path,
                    source: io::Error::from(errno),
                });
            }
        };
        // The pid is informational (for the "in use" message); the flock is what excludes.
        lock.set_len(0).ok();
        let _ = writeln!(&mut *lock, "{}", std::process::id());
        Ok(StateDir {
            path: path.to_owned(),
            _lock: lock,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn file(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    /// Replaces `name` atomically and durably: a crash leaves either the old or the new content.
    pub fn write_atomic(&self, name: &str, bytes: &[u8]) -> Result<(), StateError> {
        let target = self.file(name);
        let temporary = self.file(&format!("{name}.tmp"));
        let error = |source| StateError::Write {
            path: target.clone(),
            source,
        };
        {
            let mut file = OpenOptions::new()
                .write(true)
                .create(true)
                .truncate(true)
                .mode(0o600)
                .open(&temporary)
                .map_err(error)?;
            file.write_all(bytes).map_err(error)?;
            file.sync_all().map_err(error)?;
        }
        fs::rename(&temporary, &target).map_err(error)?;
        File::open(&self.path)
            .and_then(|dir| dir.sync_all())
            .map_err(error)?;
        Ok(())
    }

    /// Reads `name`; `Ok(None)` when it does not exist.
    pub fn read(&self, name: &str) -> Result<Option<Vec<u8>>, StateError> {
        let path = self.file(name);
        match fs::read(&path) {
            Ok(bytes) => Ok(Some(bytes)),
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(None),
            Err(source) => Err(StateError::Read { path, source }),
        }
    }

    /// Moves a damaged file aside (`NAME.corrupt-UNIXSECONDS`) and returns its new path.
    pub fn quarantine(&self, name: &str, unix_seconds: u64) -> Result<PathBuf, StateError> {
        let from = self.file(name);
        let to = self.file(&format!("{name}.corrupt-{unix_seconds}"));
        fs::rename(&from, &to).map_err(|source| StateError::Write {
            path: to.clone(),
            source,
        })?;
        Ok(to)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn second_open_is_refused_with_the_pid() {
        let dir = tempfile::tempdir().unwrap();
        let first = StateDir::open(dir.path()).unwrap();
        match StateDir::open(dir.path()) {
            Err(StateError::Locked { pid, .. }) => assert_eq!(pid, std::process::id().to_string()),
            other => panic!("expected Locked, got {other:?}"),
        }
        drop(first);
        StateDir::open(dir.path()).unwrap();
    }

    #[test]
    fn atomic_write_replaces_and_quarantine_moves_aside() {
        let dir = tempfile::tempdir().unwrap();
        let state = StateDir::open(dir.path()).unwrap();
        assert_eq!(state.read("checkpoint").unwrap(), None);
        state.write_atomic("checkpoint", b"one").unwrap();
        state.write_atomic("checkpoint", b"two").unwrap();
        assert_eq!(state.read("checkpoint").unwrap().unwrap(), b"two");
        assert!(!state.file("checkpoint.tmp").exists());
        let moved = state.quarantine("checkpoint", 42).unwrap();
        assert!(moved.ends_with("checkpoint.corrupt-42"));
        assert_eq!(state.read("checkpoint").unwrap(), None);
    }
}
