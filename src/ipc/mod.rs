//! The daemon's IPC over iceoryx2: service names and event ids, the wire payloads (`wire`), the
//! `[ipc]` settings, the capability commands, the server thread the daemon runs (`server`) and the
//! client gaitctl uses (`client`). docs/ipc.md describes every service and byte.
//!
//! Services, all under the configurable service-name prefix (default `gaitd`):
//! - `<prefix>/gait`: publish-subscribe of [`wire::GaitSample`], history 1 (late joiners get the
//!   active gait at once).
//! - `<prefix>/status`: publish-subscribe of [`wire::StatusSample`], history 1, about 1 Hz and on
//!   change.
//! - `<prefix>/capabilities`: request-response, [`wire::CapabilityRequest`] ->
//!   [`wire::CapabilityResponse`].
//! - `<prefix>/events`: event service; ids in [`IpcEvent`].
//! - `<prefix>/wake`: event service the daemon's IPC thread sleeps on; clients notify it after
//!   sending a request or creating a subscriber, so the thread answers at once instead of polling.

pub mod client;
pub mod command;
pub mod private;
pub mod server;
pub mod settings;
pub mod wire;

pub use client::{IpcClient, IpcClientError};
pub use command::{CapabilityCommand, CapabilityReply, Rejection, RejectionCode};
pub use server::{CapabilityHandler, IpcServer, IpcServerError, IpcServerHandle};
pub use settings::{IpcSettings, PortLimits};

/// The five services the daemon offers, named `<service prefix>/<suffix>`.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum IpcService {
    Gait,
    Status,
    Capabilities,
    Events,
    Wake,
}

impl IpcService {
    pub const ALL: [IpcService; 5] = [
        IpcService::Gait,
        IpcService::Status,
        IpcService::Capabilities,
        IpcService::Events,
        IpcService::Wake,
    ];

    pub const fn suffix(self) -> &'static str {
        match self {
            IpcService::Gait => "gait",
            IpcService::Status => "status",
            IpcService::Capabilities => "capabilities",
            IpcService::Events => "events",
            IpcService::Wake => "wake",
        }
    }
}

/// Event ids notified on `<prefix>/events`. Values are part of the wire contract.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
#[repr(usize)]
pub enum IpcEvent {
    /// A new gait was published on `<prefix>/gait`.
    NewGait = 1,
    /// The model version changed (an accepted capability update, or a status or gait that
    /// carries a higher model version than any announced before).
    NewModelVersion = 2,
    /// A status sample was published on `<prefix>/status`.
    Status = 3,
    /// The daemon's IPC server is shutting down; its publishers and server go away next.
    ServerStopping = 4,
}

impl IpcEvent {
    pub const ALL: [IpcEvent; 4] = [
        IpcEvent::NewGait,
        IpcEvent::NewModelVersion,
        IpcEvent::Status,
        IpcEvent::ServerStopping,
    ];

    pub const fn id(self) -> usize {
        self as usize
    }

    pub fn from_id(id: usize) -> Option<IpcEvent> {
        IpcEvent::ALL.into_iter().find(|event| event.id() == id)
    }
}

/// Service QoS shared by server and documentation. Changing any of these changes what an
/// existing service accepts, so they are constants rather than settings; the client and
/// subscriber limits are `[ipc]` settings ([`PortLimits`]).
pub mod qos {
    /// Samples a late subscriber receives on connecting: the active gait / latest status.
    pub const HISTORY_SIZE: usize = 1;
    /// Largest subscriber buffer; the oldest sample is overwritten when it is full.
    pub const SUBSCRIBER_MAX_BUFFER_SIZE: usize = 2;
    /// One daemon per service: a second publisher or server is refused.
    pub const MAX_PUBLISHERS: usize = 1;
    pub const MAX_SERVERS: usize = 1;
    /// Notifiers on `<prefix>/events`: the daemon, and one same-user tool (which is why a
    /// `ServerStopping` must be confirmed, docs/ipc.md).
    pub const MAX_NOTIFIERS: usize = 2;
    /// Listeners on `<prefix>/wake`: the daemon's IPC thread, and room for its successor.
    pub const MAX_WAKE_LISTENERS: usize = 2;
    /// Event id clients notify on `<prefix>/wake`.
    pub const WAKE_EVENT_ID: usize = 1;
}

/// The four services' port factories, as both the server and the client hold them.
pub(crate) type GaitService = iceoryx2::service::port_factory::publish_subscribe::PortFactory<
    iceoryx2::service::ipc::Service,
    wire::GaitSample,
    (),
>;
pub(crate) type StatusService = iceoryx2::service::port_factory::publish_subscribe::PortFactory<
    iceoryx2::service::ipc::Service,
    wire::StatusSample,
    (),
>;
pub(crate) type CapabilityService = iceoryx2::service::port_factory::request_response::PortFactory<
    iceoryx2::service::ipc::Service,
    wire::CapabilityRequest,
    (),
    wire::CapabilityResponse,
    (),
>;
pub(crate) type EventService =
    iceoryx2::service::port_factory::event::PortFactory<iceoryx2::service::ipc::Service>;
