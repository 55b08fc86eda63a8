//! The client side of the daemon's IPC, as gaitctl uses it: the current gait (the publisher's
//! history sample), the latest status, waiting for the next gait on the event service, and
//! reading or updating capabilities. Not Send (iceoryx2 ports are not): use it on one thread.
//! Ports are opened on first use; a service that is full is retried until the call's timeout.

use super::command::{CapabilityCommand, CapabilityReply, Rejection};
use super::private::{self, PrivacyError};
use super::wire::{CapabilityRequest, CapabilityResponse, GaitSample, StatusSample, WireError};
use super::{IpcEvent, IpcService, IpcSettings, qos};
use crate::body::BodyPlan;
use crate::capabilities::{CapabilitiesFile, LegPatch, LegPatches, LegSelector};
use crate::published::{DaemonStatus, PublishedGait};
use iceoryx2::node::{Node, NodeCreationFailure};
use iceoryx2::port::client::Client;
use iceoryx2::port::listener::{Listener, ListenerCreateError, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::subscriber::{Subscriber, SubscriberCreateError};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::EventOpenError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
use iceoryx2::service::builder::request_response::RequestResponseOpenError;
use iceoryx2::service::port_factory::client::ClientCreateError;
use std::fmt::Display;
use std::thread;
use std::time::{Duration, Instant};

/// Until a subscriber has received its first sample, waits are cut into slices this long: the
/// history sample arrives when the publisher next refreshes its connections, and no event
/// announces it. Once a sample has arrived every later one comes with an event.
const HISTORY_POLL: Duration = Duration::from_millis(10);
/// First and longest pause between two looks for a capability response. The daemon answers in
/// well under a millisecond once woken, so the looks come quickly; the cap keeps what the client
/// adds to a late reply below 0.1 ms (a cap of 2 ms turned a reply ready after 1.3 ms into one
/// seen after 2.5 ms). A look is one atomic read of shared memory, so even a wait until the
/// timeout costs little CPU.
const RESPONSE_POLL_MIN: Duration = Duration::from_micros(20);
const RESPONSE_POLL_MAX: Duration = Duration::from_micros(100);
/// Pause between two tries at a full service (after cleaning up dead nodes).
const FULL_RETRY_PAUSE: Duration = Duration::from_millis(50);
/// How long [`IpcClient::connect`] waits for room in a full service.
pub const DEFAULT_CONNECT_TIMEOUT: Duration = Duration::from_secs(1);
const NODE_NAME: &str = "gaitd-client";

/// Why a client call failed. `NotRunning` and `PermissionDenied` are the two a user can fix.
#[derive(Debug, thiserror::Error)]
pub enum IpcClientError {
    #[error(
        "gaitd is not running: {reason} (services {service_prefix}/..., iceoryx2 root path \
         {root}, prefix {prefix:?}); start the daemon, or pass the --ipc-prefix it runs with"
    )]
    NotRunning {
        reason: String,
        service_prefix: String,
        root: String,
        prefix: String,
    },
    #[error(
        "permission denied opening the iceoryx2 {what} ({detail}): iceoryx2 resources are \
         owner-only, so run this client as the daemon's user (for the packaged service: \
         sudo -u gaitd ...)"
    )]
    PermissionDenied { what: String, detail: String },
    #[error(
        "service {service:?} does not match this client ({detail}): the daemon runs another \
         gaitd version"
    )]
    Incompatible { service: String, detail: String },
    #[error(
        "gaitd's service {service:?} has no room for another {port} (all {limit} in use) after \
         retrying for {timeout:?}: close idle gaitctl or Python clients, or raise [ipc] \
         max_subscribers / max_clients in the daemon's config and restart it"
    )]
    Full {
        service: String,
        port: &'static str,
        limit: usize,
        timeout: Duration,
    },
    #[error(transparent)]
    NotPrivate(PrivacyError),
    #[error("no {what} from gaitd within {timeout:?}")]
    Timeout {
        what: &'static str,
        timeout: Duration,
    },
    #[error("gaitd sent a {what} that does not decode: {source}")]
    BadPayload {
        what: &'static str,
        #[source]
        source: WireError,
    },
    #[error("the request cannot be encoded: {0}")]
    BadRequest(#[source] WireError),
    #[error("iceoryx2 {what} failed: {detail}")]
    Iceoryx { what: String, detail: String },
}

