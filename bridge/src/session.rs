//! The zenoh side of a bridge: a peer session that listens or connects on explicit endpoints (no multicast scouting), and the key expressions of a run.

use anyhow::Context;
use sisl_protocol::{BlobKind, ServiceNames};
use zenoh::Wait;

/// How a bridge meets the other host.
#[derive(Debug, Clone)]
pub enum Endpoints {
    /// The learner's host: accept remote bridges on these endpoints (e.g. `tcp/0.0.0.0:7447`).
    Listen(Vec<String>),
    /// An actor host: reach the learner's host on these endpoints (retried until it answers).
    Connect(Vec<String>),
}

/// Opens a zenoh peer session on `endpoints`; a malformed endpoint is one error line naming it.
pub fn open(endpoints: &Endpoints) -> anyhow::Result<zenoh::Session> {
    let mut config = zenoh::Config::default();
    let set = |config: &mut zenoh::Config, key: &str, value: String| {
        config.insert_json5(key, &value).map_err(|e| anyhow::anyhow!("zenoh setting {key} = {value}: {e}"))
    };
    set(&mut config, "mode", "\"peer\"".into())?;
    set(&mut config, "scouting/multicast/enabled", "false".into())?;
    let list = |eps: &[String]| -> anyhow::Result<String> {
        for e in eps {
            e.parse::<zenoh::config::EndPoint>().map_err(|err| anyhow::anyhow!("bad endpoint {e:?} ({err}); e.g. tcp/0.0.0.0:7447"))?;
        }
        Ok(format!("[{}]", eps.iter().map(|e| format!("{e:?}")).collect::<Vec<_>>().join(",")))
    };
    match endpoints {
        Endpoints::Listen(eps) => set(&mut config, "listen/endpoints", list(eps)?)?,
        Endpoints::Connect(eps) => {
            set(&mut config, "listen/endpoints", "[]".into())?;
            set(&mut config, "connect/endpoints", list(eps)?)?;
            // Keep trying while the learner's host is not up yet, or after it went away.
            set(&mut config, "connect/exit_on_failure", "false".into())?;
            set(&mut config, "connect/timeout_ms", "-1".into())?;
        }
    }
    zenoh::open(config).wait().map_err(|e| anyhow::anyhow!("{e}")).with_context(|| format!("opening the zenoh session ({endpoints:?})"))
}

/// Key expressions of one run on zenoh: the iceoryx2 service names themselves (they are valid keys),
/// the presence tokens and the kept newest blobs.
#[derive(Debug, Clone)]
pub struct Keys {
    names: ServiceNames,
}

impl Keys {
    pub fn new(names: &ServiceNames) -> Self {
        Keys { names: names.clone() }
    }

    pub fn names(&self) -> &ServiceNames {
        &self.names
    }

    /// Where blobs of `kind` travel (the service's name).
    pub fn blob(&self, kind: BlobKind) -> String {
        match kind {
            BlobKind::Skills => self.names.skills(),
            BlobKind::Policy => self.names.policy(),
            BlobKind::FlatPolicy => self.names.flat_policy(),
            BlobKind::Control => self.names.control(),
            BlobKind::RewardModel => self.names.reward_model(),
        }
    }

    pub fn trajectories(&self) -> String {
        self.names.trajectories()
    }

    /// The liveliness token of actor `id` (declared by its host's bridge while the actor lives).
    pub fn actor_alive(&self, id: u32) -> String {
        format!("{}alive/actor/{id}", self.names.prefix())
    }

    /// Every actor's liveliness token.
    pub fn actors_alive(&self) -> String {
        format!("{}alive/actor/*", self.names.prefix())
    }

    /// The actor id of a token key from [`Keys::actor_alive`].
    pub fn actor_of(&self, key: &str) -> Option<u32> {
        key.strip_prefix(&format!("{}alive/actor/", self.names.prefix()))?.parse().ok()
    }

    /// The liveliness token of the learner host's bridge.
    pub fn hub_alive(&self) -> String {
        format!("{}alive/hub", self.names.prefix())
    }

    /// The queryable that answers with the newest blob of every service and slot.
    pub fn latest(&self) -> String {
        format!("{}latest/**", self.names.prefix())
    }

    /// The reply key of the newest blob of `kind` in `slot`.
    pub fn latest_of(&self, kind: BlobKind, slot: u32) -> String {
        format!("{}latest/{}/{slot}", self.names.prefix(), kind as u32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sisl_protocol::RunId;

    #[test]
    fn presence_keys_name_the_actor_and_stay_within_the_run() {
        let a = Keys::new(&ServiceNames::new(RunId::new("run-a").unwrap()));
        let b = Keys::new(&ServiceNames::new(RunId::new("run-b").unwrap()));
        assert_eq!(a.actor_of(&a.actor_alive(12)), Some(12));
        assert_eq!(b.actor_of(&a.actor_alive(12)), None);
        assert_eq!(a.actor_of(&a.hub_alive()), None);
        assert_eq!(a.blob(BlobKind::Control), a.names().control());
        let keys = [a.actor_alive(3), a.actors_alive(), a.hub_alive(), a.latest(), a.latest_of(BlobKind::Policy, 2), a.trajectories()];
        for k in keys {
            assert!(zenoh::key_expr::KeyExpr::try_from(k.as_str()).is_ok(), "{k} is not a zenoh key expression");
        }
    }

    #[test]
    fn a_malformed_endpoint_is_one_clear_error() {
        let err = open(&Endpoints::Connect(vec!["nonsense".into()])).map(|_| ()).expect_err("refused").to_string();
        assert!(err.contains("bad endpoint \"nonsense\""), "{err}");
    }
}
