//! Many clients at once: idle subscribers and capability clients beyond the old limit of 16 do not
//! lock anyone out, a client opens only the ports its call needs, and a service that stays full is
//! reported as `Full` within the call's timeout.

mod common;

use common::{daemon_handler, isolated, synthetic_gait};
use gaitd::body::BodyPlan;
use gaitd::ipc::{IpcClient, IpcClientError, IpcServer, PortLimits};
use std::time::{Duration, Instant};

const TIMEOUT: Duration = Duration::from_secs(10);

#[test]
fn twenty_idle_subscribers_and_twenty_idle_clients_leave_room_for_gaitctl() {
    let domain = isolated("many");
    let settings = &domain.settings;
    assert!(settings.limits().max_subscribers >= 64 && settings.limits().max_clients >= 32);
    let (_, handler) = daemon_handler(BodyPlan::Six);
    let server = IpcServer::spawn(settings.clone(), handler).unwrap();
    let gait = synthetic_gait(3);
    server.publish_gait(&gait).unwrap();

    let mut idle = Vec::new();
    for _ in 0..20 {
        let mut client = IpcClient::connect(settings).unwrap();
        assert_eq!(client.current_gait(TIMEOUT).unwrap(), gait);
        idle.push(client);
    }
    for _ in 0..20 {
        let mut client = IpcClient::connect(settings).unwrap();
        client.capabilities(TIMEOUT).unwrap();
        idle.push(client);
    }
    let mut late = IpcClient::connect(settings).unwrap();
    assert_eq!(late.current_gait(TIMEOUT).unwrap(), gait);
    late.capabilities(TIMEOUT).unwrap();
    drop(idle);
    drop(late);
    server.shutdown().unwrap();
}

#[test]
fn a_full_service_is_reported_within_the_timeout_and_other_calls_still_work() {
    let domain = isolated("full");
    let settings = domain
        .settings
        .clone()
        .with_limits(PortLimits::new(2, 2).unwrap());
    let (_, handler) = daemon_handler(BodyPlan::Six);
    let server = IpcServer::spawn(settings.clone(), handler).unwrap();
    server.publish_gait(&synthetic_gait(1)).unwrap();

    let mut subscribers = Vec::new();
    for _ in 0..2 {
        let mut client = IpcClient::connect(&settings).unwrap();
        client.current_gait(TIMEOUT).unwrap();
        subscribers.push(client);
    }
    let mut third = IpcClient::connect(&settings).unwrap();
    let started = Instant::now();
    let error = third.current_gait(Duration::from_millis(300)).unwrap_err();
    let waited = started.elapsed();
    assert!(
        matches!(
            error,
            IpcClientError::Full {
                port: "subscriber",
                limit: 2,
                ..
            }
        ),
        "{error}"
    );
    assert!(
        waited >= Duration::from_millis(300) && waited < Duration::from_secs(3),
        "{waited:?}"
    );
    assert!(error.to_string().contains("max_subscribers"), "{error}");
    // The capability service is not full: a client that only measures is not held up by the
    // subscribers (it opens no subscriber).
    third.capabilities(TIMEOUT).unwrap();
    // A slot that frees up is taken by a retry within the timeout.
    subscribers.pop();
    third.current_gait(TIMEOUT).unwrap();
    drop(subscribers);
    drop(third);
    server.shutdown().unwrap();
}

#[test]
fn limits_are_validated() {
    assert!(PortLimits::new(1, 32).is_err());
    assert!(PortLimits::new(64, 4096).is_err());
    let settings: gaitd::ipc::IpcSettings =
        toml::from_str("max_subscribers = 128\nmax_clients = 48\n").unwrap();
    assert_eq!(settings.limits(), PortLimits::new(128, 48).unwrap());
    let error = toml::from_str::<gaitd::ipc::IpcSettings>("max_clients = 0\n").unwrap_err();
    assert!(
        error.to_string().contains("expected from 2 to 1024"),
        "{error}"
    );
}
