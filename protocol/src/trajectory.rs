//! Trajectories over iceoryx2: a `#[repr(C)]` header plus one `f32` slice written once by the actor, read in place by every consumer; publishers block instead of dropping.

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::sample_mut::SampleMut;

use crate::service::{Attributes, open_pubsub_as};
use crate::{PROTOCOL_VERSION, ProtocolError, TrajectoryView};

/// Which policy acts (in a work order) or acted (a trajectory header carries it as its `u32`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[repr(u32)]
pub enum PolicyKind {
    /// π_h picking skills decoded by π_l.
    High = 0,
    /// A flat policy acting every step: SISL's π_imp, SAC's and PEARL's policies.
    Flat = 1,
}

/// The shapes of one world's trajectories; they are a service attribute, so an actor of another
/// world or build is refused when it opens the service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TrajectoryDims {
    pub state: usize,
    pub action: usize,
    pub z: usize,
    /// H_s: a skill is chosen every `horizon` steps.
    pub horizon: usize,
    /// Episode length limit.
    pub max_steps: usize,
}

impl TrajectoryDims {
    /// Floats of one step row: `s, a, r, terminal`.
    pub fn row(&self) -> usize {
        self.state + self.action + 2
    }

    /// Skills chosen in an episode of `len` steps.
    pub fn skills(&self, len: usize) -> usize {
        len.div_ceil(self.horizon)
    }

    /// The service attribute value.
    pub fn layout(&self) -> String {
        format!("traj/s{}/a{}/z{}/h{}/t{}", self.state, self.action, self.z, self.horizon, self.max_steps)
    }
}

/// The header of one episode.
#[derive(Debug, Default, Clone, Copy, PartialEq, ZeroCopySend, serde::Serialize, serde::Deserialize)]
#[repr(C)]
#[type_name("sisl::TrajectoryHeader")]
pub struct TrajectoryHeader {
    /// [`PROTOCOL_VERSION`] of the sender.
    pub protocol: u32,
    /// The actor that stepped it.
    pub actor: u32,
    /// Per-actor sequence number, from 1.
    pub seq: u64,
    /// Hash of the run id (see [`crate::RunId::hash`]): a message of another run is dropped.
    pub run: u64,
    /// The learner's episode id from the work order: each is counted once.
    pub episode: u64,
    /// Iteration of the work order.
    pub iteration: u32,
    /// Task index within its task set.
    pub task: u32,
    /// 0 train, 1 test.
    pub task_set: u32,
    /// [`PolicyKind`] as a number.
    pub policy: u32,
    /// Version of the policy weights that acted.
    pub policy_version: u64,
    /// Version of the skill weights (π_l) that decoded.
    pub skill_version: u64,
    /// Steps in the episode.
    pub len: u32,
    /// 1 if the episode ended by reaching the goal (a true terminal), 0 if cut by the time limit.
    pub terminated: u32,
    /// Sum of rewards.
    pub ret: f32,
    /// Dimensions, repeated so a payload can be checked without the service attributes.
    pub state_dim: u16,
    pub action_dim: u16,
    pub z_dim: u16,
    pub horizon: u16,
}

type Factory = iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, [f32], TrajectoryHeader>;

fn attributes(dims: &TrajectoryDims) -> Attributes {
    Attributes::new("trajectory").with("sisl.layout", dims.layout())
}

fn open(
    service: &str,
    dims: &TrajectoryDims,
    max_actors: usize,
    node: Option<&str>,
) -> Result<(Node<ipc::Service>, Factory), ProtocolError> {
    let node = node.or(crate::service::this_process_name());
    open_pubsub_as(service, &attributes(dims), node, |b| {
        b.publish_subscribe::<[f32]>()
            .user_header::<TrajectoryHeader>()
            .max_publishers(max_actors)
            .max_subscribers(4)
            .subscriber_max_buffer_size(64)
            .history_size(0)
            .enable_safe_overflow(false)
    })
}

/// An actor's sending side: one loaned sample per running episode, written step by step in
/// shared memory and sent when the episode ends. `send` blocks while a consumer's buffer is full.
pub struct TrajectoryPublisher {
    _node: Node<ipc::Service>,
    factory: Factory,
    publisher: Publisher<ipc::Service, [f32], TrajectoryHeader>,
    service: String,
    dims: TrajectoryDims,
    seq: u64,
}