use super::{CapabilityService, EventService, GaitService, StatusService};

/// A connection to one daemon instance (one [`IpcSettings`]). Ports are opened when a call first
/// needs them, so `gaitctl measure` takes no subscriber slot and `gaitctl status` no client slot.
pub struct IpcClient {
    settings: IpcSettings,
    root: String,
    // Ports before their services, services before the node (field order is drop order).
    gait_subscriber: Option<Subscriber<ipc::Service, GaitSample, ()>>,
    status_subscriber: Option<Subscriber<ipc::Service, StatusSample, ()>>,
    capability_client: Option<Client<ipc::Service, CapabilityRequest, (), CapabilityResponse, ()>>,
    listener: Option<Listener<ipc::Service>>,
    wake_notifier: Option<Notifier<ipc::Service>>,
    gait_service: GaitService,
    status_service: Option<StatusService>,
    capability_service: Option<CapabilityService>,
    event_service: Option<EventService>,
    wake_service: Option<EventService>,
    node: Node<ipc::Service>,
    latest_gait: Option<PublishedGait>,
    /// Whether `latest_gait` arrived after the last gait this client returned.
    gait_unreturned: bool,
    latest_status: Option<DaemonStatus>,
}

/// The three kinds of open error share these cases.
enum OpenFailure {
    DoesNotExist,
    PermissionDenied,
    Incompatible,
    /// The service admits no further node (process).
    Full,
    Other,
}

fn classify_pub_sub(error: &PublishSubscribeOpenError) -> OpenFailure {
    match error {
        PublishSubscribeOpenError::DoesNotExist => OpenFailure::DoesNotExist,
        PublishSubscribeOpenError::InsufficientPermissions => OpenFailure::PermissionDenied,
        PublishSubscribeOpenError::ExceedsMaxNumberOfNodes => OpenFailure::Full,
        PublishSubscribeOpenError::IncompatibleTypes
        | PublishSubscribeOpenError::IncompatibleMessagingPattern
        | PublishSubscribeOpenError::IncompatibleAttributes
        | PublishSubscribeOpenError::DoesNotSupportRequestedMinBufferSize
        | PublishSubscribeOpenError::DoesNotSupportRequestedMinHistorySize
        | PublishSubscribeOpenError::IncompatibleOverflowBehavior => OpenFailure::Incompatible,
        _ => OpenFailure::Other,
    }
}

fn classify_request_response(error: &RequestResponseOpenError) -> OpenFailure {
    match error {
        RequestResponseOpenError::DoesNotExist => OpenFailure::DoesNotExist,
        RequestResponseOpenError::InsufficientPermissions => OpenFailure::PermissionDenied,
        RequestResponseOpenError::ExceedsMaxNumberOfNodes => OpenFailure::Full,
        RequestResponseOpenError::IncompatibleRequestOrResponseType
        | RequestResponseOpenError::IncompatibleMessagingPattern
        | RequestResponseOpenError::IncompatibleAttributes => OpenFailure::Incompatible,
        _ => OpenFailure::Other,
    }
}

fn classify_event(error: &EventOpenError) -> OpenFailure {
    match error {
        EventOpenError::DoesNotExist => OpenFailure::DoesNotExist,
        EventOpenError::InsufficientPermissions => OpenFailure::PermissionDenied,
        EventOpenError::ExceedsMaxNumberOfNodes => OpenFailure::Full,
        EventOpenError::IncompatibleMessagingPattern | EventOpenError::IncompatibleAttributes => {
            OpenFailure::Incompatible
        }
        _ => OpenFailure::Other,
    }
}

/// One try at opening a service or creating a port.
enum Attempt {
    /// Refused because the service is full: worth retrying until the deadline.
    Full {
        port: &'static str,
        limit: usize,
    },
    Failed(IpcClientError),
}

impl IpcClient {
    /// [`IpcClient::connect_within`] with [`DEFAULT_CONNECT_TIMEOUT`].
    pub fn connect(settings: &IpcSettings) -> Result<IpcClient, IpcClientError> {
        IpcClient::connect_within(settings, DEFAULT_CONNECT_TIMEOUT)
    }

