//! Versioned byte blobs over iceoryx2 (network weights, control messages): a `#[repr(C)]` header plus one `[u8]` slice, the last one kept for late subscribers.

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;

use crate::service::{Attributes, open_pubsub};
use crate::{PROTOCOL_VERSION, ProtocolError};

/// What a blob holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum BlobKind {
    /// The skill model: encoder q, decoder π_l, prior p (burn record bytes).
    Skills = 1,
    /// A high-level policy π_h (burn record bytes); `slot` says which one (see [`BlobHeader::slot`]).
    Policy = 2,
    /// A control message of the learner (postcard bytes of [`crate::Control`]).
    Control = 3,
    /// A flat policy's weights (burn record bytes: SISL's π_imp, SAC's, PEARL's), published by the learner.
    FlatPolicy = 4,
    /// SISL's reward model R̂ (burn record bytes), learner → skill-trainer.
    RewardModel = 5,
}

impl BlobKind {
    /// Samples a subscriber may hold unread: policies (π_h, and SAC's flat ones) come as one per
    /// meta-test task at once.
    fn buffer(self) -> usize {
        match self {
            BlobKind::Skills => 4,
            BlobKind::Policy | BlobKind::FlatPolicy => 64,
            BlobKind::Control => 16,
            BlobKind::RewardModel => 4,
        }
    }
}

/// The header that travels with every blob.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, ZeroCopySend, serde::Serialize, serde::Deserialize)]
#[repr(C)]
#[type_name("sisl::BlobHeader")]
pub struct BlobHeader {
    /// [`PROTOCOL_VERSION`] of the sender.
    pub protocol: u32,
    /// [`BlobKind`] as a number.
    pub kind: u32,
    /// Which of several networks of one kind this is: 0 for the shared meta-trained policy, 1 + i for
    /// the policy fine-tuned on test task i. Always 0 for skills and control.
    pub slot: u32,
    /// Keeps the layout free of implicit padding.
    pub reserved: u32,
    /// Monotonic version per publisher, starting at 1.
    pub version: u64,
    /// Training step (weights) or iteration (control) the blob belongs to.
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

type Factory = iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, [u8], BlobHeader>;

fn kind_name(kind: BlobKind) -> &'static str {
    match kind {
        BlobKind::Skills => "skills",
        BlobKind::Policy => "policy",
        BlobKind::Control => "control",
        BlobKind::FlatPolicy => "flat_policy",
        BlobKind::RewardModel => "reward_model",
    }
}

/// A node and the service's port factory, with the protocol version, kind and layout as attributes.
fn open_service(service: &str, kind: BlobKind, layout: &str) -> Result<(Node<ipc::Service>, Factory), ProtocolError> {
    open_pubsub(service, &Attributes::new(kind_name(kind)).with("sisl.layout", layout), |b| {
        b.publish_subscribe::<[u8]>()
            .user_header::<BlobHeader>()
            .history_size(1)
            .subscriber_max_buffer_size(kind.buffer())
            .max_subscribers(64)
            .max_publishers(1)
    })
}

/// Publishes blobs of one kind and layout on a service; the newest stays available to
/// subscribers that join later (history of one).
pub struct BlobPublisher {
    _node: Node<ipc::Service>,
    factory: Factory,
    publisher: Publisher<ipc::Service, [u8], BlobHeader>,
    service: String,
    kind: BlobKind,
    version: u64,
}

