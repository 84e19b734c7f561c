//! The wire contract between roles: protocol version, service names, `#[repr(C)]` zero-copy message headers, control messages, and the iceoryx2 transport.

pub mod blob;
pub mod control;
pub mod names;
pub mod service;
pub mod shutdown;
pub mod trajectory;
pub mod trajectory_view;

pub use blob::{BlobHeader, BlobKind, BlobPublisher, BlobSubscriber, ReceivedBlob};
pub use control::{CONTROL_LAYOUT, Control, EpisodeOrder, EpisodeSet, WorkOrder};
pub use names::{RunId, ServiceNames};
pub use service::{IPC_DOMAIN_VAR, clean_dead_nodes, ipc_config, live_node_names, name_this_process, services_with_prefix};
pub use trajectory::{
    PolicyKind, ReceivedTrajectory, Rejection, TrajectoryDims, TrajectoryHeader, TrajectoryPublisher, TrajectorySubscriber,
    TrajectoryWriter,
};
pub use trajectory_view::TrajectoryView;

/// Bumped whenever a message layout or meaning changes; a process of another protocol version is
/// refused when it opens a service (a service attribute), not met with garbage later.
pub const PROTOCOL_VERSION: u32 = 5;

/// Most actors (trajectory publishers) a run can have; every process opens the services with it.
pub const MAX_ACTORS: usize = 64;

/// Errors of the transport; each names the service and what did not match.
#[derive(Debug, thiserror::Error)]
pub enum ProtocolError {
    #[error("invalid run id '{0}': use 1-64 characters from [A-Za-z0-9_-]")]
    RunId(String),
    #[error("cannot open iceoryx2 service {service}: {message}")]
    Open { service: String, message: String },
    #[error("iceoryx2 service {service}: {message}")]
    Transport { service: String, message: String },
}
