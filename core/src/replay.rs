//! `B_on^i`, SISL's prioritised online buffer: the highest-return low-level trajectories of one task, the same contents whatever order the trajectory stream arrives in.

use std::cmp::Ordering;
use std::path::Path;

use rand::RngExt;

use crate::frames::{FrameError, Reader, put_f32s, read_frames, write_frames};

/// The bit set in the ids of offline trajectories `B_on` starts from (`sisl.online_start =
/// "offline"`); the learner's episode ids never reach it.
pub const OFFLINE_ORIGIN: u64 = 1 << 63;

/// One low-level trajectory (of π_h or π_imp, or an offline one `B_on` started from) as `B_on` keeps it.
#[derive(Debug, Clone, PartialEq)]
pub struct OnlineTrajectory {
    /// The episode id the learner gave it: unique per run, the last tie-break of the ranking.
    pub episode: u64,
    /// Undiscounted return of the whole episode.
    pub ret: f64,
    /// Σ_t γ^t r_t of the episode (the paper's G(τ), §3.1): between equal returns the shorter
    /// success ranks first.
    pub discounted: f64,
    /// `[len, state_dim]`
    pub states: Vec<f32>,
    /// `[len, action_dim]`
    pub actions: Vec<f32>,
    /// `[len]`
    pub rewards: Vec<f32>,
    /// The state after the last kept step (`[state_dim]`; empty for offline trajectories, whose
    /// steps are never replayed as RL transitions).
    pub next_state: Vec<f32>,
    /// Whether the last kept step ended the episode by termination (not by the time limit).
    pub terminal: bool,
}

impl OnlineTrajectory {
    /// From per-step rows `[s, a, r, terminal, …]` (a trajectory message's rows) and the state after
    /// the last one, cut after the last rewarded step; `gamma` discounts [`Self::discounted`].
    pub fn from_rows<'a>(
        episode: u64,
        ret: f64,
        gamma: f64,
        dims: (usize, usize),
        rows: impl Iterator<Item = &'a [f32]>,
        final_state: &[f32],
    ) -> Self {
        let (state, action) = dims;
        let mut t = OnlineTrajectory {
            episode,
            ret,
            discounted: 0.0,
            states: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            next_state: final_state.to_vec(),
            terminal: false,
        };
        let mut terminal = Vec::new();
        for row in rows {
            t.states.extend_from_slice(&row[..state]);
            t.actions.extend_from_slice(&row[state..state + action]);
            t.rewards.push(row[state + action]);
            terminal.push(row.get(state + action + 1).is_some_and(|&d| d != 0.0));
        }
        t.discounted = t.rewards.iter().rev().fold(0.0, |acc, &r| r as f64 + gamma * acc);
        let t = t.clipped_after_last_reward(state, action);
        let last_terminal = !t.is_empty() && terminal[t.len() - 1];
        OnlineTrajectory { terminal: last_terminal, ..t }
    }

    /// An offline trajectory `B_on` starts from (`sisl.online_start = "offline"`): no observed
    /// rewards, return 0, never replayed as RL transitions.
    pub fn offline(episode: u64, states: Vec<f32>, actions: Vec<f32>, len: usize) -> Self {
        OnlineTrajectory {
            episode,
            ret: 0.0,
            discounted: 0.0,
            states,
            actions,
            rewards: vec![0.0; len],
            next_state: Vec::new(),
            terminal: false,
        }
    }

    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }

    /// The trajectory cut after its last rewarded step (the authors' release does this, so a skill
    /// window never trains on what happened after the task was done); unchanged when no step is
    /// rewarded. The cut's next state is the first state cut off.
    pub fn clipped_after_last_reward(mut self, state_dim: usize, action_dim: usize) -> Self {
        if let Some(last) = self.rewards.iter().rposition(|&r| r != 0.0) {
            let keep = last + 1;
            if keep < self.len() {
                self.next_state = self.states[keep * state_dim..(keep + 1) * state_dim].to_vec();
                self.terminal = false;
            }
            self.rewards.truncate(keep);
            self.states.truncate(keep * state_dim);
            self.actions.truncate(keep * action_dim);
        }
        self
    }

    /// An offline trajectory `B_on` started from: it has no observed rewards (its return is 0).
    pub fn is_offline(&self) -> bool {
        self.episode & OFFLINE_ORIGIN != 0
    }

    /// The priority order (`Less`: `self` ranks first): the higher return, then the higher
    /// discounted return (a shorter success), then offline trajectories (there first, so a failed
    /// online episode never displaces offline data), then among online ones the newer (larger) id
    /// — the authors' release: `B_on` fills with ever newer and shorter successes — and among
    /// offline ones the smaller id. A total order, so the buffer does not depend on arrival order.
    fn rank(&self, other: &Self) -> Ordering {
        let online = |t: &Self| !t.is_offline();
        let ids = if online(self) { other.episode.cmp(&self.episode) } else { self.episode.cmp(&other.episode) };
        other.ret.total_cmp(&self.ret).then(other.discounted.total_cmp(&self.discounted)).then(online(self).cmp(&online(other))).then(ids)
    }

    /// The ranking key alone (a cutoff).
    fn key(&self) -> Cutoff {
        Cutoff { ret: self.ret, discounted: self.discounted, episode: self.episode }
    }
}

