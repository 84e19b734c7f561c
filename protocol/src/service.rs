//! Opening a run's iceoryx2 services: one node per port owner, the protocol version and a layout as service attributes, one clear error naming the service.

use std::fmt::Debug;
use std::sync::OnceLock;

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use iceoryx2::service::attribute::{AttributeKey, AttributeValue};
use iceoryx2::service::builder::Builder;
use iceoryx2::service::builder::publish_subscribe::Builder as PubSubBuilder;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;

use crate::{PROTOCOL_VERSION, ProtocolError};

/// The attributes every process must agree on to share a service.
#[derive(Debug, Clone)]
pub struct Attributes {
    pairs: Vec<(String, String)>,
}

impl Attributes {
    /// `sisl.protocol` and `sisl.kind` set; add more with [`Attributes::with`].
    pub fn new(kind: &str) -> Self {
        Attributes { pairs: vec![("sisl.protocol".into(), PROTOCOL_VERSION.to_string()), ("sisl.kind".into(), kind.into())] }
    }

    pub fn with(mut self, key: &str, value: impl Into<String>) -> Self {
        self.pairs.push((key.into(), value.into()));
        self
    }
}

static NODE_NAME: OnceLock<String> = OnceLock::new();

/// The environment variable naming this process's iceoryx2 domain (see [`ipc_config`]).
pub const IPC_DOMAIN_VAR: &str = "SISL_IPC_DOMAIN";

/// The iceoryx2 settings every port of this process uses: the defaults, or with `SISL_IPC_DOMAIN=NAME`
/// (1-32 characters from `[A-Za-z0-9_-]`) a root path and file prefix of its own, so processes of two
/// domains on one host share no service, node or shared-memory segment — as if on two hosts.
pub fn ipc_config() -> &'static Config {
    static CONFIG: OnceLock<Config> = OnceLock::new();
    CONFIG.get_or_init(|| {
        set_log_level_from_env_or(LogLevel::Error);
        let mut config = Config::global_config().clone();
        if let Ok(domain) = std::env::var(IPC_DOMAIN_VAR)
            && !domain.is_empty()
        {
            match domain_paths(&domain) {
                Some((root, prefix)) => {
                    config.global.set_root_path(&root);
                    config.global.prefix = prefix;
                }
                None => {
                    eprintln!("error: {IPC_DOMAIN_VAR}={domain:?}: use 1-32 characters from [A-Za-z0-9_-]");
                    std::process::exit(2);
                }
            }
        }
        config
    })
}

/// The root path and file prefix of iceoryx2 domain `domain`, if the name is valid.
fn domain_paths(domain: &str) -> Option<(Path, FileName)> {
    let ok = !domain.is_empty() && domain.len() <= 32 && domain.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if !ok {
        return None;
    }
    let root = Path::new(format!("/tmp/iceoryx2/domains/{domain}/").as_bytes()).ok()?;
    let prefix = FileName::new(format!("iox2_{domain}_").as_bytes()).ok()?;
    Some((root, prefix))
}

/// Names every iceoryx2 node this process creates from now on (at most 128 characters; the first
/// call wins), so that other processes can tell whose node is alive or dead.
pub fn name_this_process(name: &str) {
    let _ = NODE_NAME.set(name.to_string());
}

/// The names of the nodes whose processes are alive (unnamed nodes are left out).
pub fn live_node_names() -> Vec<String> {
    set_log_level_from_env_or(LogLevel::Error);
    let mut names = Vec::new();
    let _ = Node::<ipc::Service>::list(ipc_config(), |state| {
        if let NodeState::Alive(view) = state
            && let Some(details) = view.details()
        {
            names.push(details.name().as_str().to_string());
        }
        CallbackProgression::Continue
    });
    names
}

/// A node with the port factory of one of its slice services.
pub(crate) type Opened<E, H> = (Node<ipc::Service>, PortFactory<ipc::Service, [E], H>);

/// A node and the port factory of `service`, created or opened with `attrs` required; `build`
/// sets the payload types and the service's limits. The node is named by [`name_this_process`].
pub(crate) fn open_pubsub<E, H>(
    service: &str,
    attrs: &Attributes,
    build: impl FnOnce(Builder<ipc::Service>) -> PubSubBuilder<[E], H, ipc::Service>,
) -> Result<Opened<E, H>, ProtocolError>
where
    E: Debug + ZeroCopySend + 'static,
    H: Debug + ZeroCopySend + 'static,
{
    open_pubsub_as(service, attrs, this_process_name(), build)
}

