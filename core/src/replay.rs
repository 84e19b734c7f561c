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
    /// The episode id the learner gave it: unique per run, the tie-break between equal returns.
    pub episode: u64,
    /// Undiscounted return of the whole episode.
    pub ret: f64,
    /// `[len, state_dim]`
    pub states: Vec<f32>,
    /// `[len, action_dim]`
    pub actions: Vec<f32>,
    /// `[len]`
    pub rewards: Vec<f32>,
}

impl OnlineTrajectory {
    /// From per-step rows that begin `[s, a, r, …]` (a trajectory message's rows), cut after the
    /// last rewarded step.
    pub fn from_rows<'a>(episode: u64, ret: f64, state: usize, action: usize, rows: impl Iterator<Item = &'a [f32]>) -> Self {
        let mut t = OnlineTrajectory { episode, ret, states: Vec::new(), actions: Vec::new(), rewards: Vec::new() };
        for row in rows {
            t.states.extend_from_slice(&row[..state]);
            t.actions.extend_from_slice(&row[state..state + action]);
            t.rewards.push(row[state + action]);
        }
        t.clipped_after_last_reward(state, action)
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
    /// rewarded.
    pub fn clipped_after_last_reward(mut self, state_dim: usize, action_dim: usize) -> Self {
        if let Some(last) = self.rewards.iter().rposition(|&r| r != 0.0) {
            let keep = last + 1;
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

    /// The priority order: higher return first, then offline trajectories (there first), then the
    /// older (smaller) episode id. So an online episode displaces offline ones only by a higher return.
    fn rank(&self, other: &Self) -> Ordering {
        let online = |t: &Self| !t.is_offline();
        other.ret.total_cmp(&self.ret).then(online(self).cmp(&online(other))).then(self.episode.cmp(&other.episode))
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
    /// (return, episode) of the best-ranked trajectory that did not fit, once one has not.
    cutoff: Option<(f64, u64)>,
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
        if t.states.len() != len * self.state_dim || t.actions.len() != len * self.action_dim || len == 0 {
            let what = format!(
                "{} rewards, {} state values and {} action values do not make rows of {} + {}",
                len,
                t.states.len(),
                t.actions.len(),
                self.state_dim,
                self.action_dim
            );
            return Err(OnlineError::Shape { episode: t.episode, what });
        }
        if len > self.capacity {
            return Err(OnlineError::TooLong { episode: t.episode, len, capacity: self.capacity });
        }
        if let Some((ret, episode)) = self.cutoff {
            let cut = OnlineTrajectory { episode, ret, states: vec![], actions: vec![], rewards: vec![] };
            if t.rank(&cut) != Ordering::Less {
                return Ok(false);
            }
        }
        let at = self.kept.partition_point(|k| k.rank(&t) == Ordering::Less);
        let episode = t.episode;
        self.transitions += len;
        self.kept.insert(at, t);
        while self.transitions > self.capacity {
            let worst = self.kept.pop().expect("over capacity means non-empty");
            self.transitions -= worst.len();
            self.cutoff = Some((worst.ret, worst.episode));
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
            let mut k = rng.random_range(0..total);
            let t = self.kept.iter().filter(|t| keep(t)).find(|t| {
                let inside = k < t.len();
                if !inside {
                    k -= t.len();
                }
                inside
            });
            let t = t.expect("k < the transitions kept");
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

    /// Mean return of the kept trajectories (SISL's Ḡ_on for this task).
    pub fn mean_return(&self) -> Option<f64> {
        (!self.kept.is_empty()).then(|| self.kept.iter().map(|t| t.ret).sum::<f64>() / self.kept.len() as f64)
    }

    /// The buffer as bytes (a checkpoint's copy): sizes, the cutoff, then the kept trajectories best first.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        for n in [self.capacity, self.state_dim, self.action_dim] {
            out.extend((n as u64).to_le_bytes());
        }
        let (cut_ret, cut_episode) = self.cutoff.unwrap_or((f64::NAN, u64::MAX));
        out.extend(u64::from(self.cutoff.is_some()).to_le_bytes());
        out.extend(cut_ret.to_le_bytes());
        out.extend(cut_episode.to_le_bytes());
        out.extend((self.kept.len() as u64).to_le_bytes());
        for t in &self.kept {
            out.extend(t.episode.to_le_bytes());
            out.extend(t.ret.to_le_bytes());
            out.extend((t.len() as u64).to_le_bytes());
            for v in [&t.states, &t.actions, &t.rewards] {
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
        let (has_cutoff, cut_ret, cut_episode) = (r.u64()? == 1, r.f64()?, r.u64()?);
        let mut b = OnlineBuffer::new(capacity, state_dim, action_dim);
        b.cutoff = has_cutoff.then_some((cut_ret, cut_episode));
        for _ in 0..r.u64()? {
            let (episode, ret, len) = (r.u64()?, r.f64()?, r.u64()? as usize);
            let t = OnlineTrajectory {
                episode,
                ret,
                states: r.f32s(len.saturating_mul(state_dim))?,
                actions: r.f32s(len.saturating_mul(action_dim))?,
                rewards: r.f32s(len)?,
            };
            if b.kept.last().is_some_and(|last| last.rank(&t) != Ordering::Less) || len == 0 {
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

const ONLINE_MAGIC: &[u8; 8] = b"SISLBON1";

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
    let frames = read_frames(path, ONLINE_MAGIC, "sisl B_on", tasks)?;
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
mod tests {
    use super::*;

    fn traj(episode: u64, ret: f64, len: usize) -> OnlineTrajectory {
        OnlineTrajectory { episode, ret, states: vec![episode as f32; len * 2], actions: vec![0.5; len], rewards: vec![0.0; len] }
    }

    fn episodes(b: &OnlineBuffer) -> Vec<u64> {
        b.trajectories().iter().map(|t| t.episode).collect()
    }

    #[test]
    fn keeps_the_best_returns_within_capacity() {
        let mut b = OnlineBuffer::new(10, 2, 1);
        assert!(b.offer(traj(1, 0.0, 4)).unwrap());
        assert!(b.offer(traj(2, 1.0, 4)).unwrap());
        assert_eq!(b.min_return(), Some(0.0));
        // 12 > 10: the lowest return (episode 1) leaves.
        assert!(b.offer(traj(3, 0.5, 4)).unwrap());
        assert_eq!(episodes(&b), vec![2, 3]);
        assert_eq!(b.transitions(), 8);
        // Does not beat the minimum of a full buffer: refused, even though it would fit.
        assert!(!b.offer(traj(4, 0.0, 2)).unwrap());
        assert_eq!(episodes(&b), vec![2, 3]);
        // Equal return: the older episode 3 ranks first, so the newcomer is the one that leaves.
        assert!(!b.offer(traj(5, 0.5, 4)).unwrap());
        assert_eq!(episodes(&b), vec![2, 3]);
        assert_eq!(b.mean_return(), Some(0.75));
    }

    #[test]
    fn equal_returns_are_broken_by_episode_id() {
        let mut b = OnlineBuffer::new(8, 2, 1);
        b.offer(traj(7, 1.0, 4)).unwrap();
        b.offer(traj(3, 1.0, 4)).unwrap();
        b.offer(traj(5, 1.0, 4)).unwrap();
        assert_eq!(episodes(&b), vec![3, 5]);
    }

    #[test]
    fn contents_do_not_depend_on_arrival_order() {
        // Lengths vary, so a greedy "evict the minimum" buffer would depend on the order.
        let stream: Vec<OnlineTrajectory> =
            (0..40u64).map(|i| traj(i, ((i * 37) % 11) as f64 / 10.0, 1 + ((i * 13) % 7) as usize)).collect();
        let mut reference = OnlineBuffer::new(25, 2, 1);
        for t in &stream {
            reference.offer(t.clone()).unwrap();
        }
        let mut seed = 12345u64;
        for _ in 0..50 {
            let mut order = stream.clone();
            for i in (1..order.len()).rev() {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                order.swap(i, (seed >> 33) as usize % (i + 1));
            }
            let mut b = OnlineBuffer::new(25, 2, 1);
            for t in order {
                b.offer(t).unwrap();
            }
            assert_eq!(episodes(&b), episodes(&reference));
        }
        let kept = reference.trajectories();
        assert!(kept.windows(2).all(|w| w[0].ret >= w[1].ret));
        assert!(reference.transitions() <= 25);
    }

    #[test]
    fn samples_cover_every_kept_transition_in_proportion() {
        let mut b = OnlineBuffer::new(10, 2, 1);
        b.offer(traj(1, 1.0, 2)).unwrap();
        b.offer(traj(2, 0.5, 6)).unwrap();
        let mut rng = crate::rng::seeded(1, 0);
        let (mut s, mut a, mut r) = (Vec::new(), Vec::new(), Vec::new());
        b.sample_into(8000, &mut rng, &mut s, &mut a, &mut r);
        assert_eq!((s.len(), a.len(), r.len()), (16000, 8000, 8000));
        // States carry the episode id: episode 1 holds 2 of the 8 transitions.
        let from_1 = s.chunks(2).filter(|x| x[0] == 1.0).count() as f64 / 8000.0;
        assert!((from_1 - 0.25).abs() < 0.03, "{from_1}");
    }

    #[test]
    fn clips_after_the_last_reward() {
        let mut t = traj(1, 2.0, 5);
        t.rewards = vec![0.0, 1.0, 0.0, 1.0, 0.0];
        let c = t.clone().clipped_after_last_reward(2, 1);
        assert_eq!((c.len(), c.states.len(), c.actions.len()), (4, 8, 4));
        let unrewarded = traj(2, 0.0, 5).clipped_after_last_reward(2, 1);
        assert_eq!(unrewarded.len(), 5);
    }

    #[test]
    fn a_saved_buffer_comes_back_whole_and_keeps_its_cutoff() {
        let mut b = OnlineBuffer::new(10, 2, 1);
        for (e, ret, len) in [(1, 0.0, 4), (2, 1.0, 4), (3, 0.5, 4)] {
            b.offer(traj(e, ret, len)).unwrap();
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("online.bin");
        save_online_buffers(&path, &[b.clone(), OnlineBuffer::new(10, 2, 1)]).unwrap();
        let mut back = load_online_buffers(&path, 2, 10, 2, 1).unwrap();
        assert_eq!(back[0].trajectories(), b.trajectories());
        assert_eq!((back[0].transitions(), back[1].transitions()), (8, 0));
        // The cutoff came back too: what the original refuses, the copy refuses.
        assert_eq!(back[0].offer(traj(4, 0.0, 2)).unwrap(), b.clone().offer(traj(4, 0.0, 2)).unwrap());
        assert!(load_online_buffers(&path, 2, 12, 2, 1).unwrap_err().0.contains("task 0: B_on of capacity 10"));
        let bytes = b.to_bytes();
        assert_eq!(OnlineBuffer::from_bytes(10, 2, 1, &bytes[..bytes.len() - 3]).unwrap_err().0, "truncated");
    }

    #[test]
    fn refuses_bad_shapes_and_overlong_trajectories() {
        let mut b = OnlineBuffer::new(4, 2, 1);
        let mut bad = traj(1, 0.0, 3);
        bad.states.pop();
        assert!(matches!(b.offer(bad), Err(OnlineError::Shape { episode: 1, .. })));
        let err = b.offer(traj(2, 0.0, 5)).unwrap_err();
        assert_eq!(err.to_string(), "trajectory 2 has 5 transitions, more than the buffer's capacity of 4");
        assert_eq!(b.transitions(), 0);
    }
}
