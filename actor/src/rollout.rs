//! Runs one work order's episodes in lockstep: per H_s steps one batched π_h pass per policy slot picks the skills, per step one batched π_l pass decodes the actions of the π_h episodes and one batched flat-policy pass per slot acts in the π_imp (or SAC) episodes.

use std::collections::BTreeMap;
use std::time::Instant;

use anyhow::Context;
use burn::tensor::{Device, Tensor, TensorData};
use rand::RngExt;
use rand_distr::StandardNormal;
use sisl_core::rng::{SislRng, seeded};
use sisl_envs::{Env, LoadedWorld, TaskSet};
use sisl_nets::imp_policy::with_task_one_hot;
use sisl_protocol::{EpisodeOrder, EpisodeSet, PolicyKind, TrajectoryDims, TrajectoryHeader, TrajectoryPublisher, TrajectoryWriter};

use crate::NetsCache;

/// What one order cost.
#[derive(Debug, Clone, Copy, Default)]
pub struct RolloutStats {
    pub episodes: usize,
    pub env_steps: usize,
    pub seconds: f64,
}

struct Live {
    order: EpisodeOrder,
    env: Box<dyn Env + Send>,
    writer: TrajectoryWriter,
    rng: SislRng,
    z: Vec<f32>,
    ret: f32,
}

fn tensor(rows: Vec<f32>, n: usize, d: usize, device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(rows, [n, d]), device)
}

fn to_vec(t: Tensor<2>) -> Vec<f32> {
    t.into_data().try_into_vec::<f32>().expect("f32 tensors")
}

/// Everything an order needs besides the episodes.
pub struct RolloutContext<'a> {
    pub world: &'a LoadedWorld,
    pub dims: TrajectoryDims,
    pub actor: u32,
    pub run_hash: u64,
    pub iteration: u32,
    pub device: &'a Device,
}

fn is_flat(o: &EpisodeOrder) -> bool {
    o.policy == PolicyKind::Flat
}

/// Actions of the flat-policy episodes `members` of `live`, one batched pass per slot:
/// tanh(mean + std·ε), ε from each episode's own RNG (or ε = 0 when not stochastic). Written into
/// `actions` by row. A one-task policy (SAC's, one per test task) sees the one-hot `[1]`, PEARL's
/// the episode's latent instead of a one-hot.
fn flat_actions(live: &mut [Live], members: &[usize], nets: &NetsCache, ctx: &RolloutContext, actions: &mut [f32]) -> anyhow::Result<()> {
    let _span = tracing::info_span!("pi_imp", episodes = members.len()).entered();
    let (s, a, width) = (ctx.dims.state, ctx.dims.action, nets.flat_tasks);
    let mut by_slot: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
    for &i in members {
        by_slot.entry(live[i].order.slot).or_default().push(i);
    }
    for (slot, members) in by_slot {
        let pi = nets.improvement.get(&slot).with_context(|| format!("no flat policy weights for slot {slot}"))?;
        let mut x = Vec::with_capacity(members.len() * (s + width));
        for &i in &members {
            let o = &live[i].order;
            let obs = live[i].env.observation();
            if o.latent.is_empty() {
                let task = if width == 1 { 0 } else { o.task as usize };
                anyhow::ensure!(task < width, "episode {}: task {task} outside π_imp's {width} tasks", o.episode);
                x.extend(with_task_one_hot(obs, s, &[task], width));
            } else {
                // PEARL: the policy is conditioned on the episode's task latent.
                anyhow::ensure!(o.latent.len() == width, "episode {}: a latent of {} for a policy on {width}", o.episode, o.latent.len());
                x.extend_from_slice(obs);
                x.extend_from_slice(&o.latent);
            }
        }
        let n = members.len();
        let dist = pi.forward(tensor(x, n, s + width, ctx.device));
        let mean = to_vec(dist.mean);
        let std = to_vec(dist.log_std.exp());
        for (row, &i) in members.iter().enumerate() {
            let l = &mut live[i];
            for k in 0..a {
                let eps: f32 = if l.order.stochastic { l.rng.sample(StandardNormal) } else { 0.0 };
                actions[i * a + k] = (mean[row * a + k] + std[row * a + k] * eps).tanh();
            }
        }
    }
    Ok(())
}

/// Picks skills for the live episodes at a skill boundary, one batched π_h pass per slot.
fn choose_skills(live: &mut [&mut Live], nets: &NetsCache, ctx: &RolloutContext) -> anyhow::Result<()> {
    let _span = tracing::info_span!("pi_h", episodes = live.len()).entered();
    let skills = nets.skills.as_ref().context("no skill weights")?;
    let (s, z) = (ctx.dims.state, ctx.dims.z);
    let mut by_slot: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
    for (i, l) in live.iter().enumerate() {
        by_slot.entry(l.order.slot).or_default().push(i);
    }
    for (slot, members) in by_slot {
        let policy = nets.policies.get(&slot).with_context(|| format!("no policy weights for slot {slot}"))?;
        let e_dim = live[members[0]].order.latent.len();
        let mut states = Vec::with_capacity(members.len() * s);
        let mut state_e = Vec::with_capacity(members.len() * (s + e_dim));
        for &i in &members {
            let obs = live[i].env.observation();
            states.extend_from_slice(obs);
            state_e.extend_from_slice(obs);
            state_e.extend_from_slice(&live[i].order.latent);
        }
        let n = members.len();
        let prior = skills.prior(tensor(states, n, s, ctx.device));
        let dist = policy.forward(tensor(state_e, n, s + e_dim, ctx.device), &prior);
        let mean = to_vec(dist.mean.clone());
        let std = to_vec(dist.std());
        for (row, &i) in members.iter().enumerate() {
            let l = &mut *live[i];
            for k in 0..z {
                let eps: f32 = if l.order.stochastic { l.rng.sample(StandardNormal) } else { 0.0 };
                l.z[k] = mean[row * z + k] + std[row * z + k] * eps;
            }
            let boundary = l.env.elapsed_steps() / ctx.dims.horizon;
            l.writer.skill(boundary).copy_from_slice(&l.z);
        }
    }
    Ok(())
}