    /// Creates this client's node and checks that a daemon serves the settings' services; no
    /// port is opened yet. Fails with [`IpcClientError::NotRunning`] when the services do not
    /// exist (or exist without a daemon publishing on them), with
    /// [`IpcClientError::PermissionDenied`] when they belong to another user, and with
    /// [`IpcClientError::Full`] when the service stays full for `timeout`.
    pub fn connect_within(
        settings: &IpcSettings,
        timeout: Duration,
    ) -> Result<IpcClient, IpcClientError> {
        let deadline = Instant::now() + timeout;
        let config = settings.iceoryx_config();
        let root = settings.effective_root_path();
        let prefix = settings.iceoryx_prefix().to_string();
        private::prepare(settings).map_err(IpcClientError::NotPrivate)?;
        let node = NodeBuilder::new()
            .name(&NodeName::new(NODE_NAME).expect("a valid node name"))
            .config(&config)
            // Leave SIGINT/SIGTERM to the process (Ctrl-C ends `gaitctl watch`); a killed
            // client's resources are removed by the next node creation's dead-node cleanup.
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|error| match settings.root_path_access_problem() {
                Some(detail) => IpcClientError::PermissionDenied {
                    what: "node".to_string(),
                    detail,
                },
                None if error == NodeCreationFailure::InsufficientPermissions => {
                    IpcClientError::PermissionDenied {
                        what: "node".to_string(),
                        detail: format!("root path {root}, prefix {prefix:?}"),
                    }
                }
                None => iceoryx("node creation", error),
            })?;
        private::secure_management_segments(settings).map_err(IpcClientError::NotPrivate)?;

