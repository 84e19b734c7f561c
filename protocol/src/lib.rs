//! The wire contract between roles: protocol version, service names, `#[repr(C)]` zero-copy message headers, and the iceoryx2 transport for weights.

pub mod names;
pub mod weights;

pub use names::{RunId, ServiceNames};
pub use weights::{WeightsHeader, WeightsKind, WeightsPublisher, WeightsSubscriber};

/// Bumped whenever a message layout or meaning changes; a process of another protocol version is
/// refused when it opens a service (a service attribute), not met with garbage later.
pub const PROTOCOL_VERSION: u32 = 1;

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
