//! Actor→learner hand-off of one 2000-step Maze2D episode: iceoryx2 (the actor writes rows into the loaned sample, the learner reads them in place) against a Unix-socket copy of the same bytes.
#![allow(clippy::unwrap_used)] // a failed unwrap is a failed test (or benchmark)

use std::io::{Read, Write};
use std::os::unix::net::UnixStream;

use criterion::{Criterion, criterion_group, criterion_main};
use sisl_protocol::{TrajectoryDims, TrajectoryHeader, TrajectoryPublisher, TrajectorySubscriber};

const DIMS: TrajectoryDims = TrajectoryDims { state: 4, action: 2, z: 10, horizon: 10, max_steps: 2000 };
const LEN: usize = 2000;

fn handoff(c: &mut Criterion) {
    let name = format!("sisl/bench-{}/trajectories", std::process::id());
    let mut sub = TrajectorySubscriber::new(&name, DIMS, 4, 1).unwrap();
    let mut publisher = TrajectoryPublisher::new(&name, DIMS, 4, 1).unwrap();
    let mut group = c.benchmark_group("handoff_2000_steps");
    group.bench_function("iceoryx2_zero_copy", |b| {
        b.iter(|| {
            let mut w = publisher.begin().unwrap();
            for t in 0..LEN {
                w.row(t).fill(t as f32);
            }
            let header = TrajectoryHeader { run: 1, len: LEN as u32, ..Default::default() };
            publisher.send(w, header).unwrap();
            loop {
                if let Some(t) = sub.try_receive().unwrap() {
                    // The consumer reads the episode where the actor wrote it.
                    let v = t.view();
                    let sum: f32 = (0..LEN).map(|i| v.row(i)[0]).sum();
                    break std::hint::black_box(sum);
                }
            }
        })
    });
    let floats = DIMS.capacity();
    let (mut tx, mut rx) = UnixStream::pair().unwrap();
    let mut staged = vec![0f32; floats];
    let mut received = vec![0u8; floats * 4];
    group.bench_function("unix_socket_copy", |b| {
        b.iter(|| {
            for t in 0..LEN {
                staged[t * DIMS.row()..(t + 1) * DIMS.row()].fill(t as f32);
            }
            // SAFETY: `staged` holds `floats` f32s, so its `floats * 4` bytes are initialised, u8 has
            // alignment 1, and the slice lives no longer than the borrow of `staged`.
            let bytes: &[u8] = unsafe { std::slice::from_raw_parts(staged.as_ptr().cast(), floats * 4) };
            // 72 KB fit in the socket buffer: write, then read, on one thread.
            tx.write_all(bytes).unwrap();
            rx.read_exact(&mut received).unwrap();
            let sum: f32 = (0..LEN).map(|i| f32::from_le_bytes(received[i * 32..i * 32 + 4].try_into().unwrap())).sum();
            std::hint::black_box(sum)
        })
    });
    group.finish();
}

criterion_group!(benches, handoff);
criterion_main!(benches);