        let gait_name = settings.iceoryx_service_name(IpcService::Gait);
        let gait_service = open_retrying(&node, settings, &gait_name, deadline, timeout, || {
            node.service_builder(&gait_name)
                .publish_subscribe::<GaitSample>()
                .open()
                .map_err(|e| service_attempt(settings, &gait_name, classify_pub_sub(&e), &e))
        })?;
        // Services outlive their daemon while any client holds them open.
        if gait_service.dynamic_config().number_of_publishers() == 0 {
            return Err(not_running(
                settings,
                format!("service {:?} has no publisher", gait_name.as_str()),
            ));
        }
        Ok(IpcClient {
            settings: settings.clone(),
            root,
            gait_subscriber: None,
            status_subscriber: None,
            capability_client: None,
            listener: None,
            wake_notifier: None,
            gait_service,
            status_service: None,
            capability_service: None,
            event_service: None,
            wake_service: None,
            node,
            latest_gait: None,
            gait_unreturned: false,
            latest_status: None,
        })
    }

    /// Opens the gait subscriber (and the event listener that announces new gaits).
    fn open_gait_subscriber(
        &mut self,
        deadline: Instant,
        timeout: Duration,
    ) -> Result<(), IpcClientError> {
        self.open_listener(deadline, timeout)?;
        if self.gait_subscriber.is_some() {
            return Ok(());
        }
        let name = self.settings.iceoryx_service_name(IpcService::Gait);
        let subscriber = create_subscriber(
            &self.node,
            &self.settings,
            &self.gait_service,
            &name,
            "gait",
            deadline,
            timeout,
        )?;
        self.gait_subscriber = Some(subscriber);
        // The history sample arrives once the daemon's thread updates its connections: wake it.
        self.wake(deadline, timeout);
        Ok(())
    }

    fn open_status_subscriber(
        &mut self,
        deadline: Instant,
        timeout: Duration,
    ) -> Result<(), IpcClientError> {
        self.open_listener(deadline, timeout)?;
        if self.status_subscriber.is_some() {
            return Ok(());
        }
        let name = self.settings.iceoryx_service_name(IpcService::Status);
        if self.status_service.is_none() {
            let settings = &self.settings;
            let service = open_retrying(&self.node, settings, &name, deadline, timeout, || {
                self.node
                    .service_builder(&name)
                    .publish_subscribe::<StatusSample>()
                    .open()
                    .map_err(|e| service_attempt(settings, &name, classify_pub_sub(&e), &e))
            })?;
            self.status_service = Some(service);
        }
        let Some(service) = &self.status_service else {
            unreachable!("opened above")
        };
        let subscriber = create_subscriber(
            &self.node,
            &self.settings,
            service,
            &name,
            "status",
            deadline,
            timeout,
        )?;
        self.status_subscriber = Some(subscriber);
        self.wake(deadline, timeout);
        Ok(())
    }

    fn open_listener(
        &mut self,
        deadline: Instant,
        timeout: Duration,
    ) -> Result<(), IpcClientError> {
        if self.listener.is_some() {
            return Ok(());
        }
        let name = self.settings.iceoryx_service_name(IpcService::Events);
        if self.event_service.is_none() {
            let settings = &self.settings;
            let service = loop {
                let opened = open_retrying(&self.node, settings, &name, deadline, timeout, || {
                    self.node
                        .service_builder(&name)
                        .event()
                        .open()
                        .map_err(|e| service_attempt(settings, &name, classify_event(&e), &e))
                });
                match opened {
                    // `connect` saw the gait publisher, which the daemon creates before its event
                    // service: a daemon still starting, not one that is absent. Wait for it.
                    Err(IpcClientError::NotRunning { .. }) if Instant::now() < deadline => {
                        thread::sleep(STARTING_RETRY_PAUSE.min(deadline - Instant::now()));
                    }
                    opened => break opened?,
                }
            };
            self.event_service = Some(service);
        }
        let Some(service) = &self.event_service else {
            unreachable!("opened above")
        };
        let limit = service.static_config().max_listeners();
        let listener = open_retrying(&self.node, &self.settings, &name, deadline, timeout, || {
            service.listener_builder().create().map_err(|e| match e {
                ListenerCreateError::ExceedsMaxSupportedListeners => Attempt::Full {
                    port: "listener",
                    limit,
                },
                e => Attempt::Failed(iceoryx("creating the event listener", e)),
            })
        })?;
        self.listener = Some(listener);
        Ok(())
    }

    fn open_capability_client(
        &mut self,
        deadline: Instant,
        timeout: Duration,
    ) -> Result<(), IpcClientError> {
        if self.capability_client.is_some() {
            return Ok(());
        }
        let name = self.settings.iceoryx_service_name(IpcService::Capabilities);
        if self.capability_service.is_none() {
            let settings = &self.settings;
            let service = open_retrying(&self.node, settings, &name, deadline, timeout, || {
                self.node
                    .service_builder(&name)
                    .request_response::<CapabilityRequest, CapabilityResponse>()
                    .open()
                    .map_err(|e| {
                        service_attempt(settings, &name, classify_request_response(&e), &e)
                    })
            })?;
            self.capability_service = Some(service);
        }
        let Some(service) = &self.capability_service else {
            unreachable!("opened above")
        };
        let limit = service.static_config().max_clients();
        let client = open_retrying(&self.node, &self.settings, &name, deadline, timeout, || {
            service.client_builder().create().map_err(|e| match e {
                ClientCreateError::ExceedsMaxSupportedClients => Attempt::Full {
                    port: "client",
                    limit,
                },
                e => Attempt::Failed(iceoryx("creating the capability client", e)),
            })
        })?;
        self.capability_client = Some(client);
        Ok(())
    }

    /// Wakes the daemon's IPC thread (`<prefix>/wake`). Best effort: a daemon without the wake
    /// service, or one whose notifier slots are full, still answers within its fallback cycle.
    fn wake(&mut self, deadline: Instant, timeout: Duration) {
        if self.wake_notifier.is_none() {
            let name = self.settings.iceoryx_service_name(IpcService::Wake);
            if self.wake_service.is_none() {
                let settings = &self.settings;
                let opened = open_retrying(&self.node, settings, &name, deadline, timeout, || {
                    self.node
                        .service_builder(&name)
                        .event()
                        .open()
                        .map_err(|e| service_attempt(settings, &name, classify_event(&e), &e))
                });
                match opened {
                    Ok(service) => self.wake_service = Some(service),
                    Err(error) => {
                        tracing::debug!("IPC: cannot open {name}: {error}");
                        return;
                    }
                }
            }
            let Some(service) = &self.wake_service else {
                return;
            };
            match service
                .notifier_builder()
                .default_event_id(EventId::new(qos::WAKE_EVENT_ID))
                .create()
            {
                Ok(notifier) => self.wake_notifier = Some(notifier),
                Err(error) => {
                    tracing::debug!("IPC: cannot notify {name}: {error}");
                    return;
                }
            }
        }
        if let Some(notifier) = &self.wake_notifier
            && let Err(error) = notifier.notify()
        {
            tracing::debug!("IPC: waking the daemon failed: {error}");
        }
    }

    pub fn settings(&self) -> &IpcSettings {
        &self.settings
    }

    /// The gait the daemon publishes now: the newest one received, or (right after connecting)
    /// the publisher's history sample, waiting up to `timeout` for it.
    pub fn current_gait(&mut self, timeout: Duration) -> Result<PublishedGait, IpcClientError> {
        let deadline = Instant::now() + timeout;
        self.open_gait_subscriber(deadline, timeout)?;
        self.wait_for(
            "gait",
            timeout,
            |client| client.latest_gait.is_some(),
            |client| {
                client.drain_gaits()?;
                Ok(client
                    .latest_gait
                    .clone()
                    .inspect(|_| client.gait_unreturned = false))
            },
        )
    }

    /// The next gait this client has not returned yet, waiting up to `timeout` on the event
    /// service. Right after connecting that is the current gait; after `current_gait` or an
    /// earlier `wait_for_gait` it is the next one the daemon publishes.
    pub fn wait_for_gait(&mut self, timeout: Duration) -> Result<PublishedGait, IpcClientError> {
        let deadline = Instant::now() + timeout;
        self.open_gait_subscriber(deadline, timeout)?;
        self.wait_for(
            "new gait",
            timeout,
            |client| client.latest_gait.is_some(),
            |client| {
                client.drain_gaits()?;
                if !client.gait_unreturned {
                    return Ok(None);
                }
                client.gait_unreturned = false;
                Ok(client.latest_gait.clone())
            },
        )
    }

    /// The newest status, waiting up to `timeout` for the first one.
    pub fn status(&mut self, timeout: Duration) -> Result<DaemonStatus, IpcClientError> {
        let deadline = Instant::now() + timeout;
        self.open_status_subscriber(deadline, timeout)?;
        self.wait_for(
            "status",
            timeout,
            |client| client.latest_status.is_some(),
            |client| {
                client.drain_statuses()?;
                Ok(client.latest_status.clone())
            },
        )
    }

    /// The current capabilities and model version.
    pub fn capabilities(&mut self, timeout: Duration) -> Result<CapabilityReply, IpcClientError> {
        self.send_request(&CapabilityRequest::read(None), timeout)
    }

    /// Patches one leg or every leg. A rejection is a successful call whose reply says
    /// `outcome: Err(..)`; the daemon then changed nothing.
    pub fn update_capabilities(
        &mut self,
        plan: BodyPlan,
        selector: LegSelector,
        patch: &LegPatch,
        timeout: Duration,
    ) -> Result<CapabilityReply, IpcClientError> {
        let command = CapabilityCommand::Update {
            plan,
            selector,
            patch: *patch,
        };
        let request = CapabilityRequest::try_from(&command).map_err(IpcClientError::BadRequest)?;
        self.send_request(&request, timeout)
    }

    /// Applies a capability file as one request: its `[all]` merged under each `[leg.N]`
    /// (`CapabilitiesFile::patches`, as `gaitd evaluate` reads it), validated once by the daemon,
    /// one model version, all or nothing. A file naming a leg twice is refused here.
    pub fn apply_file(
        &mut self,
        file: &CapabilitiesFile,
        timeout: Duration,
    ) -> Result<CapabilityReply, IpcClientError> {
        let patches = match file.patches() {
            Ok(patches) => patches,
            Err(error) => {
                let mut reply = self.capabilities(timeout)?;
                reply.outcome = Err(Rejection::from(&error));
                return Ok(reply);
            }
        };
        let plan = BodyPlan::from_legs(file.legs as u64).expect("checked by patches");
        self.update_legs(plan, patches, timeout)
    }

    /// Patches each leg with its own fields as one request (op 3): one model version, all or
    /// nothing.
    pub fn update_legs(
        &mut self,
        plan: BodyPlan,
        patches: LegPatches,
        timeout: Duration,
    ) -> Result<CapabilityReply, IpcClientError> {
        let command = CapabilityCommand::UpdateLegs { plan, patches };
        let request = CapabilityRequest::try_from(&command).map_err(IpcClientError::BadRequest)?;
        self.send_request(&request, timeout)
    }

    /// Sends any request as it is (also a malformed one, which the daemon answers with a
    /// rejection) and waits up to `timeout` for the response.
    pub fn send_request(
        &mut self,
        request: &CapabilityRequest,
        timeout: Duration,
    ) -> Result<CapabilityReply, IpcClientError> {
        let deadline = Instant::now() + timeout;
        self.open_capability_client(deadline, timeout)?;
        let (Some(service), Some(client)) = (&self.capability_service, &self.capability_client)
        else {
            unreachable!("opened above")
        };
        if service.dynamic_config().number_of_servers() == 0 {
            return Err(self.not_running("the capability service has no server".to_string()));
        }
        let pending = client
            .send_copy(*request)
            .map_err(|e| iceoryx("sending the capability request", e))?;
        self.wake(deadline, timeout);
        let mut pause = RESPONSE_POLL_MIN;
        loop {
            let disconnected = !pending.is_connected();
            // Looked at after the connection state, so a response sent just before the server
            // dropped the request is still seen.
            match pending.receive() {
                Ok(Some(response)) => {
                    return CapabilityReply::try_from(response.payload()).map_err(|source| {
                        IpcClientError::BadPayload {
                            what: "capability response",
                            source,
                        }
                    });
                }
                Ok(None) => {}
                Err(error) => return Err(iceoryx("receiving the capability response", error)),
            }
            if disconnected {
                return Err(self.not_running(
                    "the daemon dropped the capability request without answering".to_string(),
                ));
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(IpcClientError::Timeout {
                    what: "capability response",
                    timeout,
                });
            }
            thread::sleep(pause.min(deadline - now));
            pause = (pause * 2).min(RESPONSE_POLL_MAX);
        }
    }

    fn not_running(&self, reason: String) -> IpcClientError {
        IpcClientError::NotRunning {
            reason,
            service_prefix: self.settings.service_prefix().to_string(),
            root: self.root.clone(),
            prefix: self.settings.iceoryx_prefix().to_string(),
        }
    }

    fn drain_gaits(&mut self) -> Result<(), IpcClientError> {
        let Some(subscriber) = &self.gait_subscriber else {
            return Ok(());
        };
        loop {
            match subscriber.receive() {
                Ok(Some(sample)) => {
                    let gait = PublishedGait::try_from(sample.payload()).map_err(|source| {
                        IpcClientError::BadPayload {
                            what: "gait",
                            source,
                        }
                    })?;
                    self.latest_gait = Some(gait);
                    self.gait_unreturned = true;
                }
                Ok(None) => return Ok(()),
                Err(error) => return Err(iceoryx("receiving gaits", error)),
            }
        }
    }

    fn drain_statuses(&mut self) -> Result<(), IpcClientError> {
        let Some(subscriber) = &self.status_subscriber else {
            return Ok(());
        };
        loop {
            match subscriber.receive() {
                Ok(Some(sample)) => {
                    let status = DaemonStatus::try_from(sample.payload()).map_err(|source| {
                        IpcClientError::BadPayload {
                            what: "status",
                            source,
                        }
                    })?;
                    self.latest_status = Some(status);
                }
                Ok(None) => return Ok(()),
                Err(error) => return Err(iceoryx("receiving statuses", error)),
            }
        }
    }

    /// Calls `probe` until it yields a value, sleeping on the event service in between;
    /// `settled` says whether the subscriber probed has had its history sample.
    fn wait_for<T>(
        &mut self,
        what: &'static str,
        timeout: Duration,
        settled: fn(&Self) -> bool,
        mut probe: impl FnMut(&mut Self) -> Result<Option<T>, IpcClientError>,
    ) -> Result<T, IpcClientError> {
        let deadline = Instant::now() + timeout;
        // After a stop event the publisher disappears a moment later: look again soon.
        let mut stop_heard = false;
        let stop_id = EventId::new(IpcEvent::ServerStopping.id());
        loop {
            if let Some(value) = probe(self)? {
                return Ok(value);
            }
            if self.gait_service.dynamic_config().number_of_publishers() == 0 {
                return Err(self.not_running("the daemon stopped".to_string()));
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(IpcClientError::Timeout { what, timeout });
            }
            let slice = if stop_heard || !settled(self) {
                HISTORY_POLL.min(deadline - now)
            } else {
                deadline - now
            };
            let Some(listener) = &self.listener else {
                thread::sleep(slice);
                continue;
            };
            match listener.timed_wait(|activation| stop_heard |= activation.id == stop_id, slice) {
                Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                Err(error) => return Err(iceoryx("waiting for events", error)),
            }
        }
    }
}