/// An episode being written into shared memory.
pub struct TrajectoryWriter {
    sample: SampleMut<ipc::Service, [f32], TrajectoryHeader>,
    dims: TrajectoryDims,
}

impl TrajectoryWriter {
    /// The row of step `t`: `s_t, a_t, r_t, terminal_t`.
    pub fn row(&mut self, t: usize) -> &mut [f32] {
        let r = self.dims.row();
        &mut self.sample.payload_mut()[t * r..(t + 1) * r]
    }

    /// The state after the last step of an episode of `len` steps.
    pub fn final_state(&mut self, len: usize) -> &mut [f32] {
        let (r, s) = (self.dims.row(), self.dims.state);
        &mut self.sample.payload_mut()[len * r..len * r + s]
    }

    /// The skill chosen at step `k · horizon`.
    pub fn skill(&mut self, k: usize) -> &mut [f32] {
        let off = self.dims.skill_offset() + k * self.dims.z;
        &mut self.sample.payload_mut()[off..off + self.dims.z]
    }
}

impl TrajectoryDims {
    /// Floats of every payload: room for the longest episode, its final state and its skills.
    pub fn capacity(&self) -> usize {
        (self.max_steps + 1) * self.row() + self.skills(self.max_steps) * self.z
    }

    /// Where the skills start (after the rows of the longest episode and one more for the final state).
    pub fn skill_offset(&self) -> usize {
        (self.max_steps + 1) * self.row()
    }
}

impl TrajectoryPublisher {
    /// `max_open` is how many episodes this publisher writes at once (the actor's environments).
    pub fn new(service: &str, dims: TrajectoryDims, max_actors: usize, max_open: usize) -> Result<Self, ProtocolError> {
        Self::new_as(service, dims, max_actors, max_open, None)
    }

    /// [`TrajectoryPublisher::new`] on an iceoryx2 node named `node` rather than this process's name:
    /// a bridge publishes a remote actor's episodes under that actor's node name, so the learner
    /// sees the actor alive exactly as long as the bridge does.
    pub fn new_as(
        service: &str,
        dims: TrajectoryDims,
        max_actors: usize,
        max_open: usize,
        node: Option<&str>,
    ) -> Result<Self, ProtocolError> {
        let (node, factory) = open(service, &dims, max_actors, node)?;
        let publisher = factory
            .publisher_builder()
            .initial_max_slice_len(dims.capacity())
            .max_loaned_samples(max_open.max(1))
            .backpressure_strategy(BackpressureStrategy::RetryUntilDelivered)
            .create()
            .map_err(|e| ProtocolError::Open { service: service.into(), message: format!("{e:?}") })?;
        Ok(TrajectoryPublisher { _node: node, factory, publisher, service: service.into(), dims, seq: 0 })
    }

    /// Consumers connected now.
    pub fn subscribers(&self) -> usize {
        self.factory.dynamic_config().number_of_subscribers()
    }

    /// Shared memory for one episode.
    pub fn begin(&self) -> Result<TrajectoryWriter, ProtocolError> {
        let sample = self
            .publisher
            .loan_slice(self.dims.capacity())
            .map_err(|e| ProtocolError::Transport { service: self.service.clone(), message: format!("loan: {e:?}") })?;
        Ok(TrajectoryWriter { sample, dims: self.dims })
    }

    /// Sends a written episode of `header.len` steps; fills in the protocol, sequence and
    /// dimension fields. Returns the sequence number.
    pub fn send(&mut self, mut writer: TrajectoryWriter, mut header: TrajectoryHeader) -> Result<u64, ProtocolError> {
        let terr = |m: String| ProtocolError::Transport { service: self.service.clone(), message: m };
        self.seq += 1;
        header.protocol = PROTOCOL_VERSION;
        header.seq = self.seq;
        header.state_dim = self.dims.state as u16;
        header.action_dim = self.dims.action as u16;
        header.z_dim = self.dims.z as u16;
        header.horizon = self.dims.horizon as u16;
        *writer.sample.user_header_mut() = header;
        self.publisher.update_connections().map_err(|e| terr(format!("update connections: {e:?}")))?;
        writer.sample.send().map_err(|e| terr(format!("send: {e:?}")))?;
        Ok(self.seq)
    }

