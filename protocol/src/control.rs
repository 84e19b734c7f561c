//! The learner's control messages to actors (work orders per iteration, stop), postcard-encoded and sent as [`crate::BlobKind::Control`] blobs.

use serde::{Deserialize, Serialize};

/// The layout attribute of the control service.
pub const CONTROL_LAYOUT: &str = "postcard/v1";

/// The task list an ordered episode's task comes from (a trajectory header carries it as its `u32`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[repr(u32)]
pub enum EpisodeSet {
    /// Meta-training tasks.
    Train = 0,
    /// Unseen meta-test tasks.
    Test = 1,
}

/// How an episode picks its task latent e and its skills.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeOrder {
    /// Learner-wide episode id: the trajectory carries it back, and each id is counted once.
    pub episode: u64,
    /// Which actor runs it.
    pub actor: u32,
    /// Which of the world's task lists `task` indexes.
    pub task_set: EpisodeSet,
    pub task: u32,
    /// Seed of the start-state noise and of the policy's samples.
    pub seed: u64,
    /// The task latent e the policy is conditioned on (`dim(e)` floats).
    pub latent: Vec<f32>,
    /// Sample skills from π_h (exploration) rather than take its mean.
    pub stochastic: bool,
    /// Which policy slot acts (0: the meta-trained π_h; 1 + i: the one fine-tuned on test task i).
    pub slot: u32,
    /// Which policy acts (SISL's π_imp ignores `latent` and `slot`).
    pub policy: crate::PolicyKind,
    /// SISL: the episode is offered to `B_on` (by the learner and the skill-trainer alike).
    pub online: bool,
}

/// One batch of work: the episodes of an iteration (or a part of meta-test) and the weight
/// versions they must run with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorkOrder {
    pub iteration: u32,
    /// The actor waits until it holds policy weights of at least this version in every slot it uses.
    pub policy_version: u64,
    /// ... and skills of at least this version.
    pub skill_version: u64,
    /// ... and, when an episode runs π_imp, π_imp weights of at least this version (0: none needed).
    pub flat_version: u64,
    /// SISL: the skill-refinement steps the skill-trainer takes for this iteration (the budget the
    /// learner's previous iteration earned, `sisl.budget`); 0 elsewhere.
    pub refine_steps: u32,
    pub episodes: Vec<EpisodeOrder>,
}

/// A control message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Control {
    Work(WorkOrder),
    /// SISL: the learner finished meta-training iteration `iteration` (a multiple of K_iter) and
    /// waits for the skill-trainer to publish its refined skills as a new version.
    Refresh {
        iteration: u32,
    },
    /// The run is over (or was interrupted): finish nothing more and exit 0.
    Stop,
}

impl Control {
    pub fn to_bytes(&self) -> Vec<u8> {
        postcard::to_allocvec(self).expect("control messages always serialise")
    }

    /// Decodes a message; bytes from the wire that do not parse are an error, never a panic.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, String> {
        postcard::from_bytes(bytes).map_err(|e| format!("undecodable control message: {e}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_work_order_round_trips_and_garbage_is_an_error() {
        let order = Control::Work(WorkOrder {
            iteration: 3,
            policy_version: 4,
            skill_version: 1,
            flat_version: 2,
            refine_steps: 40,
            episodes: vec![EpisodeOrder {
                episode: 9,
                actor: 1,
                task_set: EpisodeSet::Train,
                task: 17,
                seed: 5,
                latent: vec![0.5, -1.0],
                stochastic: true,
                slot: 0,
                policy: crate::PolicyKind::Flat,
                online: true,
            }],
        });
        assert_eq!(Control::from_bytes(&order.to_bytes()).unwrap(), order);
        assert!(Control::from_bytes(&[0xff, 0xff, 0xff]).is_err());
    }
}