fn not_running(settings: &IpcSettings, reason: String) -> IpcClientError {
    IpcClientError::NotRunning {
        reason,
        service_prefix: settings.service_prefix().to_string(),
        root: settings.effective_root_path(),
        prefix: settings.iceoryx_prefix().to_string(),
    }
}

/// Turns a service open error into an [`Attempt`].
fn service_attempt(
    settings: &IpcSettings,
    service: &ServiceName,
    failure: OpenFailure,
    error: &dyn Display,
) -> Attempt {
    Attempt::Failed(match failure {
        OpenFailure::DoesNotExist => not_running(
            settings,
            format!("service {:?} does not exist", service.as_str()),
        ),
        OpenFailure::PermissionDenied => IpcClientError::PermissionDenied {
            what: format!("service {:?}", service.as_str()),
            detail: format!(
                "root path {}, prefix {:?}",
                settings.effective_root_path(),
                settings.iceoryx_prefix()
            ),
        },
        OpenFailure::Incompatible => IpcClientError::Incompatible {
            service: service.to_string(),
            detail: error.to_string(),
        },
        OpenFailure::Full => {
            return Attempt::Full {
                port: "node",
                limit: settings.limits().max_nodes(),
            };
        }
        OpenFailure::Other => iceoryx(&format!("opening {:?}", service.as_str()), error),
    })
}

