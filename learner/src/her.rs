//! SAC+HER's replay (App. H): a test task's low-level episodes kept whole, and batches whose goal is, with probability `future`, a position the same episode reached at or after the drawn step (HER's "future" strategy), the reward and termination recomputed for that goal as the world computes them.

use std::collections::VecDeque;

use rand::RngExt;
use sisl_envs::Goal;

/// Whole episodes of `[s, a, r, done, s']` rows, the oldest dropped beyond `capacity` rows.
pub struct HerReplay {
    state: usize,
    action: usize,
    capacity: usize,
    episodes: VecDeque<Vec<f32>>,
    rows: usize,
}

impl HerReplay {
    pub fn new(state: usize, action: usize, capacity: usize) -> Self {
        HerReplay { state, action, capacity, episodes: VecDeque::new(), rows: 0 }
    }

    fn width(&self) -> usize {
        2 * self.state + self.action + 2
    }

    /// Rows held.
    pub fn len(&self) -> usize {
        self.rows
    }

    pub fn is_empty(&self) -> bool {
        self.rows == 0
    }

    /// Keeps one episode's rows, in step order; drops the oldest episodes beyond the capacity (the
    /// newest always stays).
    pub fn push_episode(&mut self, rows: &[f32]) {
        let n = rows.len() / self.width();
        if n == 0 {
            return;
        }
        self.episodes.push_back(rows[..n * self.width()].to_vec());
        self.rows += n;
        while self.rows > self.capacity && self.episodes.len() > 1 {
            let old = self.episodes.pop_front().expect("more than one episode");
            self.rows -= old.len() / self.width();
        }
    }

    /// `n` rows drawn uniformly over the steps held, each with its goal: the task's `goal`, or
    /// with probability `future` the position after a step drawn uniformly from the drawn one to
    /// the episode's end. Returns the rows with reward and termination for their goals (1 and 1
    /// where s' is within the goal's radius), and the goals `[n, 2]`.
    pub fn sample(&self, n: usize, goal: Goal, future: f64, rng: &mut impl rand::Rng) -> (Vec<f32>, Vec<f32>) {
        assert!(!self.is_empty(), "sampling an empty replay");
        let (w, sd, ad) = (self.width(), self.state, self.action);
        let next = |row: &[f32]| Goal::achieved(&row[sd + ad + 2..]);
        let (mut rows, mut goals) = (Vec::with_capacity(n * w), Vec::with_capacity(2 * n));
        for _ in 0..n {
            let mut k = rng.random_range(0..self.rows);
            let episode = self.episodes.iter().find(|e| {
                let len = e.len() / w;
                if k < len {
                    true
                } else {
                    k -= len;
                    false
                }
            });
            let episode = episode.expect("k is below the rows held");
            let (len, t) = (episode.len() / w, k);
            let g = if rng.random::<f64>() < future {
                let later = rng.random_range(t..len);
                Goal { position: next(&episode[later * w..(later + 1) * w]), radius: goal.radius }
            } else {
                goal
            };
            let mut row = episode[t * w..(t + 1) * w].to_vec();
            let reached = g.reached(next(&row)) as u8 as f32;
            row[sd + ad] = reached;
            row[sd + ad + 1] = reached;
            rows.extend_from_slice(&row);
            goals.extend([g.position[0] as f32, g.position[1] as f32]);
        }
        (rows, goals)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An episode of `len` steps along x from (step, 0): rows `[x, y, a, r, done, x', y']` (state 2, action 1).
    fn line(start: f32, len: usize) -> Vec<f32> {
        (0..len).flat_map(|t| [start + t as f32, 0.0, 0.5, 0.0, 0.0, start + t as f32 + 1.0, 0.0]).collect()
    }

    #[test]
    fn relabelled_goals_are_reached_later_in_the_same_episode_and_score_there() {
        let mut r = HerReplay::new(2, 1, 1000);
        r.push_episode(&line(0.0, 10));
        r.push_episode(&line(100.0, 10));
        let goal = Goal { position: [50.0, 50.0], radius: 0.5 };
        let mut rng = sisl_core::rng::seeded(1, 0);
        let (rows, goals) = r.sample(4000, goal, 0.8, &mut rng);
        let mut relabelled = 0;
        for (row, g) in rows.chunks_exact(7).zip(goals.chunks_exact(2)) {
            let (x, x2) = (row[0], row[5]);
            if g == [50.0, 50.0] {
                // The task's own goal, never reached here: no reward.
                assert_eq!((row[3], row[4]), (0.0, 0.0));
                continue;
            }
            relabelled += 1;
            // A position of the same episode, at or after this step's s'.
            let episode_start = if x >= 100.0 { 100.0 } else { 0.0 };
            assert!(g[0] >= x2 && g[0] <= episode_start + 10.0 && g[1] == 0.0, "goal {g:?} for step from {x}");
            // Reward and termination exactly where s' is the goal.
            let hit = (g[0] - x2).abs() <= 0.5;
            assert_eq!((row[3], row[4]), (hit as u8 as f32, hit as u8 as f32));
        }
        let share = relabelled as f64 / 4000.0;
        assert!((share - 0.8).abs() < 0.03, "relabelled {share}");
        // With future = 0 every goal is the task's.
        let (_, goals) = r.sample(100, goal, 0.0, &mut rng);
        assert!(goals.chunks_exact(2).all(|g| g == [50.0, 50.0]));
    }

    #[test]
    fn the_oldest_episodes_leave_beyond_the_capacity() {
        let mut r = HerReplay::new(2, 1, 25);
        for k in 0..4 {
            r.push_episode(&line(100.0 * k as f32, 10));
        }
        assert_eq!(r.len(), 20, "two whole episodes of 10 fit in 25");
        let mut rng = sisl_core::rng::seeded(2, 0);
        let (rows, _) = r.sample(200, Goal { position: [0.0, 0.0], radius: 0.1 }, 0.0, &mut rng);
        assert!(rows.chunks_exact(7).all(|row| row[0] >= 200.0), "only the newest two episodes are drawn");
        r.push_episode(&[]);
        assert_eq!(r.len(), 20);
    }
}
