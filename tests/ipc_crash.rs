//! A server killed with SIGKILL leaves its ports behind in the services a client keeps open; the
//! next server must clean them up (dead-node cleanup, retry) and take over, and the waiting
//! client must receive the new server's gait. The killed server runs in a child process: this
//! test binary itself, re-run with only the ignored helper test below.

mod common;

use common::{daemon_handler, isolated, synthetic_gait};
use gaitd::body::BodyPlan;
use gaitd::ipc::{IpcClient, IpcServer, IpcSettings};
use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::Duration;

const ROOT_VAR: &str = "GAITD_IPC_CRASH_ROOT";
const NAME_VAR: &str = "GAITD_IPC_CRASH_NAME";
const READY: &str = "child server ready";
const TIMEOUT: Duration = Duration::from_secs(10);

#[test]
#[ignore = "helper: run in a child process by a_killed_server_is_replaced_by_the_next"]
fn child_server_until_killed() {
    let root = std::env::var(ROOT_VAR).expect("run by a_killed_server_is_replaced_by_the_next");
    let name = std::env::var(NAME_VAR).unwrap();
    let settings = IpcSettings::new(Some(PathBuf::from(root)), &format!("{name}_"), &name).unwrap();
    let (_, handler) = daemon_handler(BodyPlan::Six);
    let server = IpcServer::spawn(settings, handler).unwrap();
    server.publish_gait(&synthetic_gait(1)).unwrap();
    println!("{READY}");
    std::thread::sleep(Duration::from_secs(60));
    panic!("the parent test should have killed this process");
}

#[test]
fn a_killed_server_is_replaced_by_the_next() {
    let domain = isolated("crash");
    let settings = &domain.settings;
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args([
            "--ignored",
            "--exact",
            "child_server_until_killed",
            "--nocapture",
        ])
        .env(ROOT_VAR, settings.root_path().unwrap())
        .env(NAME_VAR, settings.service_prefix())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = BufReader::new(child.stdout.take().unwrap());
    let ready = stdout
        .lines()
        .map_while(Result::ok)
        .any(|line| line.contains(READY));
    assert!(ready, "the child server did not start");

    let mut client = IpcClient::connect(settings).unwrap();
    assert_eq!(client.current_gait(TIMEOUT).unwrap().generation, 1);
    child.kill().unwrap();
    child.wait().unwrap();

    // The dead server's publisher and server ports still occupy the only slots.
    let (_, handler) = daemon_handler(BodyPlan::Six);
    let server = IpcServer::spawn(settings.clone(), handler).unwrap();
    let replacement = synthetic_gait(2);
    server.publish_gait(&replacement).unwrap();
    assert_eq!(client.wait_for_gait(TIMEOUT).unwrap(), replacement);
    assert_eq!(client.capabilities(TIMEOUT).unwrap().model_version, 1);
    drop(client);
    server.shutdown().unwrap();
}
