//! An episode read as rows, whatever holds it: a received trajectory in shared memory, or a test's own header and vectors.

use crate::{TrajectoryDims, TrajectoryHeader};

/// An episode's header and payload wherever they live (shared memory, or a test's own vectors),
/// with the payload's layout: per step `s, a, r, terminal`, the final state, then one z per skill.
#[derive(Clone, Copy)]
pub struct TrajectoryView<'a> {
    pub header: &'a TrajectoryHeader,
    pub payload: &'a [f32],
    pub dims: TrajectoryDims,
}

impl<'a> TrajectoryView<'a> {
    pub fn header(&self) -> &'a TrajectoryHeader {
        self.header
    }

    pub fn len(&self) -> usize {
        self.header.len as usize
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Row of step `t`: `s, a, r, terminal`.
    pub fn row(&self, t: usize) -> &'a [f32] {
        let r = self.dims.row();
        &self.payload[t * r..(t + 1) * r]
    }

    /// The state after the last step.
    pub fn final_state(&self) -> &'a [f32] {
        let (r, s, n) = (self.dims.row(), self.dims.state, self.len());
        &self.payload[n * r..n * r + s]
    }

    /// The skill chosen at step `k · horizon`.
    pub fn skill(&self, k: usize) -> &'a [f32] {
        let off = self.dims.skill_offset() + k * self.dims.z;
        &self.payload[off..off + self.dims.z]
    }

    /// The state at step `t` (`t == len` is the final state).
    pub fn state(&self, t: usize) -> &'a [f32] {
        if t == self.len() { self.final_state() } else { &self.row(t)[..self.dims.state] }
    }
}