/// Runs `episodes` to their ends and publishes each as it finishes.
pub fn run_order(
    episodes: &[EpisodeOrder],
    nets: &NetsCache,
    publisher: &mut TrajectoryPublisher,
    ctx: &RolloutContext,
) -> anyhow::Result<RolloutStats> {
    let started = Instant::now();
    let (s, a, h) = (ctx.dims.state, ctx.dims.action, ctx.dims.horizon);
    let spec = ctx.world.spec().clone();
    let mut live = Vec::with_capacity(episodes.len());
    for o in episodes {
        let mut env = ctx.world.make_env();
        let set = match o.task_set {
            EpisodeSet::Train => TaskSet::Train,
            EpisodeSet::Test => TaskSet::Test,
        };
        env.reset(set, o.task as usize, o.seed)
            .with_context(|| format!("episode {}: task {} of the {} set", o.episode, o.task, set.name()))?;
        let writer = publisher.begin()?;
        live.push(Live { order: o.clone(), env, writer, rng: seeded(o.seed, 1), z: vec![0.0; ctx.dims.z], ret: 0.0 });
    }
    let mut stats = RolloutStats { episodes: episodes.len(), ..Default::default() };
    while !live.is_empty() {
        let mut at_boundary: Vec<&mut Live> = live.iter_mut().filter(|l| !is_flat(&l.order) && l.env.elapsed_steps() % h == 0).collect();
        if !at_boundary.is_empty() {
            choose_skills(&mut at_boundary, nets, ctx)?;
        }
        let n = live.len();
        let (imp, high): (Vec<usize>, Vec<usize>) = (0..n).partition(|&i| is_flat(&live[i].order));
        let mut actions = vec![0.0f32; n * a];
        if !high.is_empty() {
            let skills = nets.skills.as_ref().context("no skill weights")?;
            let mut states = Vec::with_capacity(high.len() * s);
            let mut zs = Vec::with_capacity(high.len() * ctx.dims.z);
            for &i in &high {
                states.extend_from_slice(live[i].env.observation());
                zs.extend_from_slice(&live[i].z);
            }
            let _span = tracing::info_span!("pi_l", episodes = high.len()).entered();
            let m = high.len();
            let decoded = to_vec(skills.decode(tensor(states, m, s, ctx.device), tensor(zs, m, ctx.dims.z, ctx.device)));
            for (row, &i) in high.iter().enumerate() {
                actions[i * a..(i + 1) * a].copy_from_slice(&decoded[row * a..(row + 1) * a]);
            }
        }
        if !imp.is_empty() {
            flat_actions(&mut live, &imp, nets, ctx, &mut actions)?;
        }
        let env_span = tracing::info_span!("env_step", episodes = n).entered();
        let mut finished = Vec::new();
        for (i, l) in live.iter_mut().enumerate() {
            let t = l.env.elapsed_steps();
            let act: Vec<f32> = (0..a).map(|k| actions[i * a + k].clamp(spec.act_low[k], spec.act_high[k])).collect();
            let row = l.writer.row(t);
            row[..s].copy_from_slice(l.env.observation());
            row[s..s + a].copy_from_slice(&act);
            let step = l.env.step(&act);
            let row = l.writer.row(t);
            row[s + a] = step.reward;
            row[s + a + 1] = if step.terminated { 1.0 } else { 0.0 };
            l.ret += step.reward;
            stats.env_steps += 1;
            if step.done() {
                let len = l.env.elapsed_steps();
                l.writer.final_state(len).copy_from_slice(l.env.observation());
                finished.push((i, len, step.terminated));
            }
        }
        drop(env_span);
        for (i, len, terminated) in finished.into_iter().rev() {
            let _span = tracing::info_span!("publish", steps = len).entered();
            let l = live.swap_remove(i);
            let header = TrajectoryHeader {
                actor: ctx.actor,
                run: ctx.run_hash,
                episode: l.order.episode,
                iteration: ctx.iteration,
                task: l.order.task,
                task_set: l.order.task_set as u32,
                policy: if is_flat(&l.order) { PolicyKind::Flat as u32 } else { PolicyKind::High as u32 },
                policy_version: if is_flat(&l.order) { nets.flat_version } else { nets.policy_version },
                skill_version: nets.skill_version,
                len: len as u32,
                terminated: terminated as u32,
                ret: l.ret,
                ..Default::default()
            };
            publisher.send(l.writer, header)?;
        }
    }
    stats.seconds = started.elapsed().as_secs_f64();
    Ok(stats)
}
