//! The IPC server and client over real iceoryx2 services: late joiners, events, status,
//! capability round trips with their rejection codes, "not running" and a second server. Every
//! test has its own root path and prefix, so they run in parallel.

mod common;

use common::{daemon_handler, isolated, synthetic_gait};
use gaitd::body::BodyPlan;
use gaitd::capabilities::{CapabilitiesFile, LegPatch, LegSelector};
use gaitd::ipc::wire::CapabilityRequest;
use gaitd::ipc::{
    CapabilityReply, IpcClient, IpcClientError, IpcServer, IpcServerError, Rejection, RejectionCode,
};
use gaitd::published::{DaemonStatus, DriverState, StreamerStats};
use std::thread;
use std::time::Duration;

/// Generous: these bound a wait that normally ends within one server cycle (20 ms).
const TIMEOUT: Duration = Duration::from_secs(10);

fn patch(edit: impl FnOnce(&mut LegPatch)) -> LegPatch {
    let mut patch = LegPatch::default();
    edit(&mut patch);
    patch
}

#[test]
fn late_client_receives_the_published_gait_unchanged() {
    let domain = isolated("late");
    let settings = &domain.settings;
    let (_, handler) = daemon_handler(BodyPlan::Six);
    let server = IpcServer::spawn(settings.clone(), handler).unwrap();
    let published = synthetic_gait(41);
    server.publish_gait(&published).unwrap();
    // Give the server thread time to publish before the client exists: it must then rely on
    // the publisher's history.
    thread::sleep(Duration::from_millis(100));
    let mut client = IpcClient::connect(settings).unwrap();
    assert_eq!(client.current_gait(TIMEOUT).unwrap(), published);
    // A second look without a new publication still answers at once, with the same gait.
    assert_eq!(client.current_gait(Duration::ZERO).unwrap(), published);
    server.shutdown().unwrap();
}

#[test]
fn wait_for_gait_wakes_on_the_next_publication() {
    let domain = isolated("wait");
    let settings = &domain.settings;
    let (_, handler) = daemon_handler(BodyPlan::Six);
    let server = IpcServer::spawn(settings.clone(), handler).unwrap();
    let first = synthetic_gait(1);
    server.publish_gait(&first).unwrap();
    let mut client = IpcClient::connect(settings).unwrap();
    assert_eq!(client.current_gait(TIMEOUT).unwrap(), first);
    // Nothing new yet: a short wait times out.
    assert!(matches!(
        client.wait_for_gait(Duration::from_millis(100)),
        Err(IpcClientError::Timeout { .. })
    ));
    let second = synthetic_gait(2);
    thread::scope(|scope| {
        scope.spawn(|| {
            thread::sleep(Duration::from_millis(200));
            server.publish_gait(&second).unwrap();
        });
        assert_eq!(client.wait_for_gait(TIMEOUT).unwrap(), second);
    });
    server.shutdown().unwrap();
}

#[test]
fn status_round_trips() {
    let domain = isolated("status");
    let settings = &domain.settings;
    let (_, handler) = daemon_handler(BodyPlan::Eight);
    let server = IpcServer::spawn(settings.clone(), handler).unwrap();
    let status = DaemonStatus {
        generation: 1234,
        generations_per_second: 55.5,
        best_fitness: 10.0,
        mean_fitness: 6.25,
        model_version: 3,
        active_gait_generation: 1200,
        active_gait_fitness: 9.75,
        active_gait_model_version: 3,
        streamer: StreamerStats {
            ticks_sent: 100_000,
            late_ticks: 12,
            missed_ticks: 1,
            lateness_p50_us: 80,
            lateness_p99_us: 900,
            lateness_max_us: 4_000,
            write_errors: 2,
            guard_trips: 5,
            gait_switches: 17,
            driver_state: DriverState::Reconnecting,
        },
        uptime_ms: 3_600_000,
        driver: "serial".to_string(),
        storage: gaitd::published::StorageStatus {
            failing: true,
            failures: 3,
            last_checkpoint_unix_ns: 1_700_000_000_000_000_000,
        },
        active_gait_source: gaitd::published::GaitSource::Solver,
        optimum: gaitd::published::OptimumStatus {
            state: gaitd::published::OptimumState::Exact,
            model_version: 3,
            horizon_fitness: 10.0,
            long_run_fitness: 10.0,
            gap: 0.25,
            certified_optimal: false,
            learner_idle: false,
            solve_ms: 4_321,
        },
    };
    server.publish_status(&status).unwrap();
    let mut client = IpcClient::connect(settings).unwrap();
    assert_eq!(client.status(TIMEOUT).unwrap(), status);
    let later = DaemonStatus {
        generation: 1300,
        uptime_ms: 3_601_000,
        ..status
    };
    server.publish_status(&later).unwrap();
    // The newest status wins once it has arrived.
    let mut seen = client.status(TIMEOUT).unwrap();
    for _ in 0..100 {
        if seen == later {
            break;
        }
        thread::sleep(Duration::from_millis(20));
        seen = client.status(TIMEOUT).unwrap();
    }
    assert_eq!(seen, later);
    server.shutdown().unwrap();
}

