//! `B_on^i` started from the offline data (`sisl.online_start = "offline"`, the paper): per task a seeded shuffle of the offline episodes, return 0, up to the buffer's capacity.

use rand::RngExt;

use super::format::OfflineDataset;
use sisl_core::replay::{OFFLINE_ORIGIN, OnlineBuffer, OnlineTrajectory};
use sisl_core::rng::seeded;

/// The random stream of task i's pick is this plus i.
const STREAM: u64 = 0x0ff1_0000;

/// One `B_on^i` per task, each holding a seeded random choice of `ds`'s episodes: as many whole
/// episodes as fit in `capacity` transitions, each with return 0 (offline data has no rewards) and
/// the id `OFFLINE_ORIGIN | rank << 32 | episode index`. The learner and the skill-trainer call this
/// with the same dataset and seed and so start from the same buffers. An online trajectory
/// displaces offline ones only with a return above 0 (offline ones win ties: they were there first).
pub fn offline_start(ds: &OfflineDataset, tasks: usize, capacity: usize, seed: u64) -> Vec<OnlineBuffer> {
    let episodes = ds.episodes();
    (0..tasks)
        .map(|task| {
            let mut rng = seeded(seed, STREAM + task as u64);
            let mut order: Vec<usize> = (0..episodes.len()).collect();
            for i in (1..order.len()).rev() {
                order.swap(i, rng.random_range(0..=i));
            }
            let mut b = OnlineBuffer::new(capacity, ds.obs_dim, ds.act_dim);
            let fitting = order.into_iter().filter(|&e| !episodes[e].is_empty() && episodes[e].len() <= capacity);
            for (rank, e) in fitting.enumerate() {
                let rows = episodes[e].clone();
                let t = OnlineTrajectory::offline(
                    OFFLINE_ORIGIN | (rank as u64) << 32 | e as u64,
                    ds.observations[rows.start * ds.obs_dim..rows.end * ds.obs_dim].to_vec(),
                    ds.actions[rows.start * ds.act_dim..rows.end * ds.act_dim].to_vec(),
                    rows.len(),
                );
                // Offered in rank order, each newcomer is the worst: the first that does not fit
                // leaves at once and becomes the cutoff, so later ones could not enter either.
                if !b.offer(t).expect("whole episodes of matching width that fit") {
                    break;
                }
            }
            b
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` episodes of lengths 3, 4, 5, 3, 4, 5, …; observation k's value is its row.
    fn dataset(n: usize) -> OfflineDataset {
        let lens: Vec<usize> = (0..n).map(|i| 3 + i % 3).collect();
        let rows: usize = lens.iter().sum();
        let mut ends = vec![false; rows];
        let mut at = 0;
        for l in &lens {
            at += l;
            ends[at - 1] = true;
        }
        OfflineDataset {
            states: None,
            obs_dim: 2,
            act_dim: 1,
            observations: (0..rows * 2).map(|k| (k / 2) as f32).collect(),
            actions: vec![0.1; rows],
            next_observations: vec![0.0; rows * 2],
            terminals: ends,
            timeouts: vec![false; rows],
            metadata: serde_json::Value::Null,
        }
    }

    #[test]
    fn each_task_starts_with_its_own_seeded_pick_of_whole_episodes_that_fit() {
        let ds = dataset(30);
        let a = offline_start(&ds, 3, 20, 7);
        assert_eq!(
            a.iter().map(OnlineBuffer::episode_ids).collect::<Vec<_>>(),
            offline_start(&ds, 3, 20, 7).iter().map(OnlineBuffer::episode_ids).collect::<Vec<_>>()
        );
        assert_ne!(a[0].episode_ids(), a[1].episode_ids());
        assert_ne!(a[0].episode_ids(), offline_start(&ds, 1, 20, 8)[0].episode_ids());
        let eps = ds.episodes();
        for b in &a {
            assert!(b.transitions() <= 20 && b.transitions() > 20 - 5, "{}", b.transitions());
            assert_eq!(b.rewarded_transitions(), 0);
            assert_eq!(b.mean_return(), None, "offline placeholders are no online return (Ḡ_on)");
            for t in b.trajectories() {
                assert!(t.is_offline());
                // The id names the episode; its rows are that episode's.
                let rows = eps[(t.episode & 0xffff_ffff) as usize].clone();
                assert_eq!(t.states, ds.observations[rows.start * 2..rows.end * 2]);
                assert_eq!(t.len(), rows.len());
            }
        }
    }

    #[test]
    fn only_a_rewarded_online_trajectory_displaces_offline_ones_and_r_hat_sees_only_it() {
        let ds = dataset(30);
        let mut b = offline_start(&ds, 1, 20, 7).remove(0);
        let before = b.episode_ids();
        let online = |episode, ret: f64| OnlineTrajectory {
            ret,
            discounted: ret,
            rewards: vec![0.0, 0.0, 0.0, ret as f32],
            next_state: vec![9.0; 2],
            ..OnlineTrajectory::offline(episode, vec![9.0; 8], vec![0.5; 4], 4)
        };
        // A failed episode (return 0) ties with the offline ones, which were there first.
        assert!(!b.offer(online(1, 0.0)).unwrap());
        assert_eq!(b.episode_ids(), before);
        assert!(b.offer(online(2, 1.0)).unwrap());
        assert_eq!(b.episode_ids()[0], 2);
        assert!(b.transitions() <= 20);
        assert_eq!(b.rewarded_transitions(), 4);
        let mut rng = seeded(0, 0);
        let (mut s, mut a, mut r) = (Vec::new(), Vec::new(), Vec::new());
        b.sample_rewarded_into(50, &mut rng, &mut s, &mut a, &mut r);
        assert!(s.iter().all(|&v| v == 9.0) && r.len() == 50, "only the online trajectory's rows");
        let (mut s, mut a, mut r) = (Vec::new(), Vec::new(), Vec::new());
        b.sample_into(200, &mut rng, &mut s, &mut a, &mut r);
        assert!(s.iter().any(|&v| v != 9.0), "B_on's other uses see the offline rows too");
    }
}
