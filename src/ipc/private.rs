//! Keeps the daemon's iceoryx2 resources private to its user. iceoryx2 0.10 creates the files of
//! nodes and services owner-only, but two things are not: its default root path (/tmp/iceoryx2/,
//! which any local user may create first) and its per-prefix "global management segment"
//! (`/dev/shm/<prefix><hash>_node.<version>.global_mgmt`), which it creates with mode 0666
//! (`enable_global_access(true)` in `GlobalManagementSegment::open_or_create`) and never removes.
//! Anyone could then truncate it (every node creation of that prefix then spins forever on a
//! zero-sized mapping) or create it first with unusable contents.
//!
//! So before any node is created, the root directory is made (0700) or checked (ours, not
//! writable by others), and every management segment of our prefix is checked: one of another
//! user is refused with a message naming it, one of ours is set to 0600. After node creation the
//! fresh segment is set to 0600 too.

use super::IpcSettings;
use nix::unistd::geteuid;
use std::fs;
use std::io;
use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};

/// Where Linux keeps POSIX shared memory (`shm_open`).
pub const SHM_DIR: &str = "/dev/shm";

/// Why the iceoryx2 domain is not private to this user.
#[derive(Debug, thiserror::Error)]
pub enum PrivacyError {
    #[error(
        "iceoryx2 root path {path} {problem}; it must be a directory of uid {me} that no other \
         user may write to (remove it, or set [ipc] root_path to a private directory)"
    )]
    RootNotPrivate {
        path: PathBuf,
        problem: String,
        me: u32,
    },
    #[error(
        "{path} (the iceoryx2 management segment of prefix {prefix:?}) belongs to uid {owner}, \
         not to uid {me}, or is not a regular file (mode {mode:o}): another user created it, so \
         this domain cannot be trusted; remove it as root, or give the daemon another \
         --ipc-prefix"
    )]
    ForeignSegment {
        path: PathBuf,
        prefix: String,
        owner: u32,
        me: u32,
        mode: u32,
    },
    #[error("cannot {action} {path}: {source}")]
    Io {
        action: &'static str,
        path: PathBuf,
        #[source]
        source: io::Error,
    },
}

fn io_error<'a>(
    action: &'static str,
    path: &'a Path,
) -> impl FnOnce(io::Error) -> PrivacyError + 'a {
    move |source| PrivacyError::Io {
        action,
        path: path.to_path_buf(),
        source,
    }
}

/// Makes the root directory (mode 0700, with any missing parents) or checks that the existing one
/// is a real directory of this user that no other user may write to.
pub fn prepare_root(settings: &IpcSettings) -> Result<(), PrivacyError> {
    let root = settings.root_dir();
    let me = geteuid().as_raw();
    let not_private = |problem: String| PrivacyError::RootNotPrivate {
        path: root.clone(),
        problem,
        me,
    };
    let metadata = match fs::symlink_metadata(&root) {
        Ok(metadata) => metadata,
        Err(error) if error.kind() == io::ErrorKind::NotFound => {
            fs::DirBuilder::new()
                .recursive(true)
                .mode(0o700)
                .create(&root)
                .map_err(io_error("create", &root))?;
            fs::symlink_metadata(&root).map_err(io_error("inspect", &root))?
        }
        Err(error) => return Err(io_error("inspect", &root)(error)),
    };
    if !metadata.file_type().is_dir() {
        return Err(not_private(
            "is not a directory (or is a symbolic link)".to_string(),
        ));
    }
    if metadata.uid() != me {
        return Err(not_private(format!("belongs to uid {}", metadata.uid())));
    }
    if metadata.mode() & 0o022 != 0 {
        return Err(not_private(format!(
            "is writable by group or others (mode {:o})",
            metadata.mode() & 0o7777
        )));
    }
    Ok(())
}