/// The name given by [`name_this_process`], if any.
pub(crate) fn this_process_name() -> Option<&'static str> {
    NODE_NAME.get().map(String::as_str)
}

/// [`open_pubsub`] with a node named `node` (a bridge stands in for a process of another host).
pub(crate) fn open_pubsub_as<E, H>(
    service: &str,
    attrs: &Attributes,
    node: Option<&str>,
    build: impl FnOnce(Builder<ipc::Service>) -> PubSubBuilder<[E], H, ipc::Service>,
) -> Result<Opened<E, H>, ProtocolError>
where
    E: Debug + ZeroCopySend + 'static,
    H: Debug + ZeroCopySend + 'static,
{
    let err = |m: String| ProtocolError::Open { service: service.to_string(), message: m };
    // iceoryx2 warns on every start that it found no config file; only errors concern the user
    // (IOX2_LOG_LEVEL overrides).
    set_log_level_from_env_or(LogLevel::Error);
    let mut builder = NodeBuilder::new().config(ipc_config());
    if let Some(n) = node {
        builder = builder.name(&NodeName::new(n).map_err(|e| err(format!("node name {n}: {e:?}")))?);
    }
    let node = builder.create::<ipc::Service>().map_err(|e| err(format!("{e:?}")))?;
    let name: ServiceName = service.try_into().map_err(|e| err(format!("bad service name ({e:?})")))?;
    let mut verifier = AttributeVerifier::new();
    for (k, v) in &attrs.pairs {
        let key: AttributeKey = k.as_str().try_into().map_err(|e| err(format!("attribute key {k}: {e:?}")))?;
        let value: AttributeValue = v.as_str().try_into().map_err(|e| err(format!("attribute value {v}: {e:?}")))?;
        verifier = verifier.require(&key, &value).map_err(|e| err(format!("{e:?}")))?;
    }
    let factory = build(node.service_builder(&name)).open_or_create_with_attributes(&verifier).map_err(|e| {
        err(format!("{e:?} (is a process of another sisl build, protocol version, world or network size using this run id?)"))
    })?;
    Ok((node, factory))
}

/// Names of the iceoryx2 services that exist now and start with `prefix` (e.g. `sisl/RUN/`).
pub fn services_with_prefix(prefix: &str) -> Result<Vec<String>, ProtocolError> {
    set_log_level_from_env_or(LogLevel::Error);
    let mut found = Vec::new();
    ipc::Service::list(ipc_config(), |s| {
        let name = s.static_details.name().to_string();
        if name.starts_with(prefix) {
            found.push(name);
        }
        CallbackProgression::Continue
    })
    .map_err(|e| ProtocolError::Transport { service: prefix.into(), message: format!("listing services: {e:?}") })?;
    Ok(found)
}

/// Removes what dead processes (killed, crashed) left of their nodes and ports; returns how many
/// dead nodes were cleaned up.
pub fn clean_dead_nodes() -> usize {
    set_log_level_from_env_or(LogLevel::Error);
    let mut dead = 0;
    let _ = Node::<ipc::Service>::list(ipc_config(), |state| {
        if let NodeState::Dead(view) = state
            && view.try_remove_stale_resources().is_ok()
        {
            dead += 1;
        }
        CallbackProgression::Continue
    });
    dead
}

#[cfg(test)]
mod tests {
    use super::*;

    fn open(name: &str, attrs: &Attributes) -> Result<Opened<f32, u64>, ProtocolError> {
        open_pubsub(name, attrs, |b| b.publish_subscribe::<[f32]>().user_header::<u64>())
    }

    #[test]
    fn a_process_of_another_protocol_version_is_refused() {
        let name = format!("sisl/test-{}-protocol/trajectories", std::process::id());
        let _ours = open(&name, &Attributes::new("trajectory")).unwrap();
        let old = Attributes {
            pairs: vec![("sisl.protocol".into(), (PROTOCOL_VERSION - 1).to_string()), ("sisl.kind".into(), "trajectory".into())],
        };
        let err = open(&name, &old).map(|_| ()).expect_err("another protocol version is refused").to_string();
        assert!(err.contains(&name) && err.contains("another sisl build, protocol version"), "{err}");
        assert_eq!(services_with_prefix(&format!("sisl/test-{}-protocol/", std::process::id())).unwrap(), vec![name]);
    }
}