    /// Sends an episode received from elsewhere (a bridge) with its header unchanged; the payload must
    /// be a whole one ([`TrajectoryDims::capacity`] floats).
    pub fn forward(&mut self, header: &TrajectoryHeader, payload: &[f32]) -> Result<(), ProtocolError> {
        let terr = |m: String| ProtocolError::Transport { service: self.service.clone(), message: m };
        if payload.len() != self.dims.capacity() {
            return Err(terr(format!("forwarded payload of {} floats, the layout holds {}", payload.len(), self.dims.capacity())));
        }
        let mut sample = self.publisher.loan_slice_uninit(payload.len()).map_err(|e| terr(format!("loan: {e:?}")))?;
        *sample.user_header_mut() = *header;
        self.publisher.update_connections().map_err(|e| terr(format!("update connections: {e:?}")))?;
        sample.write_from_slice(payload).send().map_err(|e| terr(format!("send: {e:?}")))?;
        Ok(())
    }
}

/// Why a received trajectory was dropped.
#[derive(Debug, Clone, PartialEq)]
pub enum Rejection {
    Protocol(u32),
    OtherRun,
    Dimensions,
    Length(u32),
    Flags,
    NotFinite,
}

/// A received, validated episode, read in place from shared memory.
pub struct ReceivedTrajectory {
    sample: Sample<ipc::Service, [f32], TrajectoryHeader>,
    dims: TrajectoryDims,
}

impl ReceivedTrajectory {
    /// The episode as a header and its payload, read in place.
    pub fn view(&self) -> TrajectoryView<'_> {
        TrajectoryView { header: self.sample.user_header(), payload: self.sample.payload(), dims: self.dims }
    }

    pub fn header(&self) -> &TrajectoryHeader {
        self.sample.user_header()
    }

    pub fn len(&self) -> usize {
        self.header().len as usize
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The whole payload ([`TrajectoryDims::capacity`] floats), as the actor wrote it.
    pub fn payload(&self) -> &[f32] {
        self.sample.payload()
    }
}

fn check(h: &TrajectoryHeader, payload: &[f32], dims: &TrajectoryDims, run: u64) -> Result<(), Rejection> {
    if h.protocol != PROTOCOL_VERSION {
        return Err(Rejection::Protocol(h.protocol));
    }
    if h.run != run {
        return Err(Rejection::OtherRun);
    }
    let same = (h.state_dim as usize, h.action_dim as usize, h.z_dim as usize, h.horizon as usize)
        == (dims.state, dims.action, dims.z, dims.horizon);
    if !same || payload.len() != dims.capacity() {
        return Err(Rejection::Dimensions);
    }
    let len = h.len as usize;
    if len == 0 || len > dims.max_steps {
        return Err(Rejection::Length(h.len));
    }
    if h.terminated > 1 || h.task_set > 1 || h.policy > 1 || !h.ret.is_finite() {
        return Err(Rejection::Flags);
    }
    let used =
        payload[..(len + 1) * dims.row()].iter().chain(&payload[dims.skill_offset()..dims.skill_offset() + dims.skills(len) * dims.z]);
    if used.clone().any(|v| !v.is_finite()) {
        return Err(Rejection::NotFinite);
    }
    Ok(())
}

/// The consuming side (learner, skill-trainer): validates every episode, counts what it drops.
pub struct TrajectorySubscriber {
    _node: Node<ipc::Service>,
    factory: Factory,
    subscriber: Subscriber<ipc::Service, [f32], TrajectoryHeader>,
    service: String,
    dims: TrajectoryDims,
    run: u64,
    /// Episodes dropped, with the last reason.
    pub rejected: u64,
    pub last_rejection: Option<Rejection>,
}

