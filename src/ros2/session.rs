//! The Zenoh session a bridge runs on, configured as rmw_zenoh configures its own.
//!
//! rmw_zenoh's default session (DEFAULT_RMW_ZENOH_SESSION_CONFIG.json5, Jazzy): mode peer,
//! listen on `tcp/localhost:0`, connect to a router at `tcp/localhost:7447`, UDP multicast
//! scouting off, gossip scouting on (the router tells peers about each other). p3d starts
//! from the same defaults; `--zenoh-connect` replaces the router endpoint, `--zenoh-config`
//! starts from a Zenoh configuration file instead.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use super::Ros2Error;

/// How to open the Zenoh session.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ZenohOptions {
    /// A Zenoh configuration file (JSON5) to start from.
    pub config_file: Option<PathBuf>,
    /// Endpoints to connect to (routers or peers); empty: rmw_zenoh's `tcp/localhost:7447`.
    pub connect: Vec<String>,
    /// Endpoints to listen on; empty: `tcp/localhost:0` (as rmw_zenoh).
    pub listen: Vec<String>,
    /// Gossip scouting (on in rmw_zenoh; tests turn it off).
    pub gossip: bool,
    /// With no endpoints given, connect and listen as rmw_zenoh does (off in tests: they
    /// name every endpoint).
    pub rmw_endpoints: bool,
}

impl Default for ZenohOptions {
    fn default() -> Self {
        Self {
            config_file: None,
            connect: Vec::new(),
            listen: Vec::new(),
            gossip: true,
            rmw_endpoints: true,
        }
    }
}

impl ZenohOptions {
    /// A loopback-only configuration for tests: listen on `listen` (e.g.
    /// `tcp/127.0.0.1:0`), connect to `connect`, no multicast, no gossip.
    pub fn loopback(listen: &[&str], connect: &[&str]) -> Self {
        Self {
            config_file: None,
            connect: connect.iter().map(|s| s.to_string()).collect(),
            listen: listen.iter().map(|s| s.to_string()).collect(),
            gossip: false,
            rmw_endpoints: false,
        }
    }

    /// The Zenoh configuration.
    pub fn config(&self) -> Result<zenoh::Config, Ros2Error> {
        let cfg_err = |what: String| Ros2Error::Config(what);
        let mut c = match &self.config_file {
            Some(p) => zenoh::Config::from_file(p)
                .map_err(|e| cfg_err(format!("cannot read {}: {e}", p.display())))?,
            None => {
                let mut c = zenoh::Config::default();
                let set = |c: &mut zenoh::Config, k: &str, v: &str| {
                    c.insert_json5(k, v)
                        .map_err(|e| cfg_err(format!("{k} = {v}: {e}")))
                };
                set(&mut c, "mode", "\"peer\"")?;
                set(&mut c, "scouting/multicast/enabled", "false")?;
                set(
                    &mut c,
                    "scouting/gossip/enabled",
                    if self.gossip { "true" } else { "false" },
                )?;
                if self.connect.is_empty() && self.rmw_endpoints {
                    set(&mut c, "connect/endpoints", "[\"tcp/localhost:7447\"]")?;
                }
                if self.listen.is_empty() {
                    // Never Zenoh's default (every interface) unless asked for.
                    let l = if self.rmw_endpoints {
                        "[\"tcp/localhost:0\"]"
                    } else {
                        "[]"
                    };
                    set(&mut c, "listen/endpoints", l)?;
                }
                c
            }
        };
        for (key, list) in [
            ("connect/endpoints", &self.connect),
            ("listen/endpoints", &self.listen),
        ] {
            if !list.is_empty() {
                let json =
                    serde_json::to_string(list).map_err(|e| cfg_err(format!("{key}: {e}")))?;
                c.insert_json5(key, &json)
                    .map_err(|e| cfg_err(format!("{key} = {json}: {e}")))?;
            }
        }
        Ok(c)
    }
}

/// An open session and the id counter its ROS 2 entities share (rmw_zenoh numbers nodes and
/// their endpoints from one counter per session).
#[derive(Debug, Clone)]
pub struct Ros2Session {
    session: zenoh::Session,
    ids: Arc<AtomicUsize>,
}

impl Ros2Session {
    /// Opens the session.
    pub async fn open(opts: &ZenohOptions) -> Result<Self, Ros2Error> {
        let session = zenoh::open(opts.config()?)
            .await
            .map_err(|e| Ros2Error::Zenoh {
                what: "open the Zenoh session",
                why: e.to_string(),
            })?;
        Ok(Self {
            session,
            ids: Arc::new(AtomicUsize::new(0)),
        })
    }

    /// The Zenoh session.
    pub fn zenoh(&self) -> &zenoh::Session {
        &self.session
    }

    /// The session id as rmw_zenoh writes it in tokens.
    pub fn zid(&self) -> String {
        self.session.zid().to_string()
    }

    /// The next node or entity id.
    pub fn next_id(&self) -> usize {
        self.ids.fetch_add(1, Ordering::Relaxed)
    }

    /// Closes the session.
    pub async fn close(&self) {
        if let Err(e) = self.session.close().await {
            tracing::debug!(error = %e, "closing the Zenoh session");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_rmw_zenohs() {
        let c = ZenohOptions::default().config().unwrap();
        let get = |k: &str| c.get_json(k).unwrap();
        assert_eq!(get("mode"), "\"peer\"");
        assert_eq!(get("scouting/multicast/enabled"), "false");
        assert_eq!(get("scouting/gossip/enabled"), "true");
        assert_eq!(get("connect/endpoints"), "[\"tcp/localhost:7447\"]");
        let c = ZenohOptions::loopback(&["tcp/127.0.0.1:0"], &["tcp/127.0.0.1:7000"])
            .config()
            .unwrap();
        assert_eq!(c.get_json("scouting/gossip/enabled").unwrap(), "false");
        assert_eq!(
            c.get_json("listen/endpoints").unwrap(),
            "[\"tcp/127.0.0.1:0\"]"
        );
        assert_eq!(
            c.get_json("connect/endpoints").unwrap(),
            "[\"tcp/127.0.0.1:7000\"]"
        );
    }
}
