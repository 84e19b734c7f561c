//! The learner host's bridge: sends every new skill, policy and control blob to the actor hosts (and the newest of each on request), and republishes remote actors' trajectories under proxy nodes that live exactly as long as the actors' zenoh presence tokens.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use sisl_config::role::RoleSetup;
use sisl_protocol::{BlobKind, BlobSubscriber, Control, MAX_ACTORS, TrajectoryHeader, TrajectoryPublisher, name_this_process, shutdown};
use zenoh::Wait;
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;

use crate::frame::{decode, encode, floats};
use crate::session::{Endpoints, Keys, open};
use crate::{Counts, downstream};

/// One blob service relayed outwards.
struct Outbound {
    kind: BlobKind,
    sub: BlobSubscriber,
    publisher: zenoh::pubsub::Publisher<'static>,
    /// The newest frame per slot, for a bridge that joins late.
    latest: BTreeMap<u32, Vec<u8>>,
}

/// Runs the learner host's side of run `setup` until the learner's Stop has been relayed and
/// `linger` has passed (or SIGINT/SIGTERM); an error when the learner vanishes without one.
pub fn run(setup: &RoleSetup, listen: Vec<String>, linger: Duration) -> anyhow::Result<Counts> {
    let (names, keys) = (&setup.names, Keys::new(&setup.names));
    name_this_process(&format!("{}bridge-hub", names.prefix()));
    let session = open(&Endpoints::Listen(listen))?;
    let z = |e: zenoh::Error| anyhow::anyhow!("zenoh: {e}");
    let mut out = Vec::new();
    for (kind, layout) in downstream(&setup.layouts()) {
        let service = keys.blob(kind);
        let publisher = session.declare_publisher(service.clone()).congestion_control(CongestionControl::Block).wait().map_err(z)?;
        out.push(Outbound { kind, sub: BlobSubscriber::new(&service, kind, &layout)?, publisher, latest: BTreeMap::new() });
    }
    let _token = session.liveliness().declare_token(keys.hub_alive()).wait().map_err(z)?;
    let alive = session.liveliness().declare_subscriber(keys.actors_alive()).history(true).wait().map_err(z)?;
    let trajectories = session.declare_subscriber(keys.trajectories()).wait().map_err(z)?;
    let latest = session.declare_queryable(keys.latest()).wait().map_err(z)?;
    let mut proxies: BTreeMap<u32, TrajectoryPublisher> = BTreeMap::new();
    let mut counts = Counts::default();
    let (mut learner_seen, mut stopped): (bool, Option<Instant>) = (false, None);
    eprintln!("sisl-bridge: learner host of run {} is listening", names.run().as_str());
    loop {
        let mut busy = false;
        for o in &mut out {
            while let Some(b) = o.sub.try_receive()? {
                busy = true;
                let frame = encode(&b.header, &b.bytes);
                o.publisher.put(frame.clone()).wait().map_err(z)?;
                o.latest.insert(b.header.slot, frame);
                counts.blobs += 1;
                if o.kind == BlobKind::Control {
                    learner_seen = true;
                    if matches!(Control::from_bytes(&b.bytes), Ok(Control::Stop)) {
                        stopped.get_or_insert_with(Instant::now);
                    }
                }
            }
        }
        while let Ok(Some(query)) = latest.try_recv() {
            for o in &out {
                for (slot, frame) in &o.latest {
                    query.reply(keys.latest_of(o.kind, *slot), frame.clone()).wait().map_err(z)?;
                }
            }
        }
        while let Ok(Some(sample)) = alive.try_recv() {
            let Some(id) = keys.actor_of(sample.key_expr().as_str()).filter(|&id| (id as usize) < MAX_ACTORS) else {
                counts.drop_with("hub", format!("presence token {} names no actor id below {MAX_ACTORS}", sample.key_expr()));
                continue;
            };
            if sample.kind() == SampleKind::Delete {
                if proxies.remove(&id).is_some() {
                    eprintln!("sisl-bridge: remote actor {id} is gone");
                }
            } else if let std::collections::btree_map::Entry::Vacant(slot) = proxies.entry(id) {
                let node = names.actor_node(id);
                slot.insert(TrajectoryPublisher::new_as(&names.trajectories(), setup.dims, MAX_ACTORS, 2, Some(&node))?);
                eprintln!("sisl-bridge: remote actor {id} joined");
            }
        }
        while let Ok(Some(sample)) = trajectories.try_recv() {
            busy = true;
            let bytes = sample.payload().to_bytes();
            let decoded = decode::<TrajectoryHeader>(&bytes).and_then(|(h, p)| Ok((h, floats(p)?)));
            match decoded {
                Ok((h, payload)) => match proxies.get_mut(&h.actor) {
                    Some(proxy) => match proxy.forward(&h, &payload) {
                        Ok(()) => counts.trajectories += 1,
                        Err(e) => counts.drop_with("hub", e),
                    },
                    None => counts.drop_with("hub", format!("a trajectory of actor {}, which is not present", h.actor)),
                },
                Err(e) => counts.drop_with("hub", e),
            }
        }
        let control = out.iter().find(|o| o.kind == BlobKind::Control).expect("control is relayed");
        if learner_seen && stopped.is_none() && control.sub.publishers() == 0 {
            anyhow::bail!("the learner of run {} is gone without stopping the run", names.run().as_str());
        }
        if stopped.is_some_and(|t| t.elapsed() >= linger) || shutdown::requested() {
            return Ok(counts);
        }
        if !busy {
            std::thread::sleep(Duration::from_micros(200));
        }
    }
}
