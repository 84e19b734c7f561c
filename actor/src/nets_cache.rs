//! The newest skill model, high-level policies (by slot) and π_imp an actor has received, with their versions.

use std::collections::BTreeMap;

use burn::tensor::Device;
use sisl_config::{Algo, Config};
use sisl_nets::weights::load_bytes;
use sisl_nets::{HighPolicy, ImpPolicy, SkillModel};
use sisl_protocol::{BlobKind, BlobSubscriber, EpisodeOrder, PolicyKind, ProtocolError, ServiceNames, WorkOrder};

/// What the actor acts with.
pub struct NetsCache {
    skills_sub: BlobSubscriber,
    policy_sub: BlobSubscriber,
    pub skills: Option<SkillModel>,
    pub skill_version: u64,
    pub policies: BTreeMap<u32, HighPolicy>,
    /// Newest policy version received in any slot.
    pub policy_version: u64,
    /// π_imp (SISL runs only) and its version.
    pub improvement: Option<ImpPolicy>,
    pub improvement_version: u64,
    improvement_sub: Option<(BlobSubscriber, ImpPolicy)>,
    skill_template: SkillModel,
    policy_template: HighPolicy,
}

impl NetsCache {
    /// `train_tasks` sizes π_imp's task one-hot; π_imp is followed only in SISL runs.
    pub fn new(
        config: &Config,
        names: &ServiceNames,
        state_dim: usize,
        action_dim: usize,
        train_tasks: usize,
        device: &Device,
    ) -> Result<Self, ProtocolError> {
        let skill_cfg = config.skills.model.clone().for_dims(state_dim, action_dim);
        let net = &config.high_level.net;
        let improvement_sub = if config.run.algo == Algo::Sisl {
            let imp = &config.sisl.imp.net;
            let layout = imp.policy_layout(state_dim, train_tasks, action_dim);
            let sub = BlobSubscriber::new(&names.improvement(), BlobKind::Improvement, &layout)?;
            Some((sub, imp.init_policy(state_dim, train_tasks, action_dim, device)))
        } else {
            None
        };
        Ok(NetsCache {
            improvement: None,
            improvement_version: 0,
            improvement_sub,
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
        if let Some((sub, template)) = &mut self.improvement_sub {
            while let Some(b) = sub.try_receive()? {
                let pi = load_bytes(template.clone(), &b.bytes).map_err(|e| anyhow::anyhow!("π_imp weights v{}: {e}", b.header.version))?;
                self.improvement = Some(pi);
                self.improvement_version = b.header.version;
            }
        }
        Ok(())
    }

    /// Whether the weights `order` asks for, for the episodes `mine`, have all arrived.
    pub fn ready(&self, order: &WorkOrder, mine: &[EpisodeOrder]) -> bool {
        let improvement = PolicyKind::Improvement as u32;
        let high_ok = mine.iter().filter(|e| e.policy != improvement).all(|e| self.policies.contains_key(&e.slot));
        let uses_imp = mine.iter().any(|e| e.policy == improvement);
        let imp_ok = !uses_imp || (self.improvement.is_some() && self.improvement_version >= order.improvement_version);
        self.skills.is_some()
            && self.skill_version >= order.skill_version
            && self.policy_version >= order.policy_version
            && high_ok
            && imp_ok
    }
}
