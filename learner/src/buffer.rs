//! Per-task ring buffers of high-level transitions `[s, z, Σr, done, s']`, allocated once, sampled uniformly.

use rand::RngExt;
use sisl_core::frames::{Reader, put_f32s};

/// Row layout of one high-level transition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RowLayout {
    pub state: usize,
    pub z: usize,
}

impl RowLayout {
    /// Floats per row: `s, z, r, done, s'` (also the Set Transformer's input width).
    pub fn width(&self) -> usize {
        2 * self.state + self.z + 2
    }
}

/// A fixed-capacity ring of rows.
#[derive(Debug, Clone)]
pub struct TransitionRing {
    layout: RowLayout,
    data: Vec<f32>,
    capacity: usize,
    len: usize,
    next: usize,
}

impl TransitionRing {
    pub fn new(layout: RowLayout, capacity: usize) -> Self {
        TransitionRing { layout, data: vec![0.0; capacity * layout.width()], capacity, len: 0, next: 0 }
    }

    /// The layout of its rows.
    pub fn layout(&self) -> RowLayout {
        self.layout
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Appends one row (overwriting the oldest when full).
    pub fn push(&mut self, row: &[f32]) {
        let w = self.layout.width();
        debug_assert_eq!(row.len(), w);
        self.data[self.next * w..(self.next + 1) * w].copy_from_slice(row);
        self.next = (self.next + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    pub fn row(&self, i: usize) -> &[f32] {
        let w = self.layout.width();
        &self.data[i * w..(i + 1) * w]
    }

    /// Appends `n` uniformly drawn rows (with replacement) to `out`.
    pub fn sample_into(&self, n: usize, rng: &mut impl rand::Rng, out: &mut Vec<f32>) {
        assert!(!self.is_empty(), "sampling an empty buffer");
        for _ in 0..n {
            let i = rng.random_range(0..self.len);
            out.extend_from_slice(self.row(i));
        }
    }

    /// Every row, oldest first, up to the newest `max` rows.
    pub fn newest(&self, max: usize) -> Vec<f32> {
        let take = self.len.min(max);
        let w = self.layout.width();
        let mut out = Vec::with_capacity(take * w);
        for k in 0..take {
            let i = (self.next + self.capacity - take + k) % self.capacity;
            out.extend_from_slice(self.row(i));
        }
        out
    }
}

impl TransitionRing {
    /// The rows, oldest first, as little-endian f32 bytes (a checkpoint's copy).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        put_f32s(&mut out, &self.newest(self.len));
        out
    }

    /// A buffer of `capacity` holding the rows of [`Self::to_bytes`] (the newest `capacity` if
    /// there are more).
    pub fn from_bytes(layout: RowLayout, capacity: usize, bytes: &[u8]) -> anyhow::Result<Self> {
        let row_bytes = 4 * layout.width();
        if !bytes.len().is_multiple_of(row_bytes) {
            anyhow::bail!("{} bytes are not whole rows of {} floats", bytes.len(), layout.width());
        }
        let values = Reader::new(bytes).f32s(bytes.len() / 4)?;
        let mut buffer = TransitionRing::new(layout, capacity);
        for row in values.chunks_exact(layout.width()) {
            buffer.push(row);
        }
        Ok(buffer)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_survive_the_bytes_in_order_and_a_full_ring_keeps_its_newest() {
        let layout = RowLayout { state: 1, z: 1 };
        let mut b = TransitionRing::new(layout, 3);
        for k in 0..5 {
            b.push(&[k as f32; 5]);
        }
        let back = TransitionRing::from_bytes(layout, 3, &b.to_bytes()).unwrap();
        assert_eq!(back.len(), 3);
        assert_eq!(back.newest(3), b.newest(3));
        assert_eq!(back.newest(1), vec![4.0; 5]);
        assert!(TransitionRing::from_bytes(layout, 3, &[0u8; 7]).unwrap_err().to_string().contains("not whole rows"));
    }

    #[test]
    fn the_ring_keeps_the_newest_rows() {
        let layout = RowLayout { state: 1, z: 1 };
        let mut b = TransitionRing::new(layout, 3);
        for i in 0..5 {
            b.push(&[i as f32; 5]);
        }
        assert_eq!(b.len(), 3);
        assert_eq!(b.newest(10), [[2.0f32; 5], [3.0; 5], [4.0; 5]].concat());
        assert_eq!(b.newest(1), vec![4.0; 5]);
        let mut rng = sisl_core::rng::seeded(0, 0);
        let mut out = Vec::new();
        b.sample_into(50, &mut rng, &mut out);
        assert!(out.iter().all(|&v| (2.0..=4.0).contains(&v)));
    }
}
