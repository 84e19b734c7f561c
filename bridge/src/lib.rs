//! `sisl-bridge`: carries a run's iceoryx2 services between hosts over zenoh — weights and work orders out to actor hosts, trajectories and actor presence back to the learner's host.

pub mod frame;
pub mod hub;
pub mod remote;
pub mod session;

use sisl_config::role::Layouts;
use sisl_protocol::{BlobKind, CONTROL_LAYOUT};

/// The blob services that flow from the learner's host to actor hosts, with their layouts.
pub fn downstream(layouts: &Layouts) -> Vec<(BlobKind, String)> {
    let mut out = vec![(BlobKind::Skills, layouts.skills.clone()), (BlobKind::Policy, layouts.policy.clone())];
    if let Some(l) = &layouts.flat_policy {
        out.push((BlobKind::FlatPolicy, l.clone()));
    }
    out.push((BlobKind::Control, CONTROL_LAYOUT.to_string()));
    out
}

/// What a bridge carried and dropped.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Counts {
    pub blobs: u64,
    pub trajectories: u64,
    /// Messages from the network or the other side that failed validation, dropped.
    pub dropped: u64,
}

impl Counts {
    /// Counts a dropped message; warns for the first ten and then every thousandth.
    pub fn drop_with(&mut self, side: &str, why: impl std::fmt::Display) {
        self.dropped += 1;
        if self.dropped <= 10 || self.dropped.is_multiple_of(1000) {
            eprintln!("warning: bridge ({side}): dropped a message ({} so far): {why}", self.dropped);
        }
    }
}