/// Runs `attempt` until it succeeds, fails for a reason other than a full service, or the
/// deadline passes. Between tries the node cleans up dead nodes, whose ports may be what fills
/// the service (a killed client's ports linger until then).
/// A subscriber with the documented QoS (history for late joiners), retried while the service is
/// full; `what` names the service in errors.
fn create_subscriber<T>(
    node: &Node<ipc::Service>,
    settings: &IpcSettings,
    service: &iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>,
    name: &ServiceName,
    what: &str,
    deadline: Instant,
    timeout: Duration,
) -> Result<Subscriber<ipc::Service, T, ()>, IpcClientError>
where
    T: std::fmt::Debug + ZeroCopySend + 'static,
{
    let limit = service.static_config().max_subscribers();
    open_retrying(node, settings, name, deadline, timeout, || {
        service
            .subscriber_builder()
            .history_request(qos::HISTORY_SIZE)
            .buffer_size(qos::SUBSCRIBER_MAX_BUFFER_SIZE)
            .create()
            .map_err(|e| match e {
                SubscriberCreateError::ExceedsMaxSupportedSubscribers => Attempt::Full {
                    port: "subscriber",
                    limit,
                },
                e => Attempt::Failed(iceoryx(&format!("creating the {what} subscriber"), e)),
            })
    })
}

/// How often a client retries a service that a starting daemon has not created yet.
const STARTING_RETRY_PAUSE: Duration = Duration::from_millis(5);

fn open_retrying<T>(
    node: &Node<ipc::Service>,
    settings: &IpcSettings,
    service: &ServiceName,
    deadline: Instant,
    timeout: Duration,
    mut attempt: impl FnMut() -> Result<T, Attempt>,
) -> Result<T, IpcClientError> {
    loop {
        match attempt() {
            Ok(value) => return Ok(value),
            Err(Attempt::Failed(error)) => return Err(error),
            Err(Attempt::Full { port, limit }) => {
                let now = Instant::now();
                if now >= deadline {
                    return Err(IpcClientError::Full {
                        service: service.to_string(),
                        port,
                        limit,
                        timeout,
                    });
                }
                tracing::debug!(
                    "IPC: {service} has no free {port} ({} ...); retrying",
                    settings.service_prefix()
                );
                node.try_cleanup_dead_nodes();
                thread::sleep(FULL_RETRY_PAUSE.min(deadline - now));
            }
        }
    }
}

fn iceoryx(what: &str, error: impl Display) -> IpcClientError {
    IpcClientError::Iceoryx {
        what: what.to_string(),
        detail: error.to_string(),
    }
}
