//! An actor host's bridge: republishes the learner's blobs locally with their original versions (the newest of each fetched on joining), sends the local actors' trajectories to the learner's host, and holds a zenoh presence token for every live local actor.

use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};

use sisl_config::role::RoleSetup;
use sisl_protocol::{
    BlobHeader, BlobKind, BlobPublisher, Control, MAX_ACTORS, TrajectorySubscriber, live_node_names, name_this_process, shutdown,
};
use zenoh::Wait;
use zenoh::liveliness::LivelinessToken;
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;

use crate::frame::{decode, encode, float_bytes};
use crate::session::{Endpoints, Keys, open};
use crate::{Counts, downstream};

/// How often the local actors' presence is looked at.
const PRESENCE_CHECK: Duration = Duration::from_millis(250);
/// How long to wait for the learner's host before giving up (as long as an actor waits for a learner).
const HUB_WAIT: Duration = Duration::from_secs(600);

/// One blob service relayed inwards.
struct Inbound {
    kind: BlobKind,
    sub: zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    publisher: BlobPublisher,
}

impl Inbound {
    /// Republishes a frame locally when it is newer than what was sent; true for the learner's Stop.
    fn relay(&mut self, frame: &[u8], counts: &mut Counts) -> bool {
        let (header, bytes) = match decode::<BlobHeader>(frame) {
            Ok(d) => d,
            Err(e) => {
                counts.drop_with("actor host", e);
                return false;
            }
        };
        if header.version <= self.publisher.version() {
            return false; // already relayed (the newest-on-join answer overlaps the live stream)
        }
        match self.publisher.forward(&header, bytes) {
            Ok(()) => counts.blobs += 1,
            Err(e) => {
                counts.drop_with("actor host", e);
                return false;
            }
        }
        self.kind == BlobKind::Control && matches!(Control::from_bytes(bytes), Ok(Control::Stop))
    }
}

/// Runs an actor host's side of run `setup` until the learner's Stop has been relayed and `linger`
/// has passed (or SIGINT/SIGTERM); an error when the learner's host goes away without one.
pub fn run(setup: &RoleSetup, connect: Vec<String>, linger: Duration) -> anyhow::Result<Counts> {
    let (names, keys) = (&setup.names, Keys::new(&setup.names));
    name_this_process(&format!("{}bridge-remote", names.prefix()));
    let session = open(&Endpoints::Connect(connect))?;
    let z = |e: zenoh::Error| anyhow::anyhow!("zenoh: {e}");
    let hub = session.liveliness().declare_subscriber(keys.hub_alive()).history(true).wait().map_err(z)?;
    let mut inbound = Vec::new();
    for (kind, layout) in downstream(&setup.layouts()) {
        let service = keys.blob(kind);
        let sub = session.declare_subscriber(service.clone()).wait().map_err(z)?;
        inbound.push(Inbound { kind, sub, publisher: BlobPublisher::new(&service, kind, &layout)? });
    }
    let mut local = TrajectorySubscriber::new(&names.trajectories(), setup.dims, MAX_ACTORS, names.run().hash())?;
    let outbound = session.declare_publisher(keys.trajectories()).congestion_control(CongestionControl::Block).wait().map_err(z)?;
    let mut tokens: BTreeMap<u32, LivelinessToken> = BTreeMap::new();
    let mut counts = Counts::default();
    let (mut hub_seen, mut stopped, mut checked): (bool, Option<Instant>, Option<Instant>) = (false, None, None);
    eprintln!("sisl-bridge: actor host of run {} is connecting", names.run().as_str());
    let started = Instant::now();
    loop {
        let mut busy = false;
        while let Ok(Some(sample)) = hub.try_recv() {
            if sample.kind() == SampleKind::Delete {
                if stopped.is_some() {
                    return Ok(counts);
                }
                anyhow::bail!("the learner's host of run {} went away without stopping the run", names.run().as_str());
            }
            hub_seen = true;
            eprintln!("sisl-bridge: reached the learner's host");
            catch_up(&session, &keys, &mut inbound, &mut counts)?;
        }
        for i in &mut inbound {
            while let Ok(Some(sample)) = i.sub.try_recv() {
                busy = true;
                if i.relay(&sample.payload().to_bytes(), &mut counts) {
                    stopped.get_or_insert_with(Instant::now);
                }
            }
            i.publisher.refresh()?;
        }
        while let Some(t) = local.try_receive()? {
            busy = true;
            outbound.put(encode(t.header(), &float_bytes(t.payload()))).wait().map_err(z)?;
            counts.trajectories += 1;
        }
        if local.rejected > 0 {
            counts.drop_with("actor host", format!("a local trajectory failed validation ({:?})", local.last_rejection));
            local.rejected = 0;
        }
        if hub_seen && checked.is_none_or(|t| t.elapsed() >= PRESENCE_CHECK) {
            checked = Some(Instant::now());
            let live: BTreeSet<u32> = live_node_names().iter().filter_map(|n| names.actor_of_node(n)).collect();
            tokens.retain(|id, _| live.contains(id));
            for id in live {
                if let std::collections::btree_map::Entry::Vacant(slot) = tokens.entry(id) {
                    slot.insert(session.liveliness().declare_token(keys.actor_alive(id)).wait().map_err(z)?);
                }
            }
        }
        if stopped.is_some_and(|t| t.elapsed() >= linger) || shutdown::requested() {
            return Ok(counts);
        }
        if !hub_seen && started.elapsed() > HUB_WAIT {
            anyhow::bail!("the learner's host of run {} did not answer within {HUB_WAIT:?}", names.run().as_str());
        }
        if !busy {
            std::thread::sleep(Duration::from_micros(200));
        }
    }
}

/// Fetches the newest blob of every service and slot from the learner's host and republishes them
/// in version order (late actors then find them like local ones would).
fn catch_up(session: &zenoh::Session, keys: &Keys, inbound: &mut [Inbound], counts: &mut Counts) -> anyhow::Result<()> {
    let replies = session.get(keys.latest()).wait().map_err(|e| anyhow::anyhow!("zenoh: {e}"))?;
    let mut frames: Vec<(u32, u64, Vec<u8>)> = Vec::new();
    while let Ok(reply) = replies.recv() {
        let Ok(sample) = reply.result() else { continue };
        let kind: Option<u32> = sample.key_expr().as_str().rsplit('/').nth(1).and_then(|k| k.parse().ok());
        let bytes = sample.payload().to_bytes().into_owned();
        match (kind, decode::<BlobHeader>(&bytes)) {
            (Some(kind), Ok((h, _))) => frames.push((kind, h.version, bytes)),
            (_, Err(e)) => counts.drop_with("actor host", e),
            (None, _) => counts.drop_with("actor host", format!("a reply under {}", sample.key_expr())),
        }
    }
    frames.sort_by_key(|(kind, version, _)| (*kind, *version));
    for (kind, _, frame) in frames {
        if let Some(i) = inbound.iter_mut().find(|i| i.kind as u32 == kind) {
            i.relay(&frame, counts);
        }
    }
    Ok(())
}
