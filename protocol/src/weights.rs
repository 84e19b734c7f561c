//! Versioned weight blobs over iceoryx2: a `#[repr(C)]` header plus the burn record bytes as one `[u8]` slice, with the last one kept for late subscribers.

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::service::attribute::{AttributeKey, AttributeValue};

use crate::{PROTOCOL_VERSION, ProtocolError};

/// Which network a blob holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum WeightsKind {
    /// The skill model: encoder q, decoder π_l, prior p.
    Skills = 1,
}

/// The header that travels with every weight blob.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("sisl::WeightsHeader")]
pub struct WeightsHeader {
    /// [`PROTOCOL_VERSION`] of the sender.
    pub protocol: u32,
    /// [`WeightsKind`] as a number.
    pub kind: u32,
    /// Monotonic weights version, starting at 1.
    pub version: u64,
    /// Training step the weights come from.
    pub step: u64,
    /// Length of the payload in bytes.
    pub len: u64,
    /// FNV-1a hash of the payload, checked by the receiver.
    pub checksum: u64,
}

/// FNV-1a, 64 bit: cheap, and enough to catch a torn or mismatched blob.
pub fn checksum(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

type Factory = iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, [u8], WeightsHeader>;

/// A node and the service's port factory, with the protocol version, kind and layout as attributes.
fn open_service(service: &str, kind: WeightsKind, layout: &str) -> Result<(Node<ipc::Service>, Factory), ProtocolError> {
    let err = |m: String| ProtocolError::Open { service: service.to_string(), message: m };
    // iceoryx2 warns on every start that it found no config file; only errors concern the user
    // (IOX2_LOG_LEVEL overrides).
    set_log_level_from_env_or(LogLevel::Error);
    let node = NodeBuilder::new().create::<ipc::Service>().map_err(|e| err(format!("{e:?}")))?;
    let name: ServiceName = service.try_into().map_err(|e| err(format!("bad service name ({e:?})")))?;
    let key = |k: &str| -> Result<AttributeKey, ProtocolError> { k.try_into().map_err(|e| err(format!("attribute key {k}: {e:?}"))) };
    let value = |v: &str| -> Result<AttributeValue, ProtocolError> { v.try_into().map_err(|e| err(format!("attribute value {v}: {e:?}"))) };
    let mut verifier = AttributeVerifier::new();
    for (k, v) in
        [("sisl.protocol", PROTOCOL_VERSION.to_string()), ("sisl.kind", (kind as u32).to_string()), ("sisl.layout", layout.to_string())]
    {
        verifier = verifier.require(&key(k)?, &value(&v)?).map_err(|e| err(format!("{e:?}")))?;
    }
    let factory = node
        .service_builder(&name)
        .publish_subscribe::<[u8]>()
        .user_header::<WeightsHeader>()
        .history_size(1)
        .subscriber_max_buffer_size(4)
        .max_subscribers(64)
        .max_publishers(1)
        .open_or_create_with_attributes(&verifier)
        .map_err(|e| err(format!("{e:?} (is a process of another sisl build, protocol version or network size using this run id?)")))?;
    Ok((node, factory))
}

/// Publishes weight blobs of one kind and layout on a service; the newest stays available to
/// subscribers that join later (history of one).
pub struct WeightsPublisher {
    _node: Node<ipc::Service>,
    factory: Factory,
    publisher: Publisher<ipc::Service, [u8], WeightsHeader>,
    service: String,
    kind: WeightsKind,
    version: u64,
}

impl WeightsPublisher {
    /// Opens (or creates) `service` for `kind` weights of `layout` (a description of the network
    /// sizes: a subscriber expecting another layout is refused when it opens the service).
    pub fn new(service: &str, kind: WeightsKind, layout: &str) -> Result<Self, ProtocolError> {
        let (node, factory) = open_service(service, kind, layout)?;
        let publisher = factory
            .publisher_builder()
            .initial_max_slice_len(1 << 16)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| ProtocolError::Open { service: service.into(), message: format!("{e:?}") })?;
        Ok(WeightsPublisher { _node: node, factory, publisher, service: service.into(), kind, version: 0 })
    }

    /// Subscribers currently connected.
    pub fn subscribers(&self) -> usize {
        self.factory.dynamic_config().number_of_subscribers()
    }

    /// Sends `bytes` as the next version; returns that version.
    pub fn publish(&mut self, step: u64, bytes: &[u8]) -> Result<u64, ProtocolError> {
        let terr = |m: String| ProtocolError::Transport { service: self.service.clone(), message: m };
        let mut sample = self.publisher.loan_slice_uninit(bytes.len()).map_err(|e| terr(format!("loan: {e:?}")))?;
        let version = self.version + 1;
        *sample.user_header_mut() = WeightsHeader {
            protocol: PROTOCOL_VERSION,
            kind: self.kind as u32,
            version,
            step,
            len: bytes.len() as u64,
            checksum: checksum(bytes),
        };
        sample.write_from_slice(bytes).send().map_err(|e| terr(format!("send: {e:?}")))?;
        self.publisher.update_connections().map_err(|e| terr(format!("update connections: {e:?}")))?;
        self.version = version;
        Ok(version)
    }
}

