//! The newest skill model, high-level policies (by slot) and flat policies (π_imp, or SAC's per test task, by slot) an actor has received, with their versions.

use std::collections::BTreeMap;

use burn::tensor::Device;
use sisl_config::role::RoleSetup;
use sisl_nets::weights::load_bytes;
use sisl_nets::{HighPolicy, ImpPolicy, SkillModel};
use sisl_protocol::{BlobKind, BlobSubscriber, EpisodeOrder, PolicyKind, ProtocolError, WorkOrder};

/// What the actor acts with.
pub struct NetsCache {
    skills_sub: BlobSubscriber,
    policy_sub: BlobSubscriber,
    pub skills: Option<SkillModel>,
    pub skill_version: u64,
    pub policies: BTreeMap<u32, HighPolicy>,
    /// Newest policy version received in any slot.
    pub policy_version: u64,
    /// Flat policies by slot (SISL's π_imp in slot 0; SAC's per test task) and the newest version.
    pub improvement: BTreeMap<u32, ImpPolicy>,
    pub flat_version: u64,
    /// Width of what conditions the flat policies: a task one-hot, or PEARL's latent (0: the run has none).
    pub flat_tasks: usize,
    flat_sub: Option<(BlobSubscriber, ImpPolicy)>,
    skill_template: SkillModel,
    policy_template: HighPolicy,
}

impl NetsCache {
    /// `train_tasks` sizes π_imp's task one-hot; flat policies are followed only in runs that have them.
    pub fn new(setup: &RoleSetup, device: &Device) -> Result<Self, ProtocolError> {
        let (config, names, layouts) = (&setup.config, &setup.names, setup.layouts());
        let (state_dim, action_dim) = (setup.dims.state, setup.dims.action);
        let skill_cfg = config.skills.model.clone().for_dims(state_dim, action_dim);
        let net = &config.high_level.net;
        let train_tasks = setup.world.num_tasks(sisl_envs::TaskSet::Train);
        let flat_tasks = config.run.algo.flat_policy_tasks(train_tasks, net.e_dim).unwrap_or(0);
        let flat_sub = match &layouts.flat_policy {
            Some(layout) => {
                let imp = &config.sisl.imp.net;
                let sub = BlobSubscriber::new(&names.flat_policy(), BlobKind::FlatPolicy, layout)?;
                Some((sub, imp.init_policy(state_dim, flat_tasks, action_dim, device)))
            }
            None => None,
        };
        Ok(NetsCache {
            improvement: BTreeMap::new(),
            flat_version: 0,
            flat_tasks,
            flat_sub,
            skills_sub: BlobSubscriber::new(&names.skills(), BlobKind::Skills, &layouts.skills)?,
            policy_sub: BlobSubscriber::new(&names.policy(), BlobKind::Policy, &layouts.policy)?,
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
        if let Some((sub, template)) = &mut self.flat_sub {
            while let Some(b) = sub.try_receive()? {
                let pi = load_bytes(template.clone(), &b.bytes).map_err(|e| anyhow::anyhow!("π_imp weights v{}: {e}", b.header.version))?;
                self.improvement.insert(b.header.slot, pi);
                self.flat_version = b.header.version;
            }
        }
        Ok(())
    }

    /// Whether the weights `order` asks for, for the episodes `mine`, have all arrived.
    pub fn ready(&self, order: &WorkOrder, mine: &[EpisodeOrder]) -> bool {
        let (flat, high): (Vec<&EpisodeOrder>, Vec<&EpisodeOrder>) = mine.iter().partition(|e| e.policy == PolicyKind::Flat);
        // The versions hold for every episode, so that all of an iteration acts under the same skills.
        let versions_ok = self.skill_version >= order.skill_version && self.policy_version >= order.policy_version;
        let high_ok = high.is_empty() || (self.skills.is_some() && high.iter().all(|e| self.policies.contains_key(&e.slot)));
        let flat_ok =
            flat.is_empty() || (self.flat_version >= order.flat_version && flat.iter().all(|e| self.improvement.contains_key(&e.slot)));
        versions_ok && high_ok && flat_ok
    }
}
