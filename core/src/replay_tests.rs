//! Tests of `B_on`: the ranking (a shorter success displaces a longer one), order independence, sampling of windows' transitions and of RL rows, the cut after the last reward, the file round trip and bad shapes.

use super::*;

/// An online trajectory of `len` steps with return `ret`; states carry the episode id.
fn traj(episode: u64, ret: f64, len: usize) -> OnlineTrajectory {
    OnlineTrajectory {
        episode,
        ret,
        discounted: ret,
        states: vec![episode as f32; len * 2],
        actions: vec![0.5; len],
        rewards: vec![0.0; len],
        next_state: vec![episode as f32; 2],
        terminal: false,
    }
}

/// A success of `len` steps: reward 1 at its last, terminal; discounted by 0.99 as `from_rows` does.
fn success(episode: u64, len: usize) -> OnlineTrajectory {
    let rows = (0..len).map(|t| vec![episode as f32, t as f32, 0.5, if t + 1 == len { 1.0 } else { 0.0 }]).map(|mut r| {
        r.push(r[3]);
        r
    });
    let rows: Vec<Vec<f32>> = rows.collect();
    OnlineTrajectory::from_rows(episode, 1.0, 0.99, (2, 1), rows.iter().map(Vec::as_slice), &[9.0, 9.0])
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
    // Below the kept returns but newer than the episode that left with its return: it fits.
    assert!(b.offer(traj(4, 0.0, 2)).unwrap());
    assert_eq!(episodes(&b), vec![2, 3, 4]);
    // Does not beat the minimum of a full buffer: refused, even though it would fit.
    assert!(!b.offer(traj(0, 0.0, 1)).unwrap());
    // Equal returns: the newer episode 5 ranks first; the older 3 and everything below leave.
    assert!(b.offer(traj(5, 0.5, 4)).unwrap());
    assert_eq!(episodes(&b), vec![2, 5]);
    assert_eq!(b.mean_return(), Some(0.75));
}

#[test]
fn a_shorter_success_displaces_a_longer_one() {
    // Maze2D's returns are binary: only the discounted return tells the successes apart.
    let mut b = OnlineBuffer::new(60, 2, 1);
    assert!(b.offer(success(1, 60)).unwrap());
    assert!((b.trajectories()[0].discounted - 0.99f64.powi(59)).abs() < 1e-9);
    assert!(b.trajectories()[0].terminal);
    // Shorter successes rank first; the 60-step one no longer fits and leaves.
    assert!(b.offer(success(2, 30)).unwrap());
    assert!(b.offer(success(3, 20)).unwrap());
    assert_eq!(episodes(&b), vec![3, 2]);
    // A success longer than every kept one does not enter.
    assert!(!b.offer(success(4, 40)).unwrap());
    // An equally long one is newer and enters; the older of the two equals leaves.
    assert!(b.offer(success(5, 30)).unwrap());
    assert_eq!(episodes(&b), vec![3, 5]);
    assert_eq!(b.mean_online_length(), Some(25.0));
}

#[test]
fn failed_online_episodes_never_displace_the_offline_start() {
    let offline = |id: u64| OnlineTrajectory::offline(OFFLINE_ORIGIN | id, vec![0.0; 8], vec![0.0; 4], 4);
    let mut b = OnlineBuffer::new(8, 2, 1);
    assert!(b.offer(offline(1)).unwrap() && b.offer(offline(2)).unwrap());
    assert!(!b.offer(traj(10, 0.0, 4)).unwrap());
    assert_eq!(b.mean_return(), None, "offline placeholders are no online return");
    assert!(b.offer(traj(11, 1.0, 4)).unwrap());
    assert_eq!(episodes(&b), vec![11, OFFLINE_ORIGIN | 1]);
    assert_eq!(b.mean_return(), Some(1.0));
}