/// (return, discounted return, episode) of the best-ranked trajectory that did not fit.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Cutoff {
    ret: f64,
    discounted: f64,
    episode: u64,
}

impl Cutoff {
    fn as_trajectory(self) -> OnlineTrajectory {
        OnlineTrajectory { ret: self.ret, discounted: self.discounted, ..OnlineTrajectory::offline(self.episode, vec![], vec![], 0) }
    }
}

/// The longest run of the best-ranked trajectories offered so far whose transitions fit in
/// `capacity`: a trajectory enters while it ranks above the best one that no longer fits (when
/// the buffer is full: when it beats the buffer's minimum), and the worst ones leave to make room.
/// Because the contents are a function of the set of trajectories offered, two processes fed the
/// same stream in different interleavings (the learner and the skill-trainer) hold the same buffer.
#[derive(Debug, Clone)]
pub struct OnlineBuffer {
    capacity: usize,
    state_dim: usize,
    action_dim: usize,
    /// Best first.
    kept: Vec<OnlineTrajectory>,
    transitions: usize,
    /// The best-ranked trajectory that did not fit, once one has not.
    cutoff: Option<Cutoff>,
}

/// Why a trajectory was not offered to the buffer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OnlineError {
    #[error("trajectory {episode}: {what}")]
    Shape { episode: u64, what: String },
    #[error("trajectory {episode} has {len} transitions, more than the buffer's capacity of {capacity}")]
    TooLong { episode: u64, len: usize, capacity: usize },
}

impl OnlineBuffer {
    pub fn new(capacity: usize, state_dim: usize, action_dim: usize) -> Self {
        OnlineBuffer { capacity, state_dim, action_dim, kept: Vec::new(), transitions: 0, cutoff: None }
    }

    /// Offers a trajectory; `Ok(true)` when it entered.
    pub fn offer(&mut self, t: OnlineTrajectory) -> Result<bool, OnlineError> {
        let len = t.len();
        let next_ok = t.next_state.is_empty() || t.next_state.len() == self.state_dim;
        if t.states.len() != len * self.state_dim || t.actions.len() != len * self.action_dim || len == 0 || !next_ok {
            let what = format!(
                "{} rewards, {} state values, {} action values and {} next-state values do not make rows of {} + {}",
                len,
                t.states.len(),
                t.actions.len(),
                t.next_state.len(),
                self.state_dim,
                self.action_dim
            );
            return Err(OnlineError::Shape { episode: t.episode, what });
        }
        if len > self.capacity {
            return Err(OnlineError::TooLong { episode: t.episode, len, capacity: self.capacity });
        }
        if let Some(cut) = self.cutoff
            && t.rank(&cut.as_trajectory()) != Ordering::Less
        {
            return Ok(false);
        }
        let at = self.kept.partition_point(|k| k.rank(&t) == Ordering::Less);
        let episode = t.episode;
        self.transitions += len;
        self.kept.insert(at, t);
        while self.transitions > self.capacity {
            let worst = self.kept.pop().expect("over capacity means non-empty");
            self.transitions -= worst.len();
            self.cutoff = Some(worst.key());
        }
        Ok(self.kept.iter().any(|k| k.episode == episode))
    }

    /// Appends `n` transitions drawn uniformly (with replacement) over all kept transitions:
    /// states to `states`, actions to `actions`, rewards to `rewards`. Nothing when empty.
    pub fn sample_into(&self, n: usize, rng: &mut impl rand::Rng, states: &mut Vec<f32>, actions: &mut Vec<f32>, rewards: &mut Vec<f32>) {
        self.sample_where(|_| true, self.transitions, n, rng, [states, actions, rewards]);
    }

    /// Like [`Self::sample_into`] over the transitions with observed rewards only (the online
    /// trajectories, not the offline ones the buffer started from): what R̂ trains on.
    pub fn sample_rewarded_into(
        &self,
        n: usize,
        rng: &mut impl rand::Rng,
        states: &mut Vec<f32>,
        actions: &mut Vec<f32>,
        rewards: &mut Vec<f32>,
    ) {
        let rewarded = self.rewarded_transitions();
        self.sample_where(|t| !t.is_offline(), rewarded, n, rng, [states, actions, rewards]);
    }

