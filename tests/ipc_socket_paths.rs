//! The `[ipc]` socket-length rule against what iceoryx2 really creates (issue 8): a root path and
//! prefix at the longest combination `IpcSettings` accepts still give a working daemon and client
//! (the client's event listener is a unix socket under the root path), every socket iceoryx2
//! made there has the shape the rule assumes (`<root>/<prefix><decimal id>.event`) and fits
//! `sun_path`, and one byte more is refused while the settings are built, naming key and value.

mod common;

use common::{daemon_handler, isolated, synthetic_gait};
use gaitd::body::BodyPlan;
use gaitd::ipc::settings::MAX_SOCKET_PATH_LEN;
use gaitd::ipc::{IpcClient, IpcServer};
use std::os::unix::fs::{DirBuilderExt, FileTypeExt};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The id of a listener is a `u128` in decimal.
const MAX_ID_DIGITS: usize = 39;
const SUFFIX: &str = ".event";

fn sockets_under(dir: &Path, found: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let Ok(kind) = entry.file_type() else {
            continue;
        };
        if kind.is_dir() {
            sockets_under(&entry.path(), found);
        } else if kind.is_socket() {
            found.push(entry.path());
        }
    }
}

#[test]
fn the_longest_accepted_root_path_and_prefix_work_and_one_byte_more_is_refused() {
    let domain = isolated("sock");
    let base = domain.settings.root_path().unwrap().to_path_buf();
    let prefix = domain.settings.iceoryx_prefix().to_string();
    let longest = MAX_SOCKET_PATH_LEN - 1 - prefix.len() - MAX_ID_DIGITS - SUFFIX.len();
    let filler = longest - base.as_os_str().len() - 1;
    let root = base.join("r".repeat(filler));
    assert_eq!(root.as_os_str().len(), longest);

    let too_long = base.join("r".repeat(filler + 1));
    let error = domain
        .settings
        .clone()
        .with_root_path(too_long.clone())
        .unwrap_err();
    assert_eq!(error.key, "ipc.root_path");
    assert!(error.value.contains(too_long.to_str().unwrap()), "{error}");
    assert!(
        error.expected.ends_with(&format!(
            "has {} bytes: expected at most {MAX_SOCKET_PATH_LEN}",
            MAX_SOCKET_PATH_LEN + 1
        )),
        "{error}"
    );

    std::fs::DirBuilder::new()
        .mode(0o700)
        .create(&root)
        .unwrap();
    let settings = domain
        .settings
        .clone()
        .with_root_path(root.clone())
        .unwrap();
    let (_, handler) = daemon_handler(BodyPlan::Six);
    let server = IpcServer::spawn(settings.clone(), handler).unwrap();
    let gait = synthetic_gait(5);
    server.publish_gait(&gait).unwrap();
    let mut client = IpcClient::connect(&settings).unwrap();
    assert_eq!(client.current_gait(Duration::from_secs(10)).unwrap(), gait);

    let mut sockets = Vec::new();
    sockets_under(&root, &mut sockets);
    assert!(
        !sockets.is_empty(),
        "the client's listener is a socket under the root path"
    );
    for socket in &sockets {
        let name = socket.file_name().unwrap().to_str().unwrap();
        let id = name
            .strip_prefix(prefix.as_str())
            .and_then(|rest| rest.strip_suffix(SUFFIX))
            .unwrap_or_else(|| panic!("{name}: not <prefix><id>{SUFFIX}"));
        assert!(
            id.len() <= MAX_ID_DIGITS && id.bytes().all(|b| b.is_ascii_digit()),
            "{name}: the id is not a u128 in decimal"
        );
        assert_eq!(
            socket.parent(),
            Some(root.as_path()),
            "{}",
            socket.display()
        );
        let length = socket.as_os_str().len();
        assert!(
            length <= MAX_SOCKET_PATH_LEN,
            "{} has {length} bytes",
            socket.display()
        );
        eprintln!("{length} bytes: {}", socket.display());
    }
    drop(client);
    server.shutdown().unwrap();
}
