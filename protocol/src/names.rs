//! Service names, namespaced by run id so that two runs on one host never see each other's messages.

use crate::ProtocolError;

/// A validated run id: 1–64 characters from `[A-Za-z0-9_-]`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct RunId(String);

impl RunId {
    pub fn new(id: &str) -> Result<Self, ProtocolError> {
        let ok = !id.is_empty() && id.len() <= 64 && id.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if ok { Ok(RunId(id.to_string())) } else { Err(ProtocolError::RunId(id.to_string())) }
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// FNV-1a of the id: carried in every trajectory header so a message of another run is dropped.
    pub fn hash(&self) -> u64 {
        crate::blob::checksum(self.0.as_bytes())
    }
}

/// The services of one run.
#[derive(Debug, Clone)]
pub struct ServiceNames {
    run: RunId,
}

impl ServiceNames {
    pub fn new(run: RunId) -> Self {
        ServiceNames { run }
    }

    pub fn run(&self) -> &RunId {
        &self.run
    }

    /// Skill weights (π_l, q, p), published by the skill-trainer.
    pub fn skills(&self) -> String {
        format!("sisl/{}/skills", self.run.as_str())
    }

    /// High-level policy weights, published by the learner.
    pub fn policy(&self) -> String {
        format!("sisl/{}/policy", self.run.as_str())
    }

    /// Flat policies' weights (SISL's π_imp, SAC's, PEARL's), published by the learner.
    pub fn flat_policy(&self) -> String {
        format!("sisl/{}/flat_policy", self.run.as_str())
    }

    /// Reward-model weights (SISL), published by the learner for the skill-trainer.
    pub fn reward_model(&self) -> String {
        format!("sisl/{}/reward_model", self.run.as_str())
    }

    /// The learner's control messages (work orders, stop).
    pub fn control(&self) -> String {
        format!("sisl/{}/control", self.run.as_str())
    }

    /// Trajectories, published by the actors.
    pub fn trajectories(&self) -> String {
        format!("sisl/{}/trajectories", self.run.as_str())
    }

    /// The prefix of every service of the run.
    pub fn prefix(&self) -> String {
        format!("sisl/{}/", self.run.as_str())
    }

    /// The iceoryx2 node name of actor `id`'s process (so the learner can tell whose node died).
    pub fn actor_node(&self, id: u32) -> String {
        format!("{}actor-{id}", self.prefix())
    }

    /// The actor id of a node named by [`ServiceNames::actor_node`] for this run.
    pub fn actor_of_node(&self, node: &str) -> Option<u32> {
        node.strip_prefix(&self.prefix())?.strip_prefix("actor-")?.parse().ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn actor_node_names_round_trip_and_stay_within_the_run() {
        let a = ServiceNames::new(RunId::new("r1-abc").unwrap());
        let b = ServiceNames::new(RunId::new("r1-abd").unwrap());
        assert_eq!(a.actor_of_node(&a.actor_node(7)), Some(7));
        assert_eq!(b.actor_of_node(&a.actor_node(7)), None, "another run's actor");
        assert_eq!(a.actor_of_node(&format!("{}learner", a.prefix())), None);
    }

    #[test]
    fn run_ids_are_checked_and_namespace_the_services() {
        assert!(RunId::new("maze2d__simpl__0").is_ok());
        for bad in ["", "a/b", "x y", &"a".repeat(65)] {
            assert!(RunId::new(bad).is_err(), "{bad}");
        }
        let a = ServiceNames::new(RunId::new("a").unwrap());
        let b = ServiceNames::new(RunId::new("b").unwrap());
        assert_ne!(a.skills(), b.skills());
    }
}