#[test]
fn capability_read_and_accepted_updates() {
    let domain = isolated("caps");
    let settings = &domain.settings;
    let (state, handler) = daemon_handler(BodyPlan::Six);
    let server = IpcServer::spawn(settings.clone(), handler).unwrap();
    let mut client = IpcClient::connect(settings).unwrap();

    let read = client.capabilities(TIMEOUT).unwrap();
    assert_eq!(read.outcome, Ok(()));
    assert_eq!(read.model_version, 1);
    assert_eq!(read.capabilities, state.lock().unwrap().capabilities);

    let one = client
        .update_capabilities(
            BodyPlan::Six,
            LegSelector::One(3),
            &patch(|p| p.max_back = Some(3.5)),
            TIMEOUT,
        )
        .unwrap();
    assert_eq!(one.outcome, Ok(()));
    assert_eq!(one.model_version, 2);
    assert_eq!(one.capabilities.leg(3).max_back, 3.5);
    assert_eq!(one.capabilities.leg(2).max_back, 20.0);

    let all = client
        .update_capabilities(
            BodyPlan::Six,
            LegSelector::All,
            &patch(|p| {
                p.vertical_rate = Some(5.0);
                p.horizontal_rate = Some(8.0);
            }),
            TIMEOUT,
        )
        .unwrap();
    assert_eq!(all.model_version, 3);
    assert!(
        all.capabilities
            .legs()
            .iter()
            .all(|leg| leg.vertical_rate == 5.0 && leg.horizontal_rate == 8.0)
    );
    assert_eq!(all.capabilities.leg(3).max_back, 3.5);
    assert_eq!(all.capabilities, state.lock().unwrap().capabilities);
    server.shutdown().unwrap();
}