    /// Appends `n` RL rows `[s, a, r, done, s']` (the layout of `B_imp`) drawn uniformly over the
    /// transitions of the online trajectories held (Eq. B.3 trains π_imp on `B_imp ∪ B_on`); the
    /// offline ones `B_on` started from have no rewards and no next states and are left out.
    /// Nothing when none is held.
    pub fn sample_rows_into(&self, n: usize, rng: &mut impl rand::Rng, rows: &mut Vec<f32>) {
        let replayable = |t: &OnlineTrajectory| self.replayable(t);
        let total = self.replayable_transitions();
        if total == 0 || n == 0 {
            return;
        }
        let (sd, ad) = (self.state_dim, self.action_dim);
        for _ in 0..n {
            let (t, k) = self.locate(replayable, rng.random_range(0..total));
            let last = k + 1 == t.len();
            rows.extend_from_slice(&t.states[k * sd..(k + 1) * sd]);
            rows.extend_from_slice(&t.actions[k * ad..(k + 1) * ad]);
            rows.push(t.rewards[k]);
            rows.push(if last && t.terminal { 1.0 } else { 0.0 });
            rows.extend_from_slice(if last { &t.next_state } else { &t.states[(k + 1) * sd..(k + 2) * sd] });
        }
    }

    /// Whether `t`'s steps can be replayed as RL transitions: an online trajectory with its next state.
    fn replayable(&self, t: &OnlineTrajectory) -> bool {
        !t.is_offline() && t.next_state.len() == self.state_dim
    }

    /// Transitions [`Self::sample_rows_into`] draws from.
    pub fn replayable_transitions(&self) -> usize {
        self.kept.iter().filter(|t| self.replayable(t)).map(OnlineTrajectory::len).sum()
    }

    /// The trajectory passing `keep` that holds the `k`-th of their transitions, and the step in it.
    fn locate(&self, keep: impl Fn(&OnlineTrajectory) -> bool, mut k: usize) -> (&OnlineTrajectory, usize) {
        for t in self.kept.iter().filter(|t| keep(t)) {
            if k < t.len() {
                return (t, k);
            }
            k -= t.len();
        }
        unreachable!("k < the transitions kept")
    }

    /// `n` transitions uniform over the kept trajectories that pass `keep` (`total` transitions).
    fn sample_where(
        &self,
        keep: impl Fn(&OnlineTrajectory) -> bool,
        total: usize,
        n: usize,
        rng: &mut impl rand::Rng,
        out: [&mut Vec<f32>; 3],
    ) {
        if total == 0 {
            return;
        }
        let (sd, ad) = (self.state_dim, self.action_dim);
        let [states, actions, rewards] = out;
        for _ in 0..n {
            let (t, k) = self.locate(&keep, rng.random_range(0..total));
            states.extend_from_slice(&t.states[k * sd..(k + 1) * sd]);
            actions.extend_from_slice(&t.actions[k * ad..(k + 1) * ad]);
            rewards.push(t.rewards[k]);
        }
    }

    /// Transitions of the online trajectories held (those with observed rewards).
    pub fn rewarded_transitions(&self) -> usize {
        self.kept.iter().filter(|t| !t.is_offline()).map(OnlineTrajectory::len).sum()
    }

    /// The kept trajectories, best first.
    pub fn trajectories(&self) -> &[OnlineTrajectory] {
        &self.kept
    }

    /// The episode ids held, best first (what two copies of one buffer compare).
    pub fn episode_ids(&self) -> Vec<u64> {
        self.kept.iter().map(|t| t.episode).collect()
    }