/// The management segments of this prefix in /dev/shm: `<prefix><40 hex digits>_node.*<suffix>`.
pub fn management_segments(settings: &IpcSettings) -> Result<Vec<PathBuf>, PrivacyError> {
    let config = settings.iceoryx_config();
    let suffix = config.global.node.global_mgmt_suffix.to_string();
    let prefix = settings.iceoryx_prefix();
    let dir = Path::new(SHM_DIR);
    let entries = match fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(error) if error.kind() == io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(error) => return Err(io_error("list", dir)(error)),
    };
    let mut found = Vec::new();
    for entry in entries {
        let entry = entry.map_err(io_error("list", dir))?;
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        let Some(rest) = name.strip_prefix(prefix) else {
            continue;
        };
        let is_ours = rest.len() > 40
            && rest.as_bytes()[..40].iter().all(u8::is_ascii_hexdigit)
            && rest[40..].starts_with("_node.")
            && rest.ends_with(&suffix);
        if is_ours {
            found.push(entry.path());
        }
    }
    Ok(found)
}

/// Refuses a management segment of another user (or one that is not a regular file), sets ours
/// to 0600 and removes ours if it is empty: a truncated segment (possible while it was 0666)
/// makes iceoryx2's node creation wait forever for it to grow, and losing it only restarts the
/// node counter, which is one input of node ids beside pid and time. Returns the segments kept.
pub fn secure_management_segments(settings: &IpcSettings) -> Result<Vec<PathBuf>, PrivacyError> {
    let me = geteuid().as_raw();
    let segments = management_segments(settings)?;
    let mut kept = Vec::new();
    for path in &segments {
        let metadata = match fs::symlink_metadata(path) {
            Ok(metadata) => metadata,
            // Removed meanwhile (a test's cleanup): nothing to secure.
            Err(error) if error.kind() == io::ErrorKind::NotFound => continue,
            Err(error) => return Err(io_error("inspect", path)(error)),
        };
        if metadata.uid() != me || !metadata.file_type().is_file() {
            return Err(PrivacyError::ForeignSegment {
                path: path.clone(),
                prefix: settings.iceoryx_prefix().to_string(),
                owner: metadata.uid(),
                me,
                mode: metadata.mode() & 0o7777,
            });
        }
        if metadata.len() == 0 {
            tracing::warn!(
                "removing the empty iceoryx2 management segment {}",
                path.display()
            );
            match fs::remove_file(path) {
                Ok(()) => {}
                Err(error) if error.kind() == io::ErrorKind::NotFound => {}
                Err(error) => return Err(io_error("remove", path)(error)),
            }
            continue;
        }
        if metadata.mode() & 0o077 != 0 {
            fs::set_permissions(path, fs::Permissions::from_mode(0o600))
                .map_err(io_error("restrict the mode of", path))?;
        }
        kept.push(path.clone());
    }
    Ok(kept)
}

/// Removes what iceoryx2 keeps of a prefix once no process uses it and none will again (a test's
/// or a bench's own prefix, after its daemon has exited, killed or not): the stale resources of
/// its dead nodes (a kill -9 leaves its services' segments in /dev/shm, and a unique prefix is
/// never started again to clean them up), then the prefix's management segments (ours only).
/// Otherwise runs with unique prefixes pile files up in /dev/shm. Never for a prefix a daemon may
/// still serve. Returns the management segments removed.
pub fn forget_prefix(settings: &IpcSettings) -> Result<usize, PrivacyError> {
    use iceoryx2::prelude::{NodeBuilder, SignalHandlingMode, ipc};
    if let Ok(node) = NodeBuilder::new()
        .config(&settings.iceoryx_config())
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
    {
        // Waits a little for a node another process is cleaning up at the same moment.
        node.blocking_cleanup_dead_nodes(std::time::Duration::from_millis(500));
    }
    let me = geteuid().as_raw();
    let mut removed = 0;
    for path in management_segments(settings)? {
        match fs::symlink_metadata(&path) {
            Ok(metadata) if metadata.uid() == me && metadata.file_type().is_file() => {}
            Ok(_) => continue,
            Err(error) if error.kind() == io::ErrorKind::NotFound => continue,
            Err(error) => return Err(io_error("inspect", &path)(error)),
        }
        match fs::remove_file(&path) {
            Ok(()) => removed += 1,
            Err(error) if error.kind() == io::ErrorKind::NotFound => {}
            Err(error) => return Err(io_error("remove", &path)(error)),
        }
    }
    Ok(removed)
}

/// Everything before node creation: the root directory and the management segments.
pub fn prepare(settings: &IpcSettings) -> Result<(), PrivacyError> {
    prepare_root(settings)?;
    secure_management_segments(settings)?;
    Ok(())
}