#[test]
fn bad_capability_updates_get_their_codes_and_change_nothing() {
    let domain = isolated("reject");
    let settings = &domain.settings;
    let (state, handler) = daemon_handler(BodyPlan::Six);
    let server = IpcServer::spawn(settings.clone(), handler).unwrap();
    let mut client = IpcClient::connect(settings).unwrap();
    let before = state.lock().unwrap().clone();

    let expect_rejection = |reply: CapabilityReply, code: RejectionCode, message: &str| {
        let rejection = reply.outcome.expect_err("must be rejected");
        assert_eq!(rejection.code, code, "{rejection}");
        assert_eq!(rejection.message, message);
        assert_eq!(reply.model_version, before.model_version);
        assert_eq!(reply.capabilities, before.capabilities);
    };
    let mut update = |plan, selector, patch: LegPatch| {
        client
            .update_capabilities(plan, selector, &patch, TIMEOUT)
            .unwrap()
    };
    expect_rejection(
        update(
            BodyPlan::Six,
            LegSelector::One(3),
            patch(|p| p.max_back = Some(f64::NAN)),
        ),
        RejectionCode::InvalidValue,
        "leg 3 max_back is NaN, expected a finite number",
    );
    expect_rejection(
        update(
            BodyPlan::Six,
            LegSelector::All,
            patch(|p| p.horizontal_rate = Some(-1.0)),
        ),
        RejectionCode::InvalidValue,
        "leg 0 horizontal_rate is -1, expected at least 0",
    );
    expect_rejection(
        update(
            BodyPlan::Six,
            LegSelector::One(6),
            patch(|p| p.max_up = Some(5.0)),
        ),
        RejectionCode::UnknownLeg,
        "unknown leg 6: a 6-legged robot has legs 0 to 5",
    );
    expect_rejection(
        update(
            BodyPlan::Eight,
            LegSelector::One(1),
            patch(|p| p.max_up = Some(5.0)),
        ),
        RejectionCode::WrongBodyPlan,
        "capabilities are for 8 legs, the model has 6",
    );
    expect_rejection(
        update(
            BodyPlan::Six,
            LegSelector::One(2),
            patch(|p| p.max_down = Some(12.0)),
        ),
        RejectionCode::MaxDownAboveMaxUp,
        "leg 2 max_down is 12, above its max_up 10",
    );

    let mut raw = |request: CapabilityRequest| client.send_request(&request, TIMEOUT).unwrap();
    let unknown_op = CapabilityRequest {
        op: 9,
        ..CapabilityRequest::read(None)
    };
    expect_rejection(
        raw(unknown_op),
        RejectionCode::MalformedRequest,
        "operation 9 is unknown: 0 reads, 1 updates one leg, 2 updates all legs, 3 updates each leg with its own fields",
    );
    let no_fields = CapabilityRequest {
        op: 2,
        legs: 6,
        ..CapabilityRequest::read(None)
    };
    expect_rejection(
        raw(no_fields),
        RejectionCode::MalformedRequest,
        "update names no field (field mask 0)",
    );
    let no_plan = CapabilityRequest {
        op: 1,
        field_mask: 1,
        values: [5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ..CapabilityRequest::read(None)
    };
    expect_rejection(
        raw(no_plan),
        RejectionCode::WrongBodyPlan,
        "request is for legs 0: an update must name the robot's body plan, 6 or 8",
    );
    expect_rejection(
        raw(CapabilityRequest::read(Some(BodyPlan::Eight))),
        RejectionCode::WrongBodyPlan,
        "capabilities are for 8 legs, the model has 6",
    );

    let after = state.lock().unwrap().clone();
    assert_eq!(after.model_version, before.model_version);
    assert_eq!(after.capabilities, before.capabilities);
    server.shutdown().unwrap();
}

#[test]
fn a_busy_handler_answers_code_six() {
    let domain = isolated("busy");
    let settings = &domain.settings;
    let (state, mut inner) = daemon_handler(BodyPlan::Eight);
    let handler = move |command| match command {
        gaitd::ipc::CapabilityCommand::Read => inner(command),
        update => {
            let current = inner(gaitd::ipc::CapabilityCommand::Read);
            let _ = update;
            CapabilityReply {
                outcome: Err(Rejection::busy("the learner did not confirm within 2 s")),
                ..current
            }
        }
    };
    let server = IpcServer::spawn(settings.clone(), handler).unwrap();
    let mut client = IpcClient::connect(settings).unwrap();
    let reply = client
        .update_capabilities(
            BodyPlan::Eight,
            LegSelector::One(7),
            &patch(|p| p.max_back = Some(4.0)),
            TIMEOUT,
        )
        .unwrap();
    let rejection = reply.outcome.unwrap_err();
    assert_eq!(rejection.code, RejectionCode::Busy);
    assert_eq!(rejection.message, "the learner did not confirm within 2 s");
    assert_eq!(state.lock().unwrap().model_version, 1);
    server.shutdown().unwrap();
}

#[test]
fn capability_files_are_checked_whole_then_applied() {
    let domain = isolated("file");
    let settings = &domain.settings;
    let (state, handler) = daemon_handler(BodyPlan::Six);
    let server = IpcServer::spawn(settings.clone(), handler).unwrap();
    let mut client = IpcClient::connect(settings).unwrap();

    let bad = CapabilitiesFile::parse("legs = 6\n[leg.1]\nmax_back = 4.0\n[leg.4]\nmax_up = -3.0\nmax_down = -1.0\nvertical_rate = -2.0\n")
        .unwrap();
    let reply = client.apply_file(&bad, TIMEOUT).unwrap();
    assert_eq!(reply.outcome.unwrap_err().code, RejectionCode::InvalidValue);
    assert_eq!(state.lock().unwrap().model_version, 1);

    // `lift_time` (what `calibrate` measures for model version 2) travels like the paper's
    // fields: the v2 payloads carried only those five, and a measured lift time was dropped.
    let good = CapabilitiesFile::parse(
        "legs = 6\n[all]\nhorizontal_rate = 9.0\n[leg.1]\nmax_back = 4.0\nlift_time = 0.375\n",
    )
    .unwrap();
    let reply = client.apply_file(&good, TIMEOUT).unwrap();
    assert_eq!(reply.outcome, Ok(()));
    // One file, one request, one model version.
    assert_eq!(reply.model_version, 2);
    assert_eq!(reply.capabilities.leg(1).max_back, 4.0);
    assert_eq!(reply.capabilities.leg(1).lift_time, 0.375);
    assert_eq!(reply.capabilities.leg(0).lift_time, 1.0);
    assert_eq!(reply.capabilities.leg(5).horizontal_rate, 9.0);
    assert_eq!(reply.capabilities, state.lock().unwrap().capabilities);

    let wrong_plan = CapabilitiesFile::parse("legs = 8\n[leg.7]\nmax_back = 4.0\n").unwrap();
    let reply = client.apply_file(&wrong_plan, TIMEOUT).unwrap();
    assert_eq!(
        reply.outcome.unwrap_err().code,
        RejectionCode::WrongBodyPlan
    );
    assert_eq!(state.lock().unwrap().model_version, 2);
    server.shutdown().unwrap();
}

#[test]
fn client_reports_not_running_without_a_daemon() {
    let domain = isolated("none");
    let settings = &domain.settings;
    let error = IpcClient::connect(settings).err().expect("no daemon");
    assert!(
        matches!(error, IpcClientError::NotRunning { .. }),
        "{error}"
    );
    let message = error.to_string();
    assert!(
        message.starts_with("gaitd is not running: service"),
        "{message}"
    );
    assert!(message.contains(settings.service_prefix()), "{message}");
}

#[test]
fn a_stopped_daemon_is_reported_as_not_running() {
    let domain = isolated("stop");
    let settings = &domain.settings;
    let (_, handler) = daemon_handler(BodyPlan::Six);
    let server = IpcServer::spawn(settings.clone(), handler).unwrap();
    let mut client = IpcClient::connect(settings).unwrap();
    server.shutdown().unwrap();
    // The waiting client hears the stop event (or sees the publisher gone).
    let error = client.wait_for_gait(TIMEOUT).unwrap_err();
    assert!(
        matches!(error, IpcClientError::NotRunning { .. }),
        "{error}"
    );
    let error = client.capabilities(TIMEOUT).unwrap_err();
    assert!(
        matches!(error, IpcClientError::NotRunning { .. }),
        "{error}"
    );
    drop(client);
    let error = IpcClient::connect(settings).err().expect("daemon stopped");
    assert!(
        matches!(error, IpcClientError::NotRunning { .. }),
        "{error}"
    );
}

#[test]
fn a_second_server_on_the_same_prefix_is_refused_and_a_restart_is_served() {
    let domain = isolated("twice");
    let settings = &domain.settings;
    let (_, handler) = daemon_handler(BodyPlan::Six);
    let first = IpcServer::spawn(settings.clone(), handler).unwrap();
    // A client keeps the services alive across the restart below.
    let mut client = IpcClient::connect(settings).unwrap();
    let (_, handler) = daemon_handler(BodyPlan::Six);
    let error = IpcServer::spawn(settings.clone(), handler)
        .err()
        .expect("a second server must be refused");
    assert!(
        matches!(error, IpcServerError::AlreadyServed { .. }),
        "{error}"
    );
    first.shutdown().unwrap();

    let (_, handler) = daemon_handler(BodyPlan::Six);
    let second = IpcServer::spawn(settings.clone(), handler).unwrap();
    let gait = synthetic_gait(9);
    second.publish_gait(&gait).unwrap();
    assert_eq!(client.wait_for_gait(TIMEOUT).unwrap(), gait);
    second.shutdown().unwrap();
}