    /// Transitions held.
    pub fn transitions(&self) -> usize {
        self.transitions
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The lowest kept return (the bar a trajectory must beat once the buffer is full).
    pub fn min_return(&self) -> Option<f64> {
        self.kept.last().map(|t| t.ret)
    }

    /// Mean return of the kept online trajectories (SISL's Ḡ_on for this task); the offline ones
    /// `B_on` started from have no observed return and are left out. None without online ones.
    pub fn mean_return(&self) -> Option<f64> {
        let online: Vec<f64> = self.kept.iter().filter(|t| !t.is_offline()).map(|t| t.ret).collect();
        (!online.is_empty()).then(|| online.iter().sum::<f64>() / online.len() as f64)
    }

    /// Mean length of the kept online trajectories (after the cut at the last reward); None without any.
    pub fn mean_online_length(&self) -> Option<f64> {
        let online: Vec<f64> = self.kept.iter().filter(|t| !t.is_offline()).map(|t| t.len() as f64).collect();
        (!online.is_empty()).then(|| online.iter().sum::<f64>() / online.len() as f64)
    }

    /// The buffer as bytes (a checkpoint's copy): sizes, the cutoff, then the kept trajectories best first.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        for n in [self.capacity, self.state_dim, self.action_dim] {
            out.extend((n as u64).to_le_bytes());
        }
        let cut = self.cutoff.unwrap_or(Cutoff { ret: f64::NAN, discounted: f64::NAN, episode: u64::MAX });
        out.extend(u64::from(self.cutoff.is_some()).to_le_bytes());
        out.extend(cut.ret.to_le_bytes());
        out.extend(cut.discounted.to_le_bytes());
        out.extend(cut.episode.to_le_bytes());
        out.extend((self.kept.len() as u64).to_le_bytes());
        for t in &self.kept {
            out.extend(t.episode.to_le_bytes());
            out.extend(t.ret.to_le_bytes());
            out.extend(t.discounted.to_le_bytes());
            out.extend((t.len() as u64).to_le_bytes());
            out.extend(u64::from(t.terminal).to_le_bytes());
            out.extend((t.next_state.len() as u64).to_le_bytes());
            for v in [&t.states, &t.actions, &t.rewards, &t.next_state] {
                put_f32s(&mut out, v);
            }
        }
        out
    }

    /// The buffer of [`Self::to_bytes`]; its sizes must be `capacity`, `state_dim`, `action_dim`.
    pub fn from_bytes(capacity: usize, state_dim: usize, action_dim: usize, bytes: &[u8]) -> Result<Self, FrameError> {
        let mut r = Reader::new(bytes);
        let sizes = [r.u64()? as usize, r.u64()? as usize, r.u64()? as usize];
        if sizes != [capacity, state_dim, action_dim] {
            return Err(FrameError(format!(
                "B_on of capacity {} with state/action sizes {}/{}, this run has {capacity} and {state_dim}/{action_dim}",
                sizes[0], sizes[1], sizes[2]
            )));
        }
        let has_cutoff = r.u64()? == 1;
        let cut = Cutoff { ret: r.f64()?, discounted: r.f64()?, episode: r.u64()? };
        let mut b = OnlineBuffer::new(capacity, state_dim, action_dim);
        b.cutoff = has_cutoff.then_some(cut);
        for _ in 0..r.u64()? {
            let (episode, ret, discounted, len) = (r.u64()?, r.f64()?, r.f64()?, r.u64()? as usize);
            let (terminal, next) = (r.u64()? == 1, r.u64()? as usize);
            let t = OnlineTrajectory {
                episode,
                ret,
                discounted,
                states: r.f32s(len.saturating_mul(state_dim))?,
                actions: r.f32s(len.saturating_mul(action_dim))?,
                rewards: r.f32s(len)?,
                next_state: r.f32s(next)?,
                terminal,
            };
            let bad_next = !(next == 0 || next == state_dim);
            if b.kept.last().is_some_and(|last| last.rank(&t) != Ordering::Less) || len == 0 || bad_next {
                return Err(FrameError(format!("trajectory {episode} is empty or out of order")));
            }
            b.transitions += len;
            b.kept.push(t);
        }
        if b.transitions > capacity || !r.is_empty() {
            return Err(FrameError(format!("{} transitions for a capacity of {capacity}, or trailing bytes", b.transitions)));
        }
        Ok(b)
    }
}

/// Version 2: each trajectory's discounted return, next state and terminal flag (version 1 files,
/// of runs before the ranking by discounted return, are refused: the ranking they hold differs).
const ONLINE_MAGIC: &[u8; 8] = b"SISLBON2";

/// Writes one `B_on^i` per task to `path` (replaced atomically).
pub fn save_online_buffers(path: &Path, buffers: &[OnlineBuffer]) -> std::io::Result<()> {
    write_frames(path, ONLINE_MAGIC, &buffers.iter().map(OnlineBuffer::to_bytes).collect::<Vec<_>>())
}

/// Reads the `tasks` buffers of [`save_online_buffers`]; any mismatch is an error naming the file.
pub fn load_online_buffers(
    path: &Path,
    tasks: usize,
    capacity: usize,
    state_dim: usize,
    action_dim: usize,
) -> Result<Vec<OnlineBuffer>, FrameError> {
    let frames = read_frames(path, ONLINE_MAGIC, "sisl B_on (version 2)", tasks)?;
    frames
        .iter()
        .enumerate()
        .map(|(i, f)| {
            OnlineBuffer::from_bytes(capacity, state_dim, action_dim, f)
                .map_err(|e| FrameError(format!("{}: task {i}: {e}", path.display())))
        })
        .collect()
}

#[cfg(test)]
#[path = "replay_tests.rs"]
mod tests;