#[test]
fn contents_do_not_depend_on_arrival_order() {
    // Lengths vary, returns and discounted returns tie often, some offline: a greedy "evict the
    // minimum" buffer would depend on the order.
    let stream: Vec<OnlineTrajectory> = (0..60u64)
        .map(|i| {
            let mut t = traj(i, ((i * 37) % 3) as f64 / 2.0, 1 + ((i * 13) % 7) as usize);
            t.discounted = t.ret * (((i * 7) % 2) as f64 + 1.0) / 2.0;
            if i % 5 == 0 {
                t = OnlineTrajectory::offline(OFFLINE_ORIGIN | i, t.states, t.actions, t.rewards.len());
            }
            t
        })
        .collect();
    let mut reference = OnlineBuffer::new(25, 2, 1);
    for t in &stream {
        reference.offer(t.clone()).unwrap();
    }
    let mut seed = 12345u64;
    for _ in 0..100 {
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
    assert!(kept.windows(2).all(|w| (w[0].ret, w[0].discounted) >= (w[1].ret, w[1].discounted)));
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
fn rl_rows_replay_online_steps_with_their_next_states_and_the_terminal() {
    let mut b = OnlineBuffer::new(20, 2, 1);
    b.offer(OnlineTrajectory::offline(OFFLINE_ORIGIN | 1, vec![7.0; 10], vec![0.0; 5], 5)).unwrap();
    b.offer(success(3, 4)).unwrap();
    let mut rng = crate::rng::seeded(2, 0);
    let mut rows = Vec::new();
    b.sample_rows_into(400, &mut rng, &mut rows);
    // [s(2), a(1), r, done, s'(2)]: only episode 3's steps, s' the next step's state, the last
    // step rewarded, terminal and followed by the final state.
    assert_eq!(rows.len(), 400 * 7);
    for row in rows.chunks(7) {
        assert_eq!(row[0], 3.0, "offline steps are not replayed");
        let t = row[1] as usize;
        if t == 3 {
            assert_eq!((row[3], row[4], &row[5..]), (1.0, 1.0, &[9.0, 9.0][..]));
        } else {
            assert_eq!((row[3], row[4], row[5], row[6]), (0.0, 0.0, 3.0, (t + 1) as f32));
        }
    }
    let mut none = Vec::new();
    OnlineBuffer::new(5, 2, 1).sample_rows_into(3, &mut rng, &mut none);
    assert!(none.is_empty());
}

#[test]
fn clips_after_the_last_reward() {
    let mut t = traj(1, 2.0, 5);
    t.states = (0..10).map(|k| k as f32).collect();
    t.rewards = vec![0.0, 1.0, 0.0, 1.0, 0.0];
    let c = t.clone().clipped_after_last_reward(2, 1);
    assert_eq!((c.len(), c.states.len(), c.actions.len()), (4, 8, 4));
    // The cut's next state is the first state cut off.
    assert_eq!(c.next_state, vec![8.0, 9.0]);
    let unrewarded = traj(2, 0.0, 5).clipped_after_last_reward(2, 1);
    assert_eq!(unrewarded.len(), 5);
    // from_rows discounts the whole episode before the cut, which drops only zero rewards.
    let rows = [[0.0, 0.0, 0.5, 0.0, 0.0], [1.0, 1.0, 0.5, 1.0, 0.0], [2.0, 2.0, 0.5, 0.0, 0.0]];
    let t = OnlineTrajectory::from_rows(4, 1.0, 0.5, (2, 1), rows.iter().map(|r| &r[..]), &[3.0, 3.0]);
    assert_eq!((t.len(), t.discounted, t.next_state.clone(), t.terminal), (2, 0.5, vec![2.0, 2.0], false));
}

#[test]
fn a_saved_buffer_comes_back_whole_and_keeps_its_cutoff() {
    let mut b = OnlineBuffer::new(10, 2, 1);
    for t in [traj(1, 0.0, 4), success(2, 4), traj(3, 0.5, 4)] {
        b.offer(t).unwrap();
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
    // A file of the first format (before the discounted ranking) is named as such.
    let mut old = std::fs::read(&path).unwrap();
    old[..8].copy_from_slice(b"SISLBON1");
    std::fs::write(&path, old).unwrap();
    assert!(load_online_buffers(&path, 2, 10, 2, 1).unwrap_err().0.contains("not a sisl B_on (version 2) file"));
}

#[test]
fn refuses_bad_shapes_and_overlong_trajectories() {
    let mut b = OnlineBuffer::new(4, 2, 1);
    let mut bad = traj(1, 0.0, 3);
    bad.states.pop();
    assert!(matches!(b.offer(bad), Err(OnlineError::Shape { episode: 1, .. })));
    let mut bad = traj(3, 0.0, 2);
    bad.next_state.push(1.0);
    assert!(matches!(b.offer(bad), Err(OnlineError::Shape { episode: 3, .. })));
    let err = b.offer(traj(2, 0.0, 5)).unwrap_err();
    assert_eq!(err.to_string(), "trajectory 2 has 5 transitions, more than the buffer's capacity of 4");
    assert_eq!(b.transitions(), 0);
}
