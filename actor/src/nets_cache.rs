//! The newest skill model and policies an actor has received, by slot, with their versions.

use std::collections::BTreeMap;

use burn::tensor::Device;
use sisl_config::Config;
use sisl_nets::weights::load_bytes;
use sisl_nets::{HighPolicy, SkillModel};
use sisl_protocol::{BlobKind, BlobSubscriber, ProtocolError, ServiceNames};

/// What the actor acts with.
pub struct NetsCache {
    skills_sub: BlobSubscriber,
    policy_sub: BlobSubscriber,
    pub skills: Option<SkillModel>,
    pub skill_version: u64,
    pub policies: BTreeMap<u32, HighPolicy>,
    /// Newest policy version received in any slot.
    pub policy_version: u64,
    skill_template: SkillModel,
    policy_template: HighPolicy,
}

impl NetsCache {
    pub fn new(config: &Config, names: &ServiceNames, state_dim: usize, action_dim: usize, device: &Device) -> Result<Self, ProtocolError> {
        let skill_cfg = config.skills.model.clone().for_dims(state_dim, action_dim);
        let net = &config.high_level.net;
        Ok(NetsCache {
            skills_sub: BlobSubscriber::new(&names.skills(), BlobKind::Skills, &skill_cfg.layout())?,
            policy_sub: BlobSubscriber::new(&names.policy(), BlobKind::Policy, &net.policy_layout(state_dim, skill_cfg.z_dim))?,
            skills: None,
            skill_version: 0,
            policies: BTreeMap::new(),
            policy_version: 0,
            skill_template: skill_cfg.init(device),
            policy_template: net.init_policy(state_dim, skill_cfg.z_dim, device),
        })
    }

    /// Takes in everything that has arrived. A blob that does not load into the network is an
    /// error: the layout attribute matched, so it means a broken sender.
    pub fn poll(&mut self) -> anyhow::Result<()> {
        while let Some(b) = self.skills_sub.try_receive()? {
            let model = load_bytes(self.skill_template.clone(), &b.bytes)
                .map_err(|e| anyhow::anyhow!("skill weights v{}: {e}", b.header.version))?;
            self.skills = Some(model);
            self.skill_version = b.header.version;
        }
        while let Some(b) = self.policy_sub.try_receive()? {
            let pi = load_bytes(self.policy_template.clone(), &b.bytes)
                .map_err(|e| anyhow::anyhow!("policy weights v{}: {e}", b.header.version))?;
            self.policies.insert(b.header.slot, pi);
            self.policy_version = b.header.version;
        }
        Ok(())
    }

    /// Whether the weights an order asks for have all arrived.
    pub fn ready(&self, skill_version: u64, policy_version: u64, slots: impl IntoIterator<Item = u32>) -> bool {
        let mut slots = slots.into_iter();
        self.skills.is_some()
            && self.skill_version >= skill_version
            && self.policy_version >= policy_version
            && slots.all(|s| self.policies.contains_key(&s))
    }
}