impl BlobPublisher {
    /// Opens (or creates) `service` for `kind` blobs of `layout` (a description of the network
    /// sizes or message format: a subscriber expecting another layout is refused when it opens the service).
    pub fn new(service: &str, kind: BlobKind, layout: &str) -> Result<Self, ProtocolError> {
        let (node, factory) = open_service(service, kind, layout)?;
        let publisher = factory
            .publisher_builder()
            .initial_max_slice_len(1 << 16)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| ProtocolError::Open { service: service.into(), message: format!("{e:?}") })?;
        Ok(BlobPublisher { _node: node, factory, publisher, service: service.into(), kind, version: 0 })
    }

    /// Subscribers currently connected.
    pub fn subscribers(&self) -> usize {
        self.factory.dynamic_config().number_of_subscribers()
    }

    /// Connects subscribers that joined since the last send and hands them the kept blob; call it
    /// regularly while waiting, or a late subscriber gets nothing until the next send.
    pub fn refresh(&self) -> Result<(), ProtocolError> {
        self.publisher
            .update_connections()
            .map_err(|e| ProtocolError::Transport { service: self.service.clone(), message: format!("update connections: {e:?}") })
    }

    /// Sends `bytes` as the next version in slot 0; returns that version.
    pub fn publish(&mut self, step: u64, bytes: &[u8]) -> Result<u64, ProtocolError> {
        self.publish_slot(step, 0, bytes)
    }

    /// Sends `bytes` as the next version in `slot`; returns that version.
    pub fn publish_slot(&mut self, step: u64, slot: u32, bytes: &[u8]) -> Result<u64, ProtocolError> {
        let terr = |m: String| ProtocolError::Transport { service: self.service.clone(), message: m };
        let mut sample = self.publisher.loan_slice_uninit(bytes.len()).map_err(|e| terr(format!("loan: {e:?}")))?;
        let version = self.version + 1;
        *sample.user_header_mut() = BlobHeader {
            protocol: PROTOCOL_VERSION,
            kind: self.kind as u32,
            slot,
            reserved: 0,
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

impl BlobPublisher {
    /// Sends a blob received from elsewhere (a bridge) with its header unchanged, so its version and
    /// slot stay the original publisher's; refused when the header does not describe `bytes` or does
    /// not come after the last version sent.
    pub fn forward(&mut self, header: &BlobHeader, bytes: &[u8]) -> Result<(), ProtocolError> {
        let terr = |m: String| ProtocolError::Transport { service: self.service.clone(), message: m };
        let valid = header.protocol == PROTOCOL_VERSION
            && header.kind == self.kind as u32
            && header.len == bytes.len() as u64
            && header.checksum == checksum(bytes);
        if !valid {
            return Err(terr(format!("forwarded blob v{}: its header does not describe its bytes", header.version)));
        }
        if header.version <= self.version {
            return Err(terr(format!("forwarded blob v{} after v{}", header.version, self.version)));
        }
        let mut sample = self.publisher.loan_slice_uninit(bytes.len()).map_err(|e| terr(format!("loan: {e:?}")))?;
        *sample.user_header_mut() = *header;
        sample.write_from_slice(bytes).send().map_err(|e| terr(format!("send: {e:?}")))?;
        self.publisher.update_connections().map_err(|e| terr(format!("update connections: {e:?}")))?;
        self.version = header.version;
        Ok(())
    }

    /// Numbers the next blob `last + 1`: a restarted publisher (`sisl run --resume`) goes on from
    /// the versions its run had reached instead of starting again at 1.
    pub fn continue_after(&mut self, last: u64) {
        self.version = self.version.max(last);
    }

    /// The last version sent (0: none).
    pub fn version(&self) -> u64 {
        self.version
    }
}

/// A received blob.
#[derive(Debug, Clone, PartialEq)]
pub struct ReceivedBlob {
    pub header: BlobHeader,
    pub bytes: Vec<u8>,
}

/// Receives blobs of one kind and layout; checks every header.
pub struct BlobSubscriber {
    _node: Node<ipc::Service>,
    factory: Factory,
    subscriber: Subscriber<ipc::Service, [u8], BlobHeader>,
    service: String,
    kind: BlobKind,
    last_version: u64,
    /// Blobs dropped because their header was wrong (protocol, kind, length, checksum, version order).
    pub rejected: u64,
}

impl BlobSubscriber {
    pub fn new(service: &str, kind: BlobKind, layout: &str) -> Result<Self, ProtocolError> {
        let (node, factory) = open_service(service, kind, layout)?;
        let subscriber = factory
            .subscriber_builder()
            .buffer_size(kind.buffer())
            .create()
            .map_err(|e| ProtocolError::Open { service: service.into(), message: format!("{e:?}") })?;
        Ok(BlobSubscriber { _node: node, factory, subscriber, service: service.into(), kind, last_version: 0, rejected: 0 })
    }

    /// Publishers connected now (0 once the sender is gone).
    pub fn publishers(&self) -> usize {
        self.factory.dynamic_config().number_of_publishers()
    }

    /// The next valid blob, if one has arrived; invalid ones are counted in `rejected` and skipped.
    pub fn try_receive(&mut self) -> Result<Option<ReceivedBlob>, ProtocolError> {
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
            return Ok(Some(ReceivedBlob { header: h, bytes: bytes.to_vec() }));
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
        let mut subscriber = BlobSubscriber::new(&name, BlobKind::Skills, "layout-a").unwrap();
        let mut publisher = BlobPublisher::new(&name, BlobKind::Skills, "layout-a").unwrap();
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
        // A resumed publisher goes on from the run's versions, never back.
        publisher.continue_after(4);
        assert_eq!(publisher.publish(8, &blob).unwrap(), 5);
        publisher.continue_after(2);
        assert_eq!(publisher.version(), 5);
    }

    #[test]
    fn another_layout_is_refused_when_the_service_opens() {
        let name = service("layout");
        let _publisher = BlobPublisher::new(&name, BlobKind::Skills, "skills/s4/a2/z10").unwrap();
        let err = BlobSubscriber::new(&name, BlobKind::Skills, "skills/s4/a2/z8").err().expect("a different layout is refused").to_string();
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