impl TrajectorySubscriber {
    /// Subscribes to `service`, accepting only episodes of run hash `run` with these dimensions.
    pub fn new(service: &str, dims: TrajectoryDims, max_actors: usize, run: u64) -> Result<Self, ProtocolError> {
        let (node, factory) = open(service, &dims, max_actors, None)?;
        let subscriber = factory
            .subscriber_builder()
            .buffer_size(64)
            .create()
            .map_err(|e| ProtocolError::Open { service: service.into(), message: format!("{e:?}") })?;
        subscriber.update_connections().map_err(|e| ProtocolError::Open { service: service.into(), message: format!("{e:?}") })?;
        Ok(TrajectorySubscriber { _node: node, factory, subscriber, service: service.into(), dims, run, rejected: 0, last_rejection: None })
    }

    /// Actors connected now.
    pub fn publishers(&self) -> usize {
        self.factory.dynamic_config().number_of_publishers()
    }

    /// The next valid episode, if one is waiting.
    pub fn try_receive(&mut self) -> Result<Option<ReceivedTrajectory>, ProtocolError> {
        loop {
            let sample = self
                .subscriber
                .receive()
                .map_err(|e| ProtocolError::Transport { service: self.service.clone(), message: format!("{e:?}") })?;
            let Some(sample) = sample else { return Ok(None) };
            match check(sample.user_header(), sample.payload(), &self.dims, self.run) {
                Ok(()) => return Ok(Some(ReceivedTrajectory { sample, dims: self.dims })),
                Err(why) => {
                    self.rejected += 1;
                    self.last_rejection = Some(why);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DIMS: TrajectoryDims = TrajectoryDims { state: 4, action: 2, z: 3, horizon: 10, max_steps: 50 };

    fn service(tag: &str) -> String {
        format!("sisl/test-{}-{tag}/trajectories", std::process::id())
    }

    fn write_episode(p: &mut TrajectoryPublisher, run: u64, len: usize) -> u64 {
        let mut w = p.begin().unwrap();
        for t in 0..len {
            let row = w.row(t);
            row.iter_mut().enumerate().for_each(|(i, v)| *v = (t * 10 + i) as f32);
        }
        w.final_state(len).copy_from_slice(&[9.0, 8.0, 7.0, 6.0]);
        for k in 0..DIMS.skills(len) {
            w.skill(k).copy_from_slice(&[k as f32; 3]);
        }
        let header = TrajectoryHeader { run, episode: 42, len: len as u32, ret: 1.0, terminated: 1, ..Default::default() };
        p.send(w, header).unwrap()
    }

    fn receive(s: &mut TrajectorySubscriber) -> Option<ReceivedTrajectory> {
        for _ in 0..2000 {
            if let Some(t) = s.try_receive().unwrap() {
                return Some(t);
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        None
    }

    #[test]
    fn an_episode_arrives_as_written_and_another_run_is_dropped() {
        let name = service("roundtrip");
        let mut sub = TrajectorySubscriber::new(&name, DIMS, 4, 7).unwrap();
        let mut publisher = TrajectoryPublisher::new(&name, DIMS, 4, 2).unwrap();
        assert_eq!(write_episode(&mut publisher, 8, 23), 1);
        assert_eq!(write_episode(&mut publisher, 7, 23), 2);
        let t = receive(&mut sub).expect("the episode of run 7 arrives");
        assert_eq!((t.header().seq, t.header().episode, t.len()), (2, 42, 23));
        assert_eq!(t.view().row(5), &[50.0, 51.0, 52.0, 53.0, 54.0, 55.0, 56.0, 57.0]);
        assert_eq!(t.view().state(23), &[9.0, 8.0, 7.0, 6.0]);
        assert_eq!(t.view().skill(2), &[2.0; 3]);
        assert_eq!((sub.rejected, sub.last_rejection.clone()), (1, Some(Rejection::OtherRun)));
    }

    #[test]
    fn another_world_is_refused_when_the_service_opens() {
        let name = service("dims");
        let _sub = TrajectorySubscriber::new(&name, DIMS, 4, 7).unwrap();
        let other = TrajectoryDims { state: 29, ..DIMS };
        let err = TrajectoryPublisher::new(&name, other, 4, 1).err().expect("other dimensions are refused").to_string();
        assert!(err.contains(&name) && err.contains("another sisl build"), "{err}");
    }
}