/// A received blob.
#[derive(Debug, Clone, PartialEq)]
pub struct ReceivedWeights {
    pub header: WeightsHeader,
    pub bytes: Vec<u8>,
}

/// Receives weight blobs of one kind and layout; checks every header.
pub struct WeightsSubscriber {
    _node: Node<ipc::Service>,
    subscriber: Subscriber<ipc::Service, [u8], WeightsHeader>,
    service: String,
    kind: WeightsKind,
    last_version: u64,
    /// Blobs dropped because their header was wrong (protocol, kind, length, checksum, version order).
    pub rejected: u64,
}

impl WeightsSubscriber {
    pub fn new(service: &str, kind: WeightsKind, layout: &str) -> Result<Self, ProtocolError> {
        let (node, factory) = open_service(service, kind, layout)?;
        let subscriber = factory
            .subscriber_builder()
            .buffer_size(4)
            .create()
            .map_err(|e| ProtocolError::Open { service: service.into(), message: format!("{e:?}") })?;
        Ok(WeightsSubscriber { _node: node, subscriber, service: service.into(), kind, last_version: 0, rejected: 0 })
    }

    /// The next valid blob, if one has arrived; invalid ones are counted in `rejected` and skipped.
    pub fn try_receive(&mut self) -> Result<Option<ReceivedWeights>, ProtocolError> {
        loop {
            let sample = self
                .subscriber
                .receive()
                .map_err(|e| ProtocolError::Transport { service: self.service.clone(), message: format!("{e:?}") })?;
            let Some(sample) = sample else { return Ok(None) };
            let h = *sample.user_header();
            let bytes = sample.payload();
            let valid = h.protocol == PROTOCOL_VERSION
                && h.kind == self.kind as u32
                && h.len == bytes.len() as u64
                && h.version > self.last_version
                && h.checksum == checksum(bytes);
            if !valid {
                self.rejected += 1;
                continue;
            }
            self.last_version = h.version;
            return Ok(Some(ReceivedWeights { header: h, bytes: bytes.to_vec() }));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn service(tag: &str) -> String {
        format!("sisl/test-{}-{tag}/skills", std::process::id())
    }

    #[test]
    fn a_blob_round_trips_with_its_header() {
        let name = service("roundtrip");
        let mut subscriber = WeightsSubscriber::new(&name, WeightsKind::Skills, "layout-a").unwrap();
        let mut publisher = WeightsPublisher::new(&name, WeightsKind::Skills, "layout-a").unwrap();
        let blob: Vec<u8> = (0..100_000u32).map(|i| (i % 251) as u8).collect();
        assert_eq!(publisher.publish(7, &blob).unwrap(), 1);
        let mut got = None;
        for _ in 0..1000 {
            got = subscriber.try_receive().unwrap();
            if got.is_some() {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        let got = got.expect("the blob arrives");
        assert_eq!((got.header.version, got.header.step, got.header.protocol), (1, 7, PROTOCOL_VERSION));
        assert_eq!(got.bytes, blob);
        assert_eq!(subscriber.rejected, 0);
    }

    #[test]
    fn another_layout_is_refused_when_the_service_opens() {
        let name = service("layout");
        let _publisher = WeightsPublisher::new(&name, WeightsKind::Skills, "skills/s4/a2/z10").unwrap();
        let err =
            WeightsSubscriber::new(&name, WeightsKind::Skills, "skills/s4/a2/z8").err().expect("a different layout is refused").to_string();
        assert!(err.contains(&name) && err.contains("another sisl build"), "{err}");
    }

    #[test]
    fn checksum_detects_a_flipped_byte() {
        let mut b = vec![1u8, 2, 3, 4];
        let c = checksum(&b);
        b[2] ^= 1;
        assert_ne!(c, checksum(&b));
    }
}
