//! rmw_zenoh's names: data key expressions and liveliness tokens (sans-IO).
//!
//! Facts from rmw_zenoh_cpp (`docs/design.md`, `liveliness_utils.cpp`, `qos.cpp`, as in the
//! Jazzy release line, 0.2.x, and Rolling of 2025):
//!
//! * A topic or service is the key expression `<domain>/<fully qualified name without the
//!   leading slash>/<DDS type name>/<type hash>`, e.g.
//!   `0/robot1/chatter/std_msgs::msg::dds_::String_/RIHS01_df66…`. The DDS type name of
//!   `pkg/msg/Name` is `pkg::msg::dds_::Name_`.
//! * Every entity declares a liveliness token; a node's is
//!   `@ros2_lv/<domain>/<zid>/<node id>/<node id>/NN/<enclave>/<namespace>/<node name>`, and
//!   a publisher's (MP), subscription's (MS), service's (SS) or client's (SC) appends
//!   `/<topic>/<DDS type name>/<type hash>/<qos>` after the node name, with `<entity id>` in
//!   place of the second node id. Names are "mangled": every `/` becomes `%` (the root
//!   namespace and the empty enclave are `%`). `<zid>` is the Zenoh session id as Zenoh prints
//!   it; node and entity ids come from one counter per session.
//! * `<qos>` is `R:D:H,depth:deadline_s,deadline_ns:lifespan_s,lifespan_ns:L,lease_s,lease_ns`,
//!   each component left empty when it equals rmw_zenoh's default (RELIABLE, VOLATILE,
//!   KEEP_LAST, depth 42, infinite durations, AUTOMATIC): RosAria's `pose` (depth 1000) is
//!   `::,1000:,:,:,,`; a latched (TRANSIENT_LOCAL) topic of depth 1 is `:1:,1:,:,:,,`. The
//!   numbers are rmw's enums: reliability 1 reliable / 2 best effort; durability 1
//!   transient local / 2 volatile; history 1 keep last / 2 keep all.

use std::fmt::Write as _;

/// The entity kinds of a liveliness token.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EntityKind {
    /// `NN`.
    Node,
    /// `MP`.
    Publisher,
    /// `MS`.
    Subscription,
    /// `SS`.
    Service,
    /// `SC`.
    Client,
}

impl EntityKind {
    /// The two letters in the token.
    pub fn code(self) -> &'static str {
        match self {
            EntityKind::Node => "NN",
            EntityKind::Publisher => "MP",
            EntityKind::Subscription => "MS",
            EntityKind::Service => "SS",
            EntityKind::Client => "SC",
        }
    }
}

/// The QoS that p3d's entities use (the parts rmw_zenoh encodes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// RELIABLE (true) or BEST_EFFORT.
    pub reliable: bool,
    /// TRANSIENT_LOCAL (true, "latched") or VOLATILE.
    pub transient_local: bool,
    /// KEEP_LAST depth.
    pub depth: usize,
}

impl Qos {
    /// Reliable, volatile, keep last `depth` (ROS 2's default profile with another depth).
    pub const fn keep_last(depth: usize) -> Self {
        Self {
            reliable: true,
            transient_local: false,
            depth,
        }
    }
    /// Reliable, transient local, keep last `depth` (ROS 1's latched topics).
    pub const fn latched(depth: usize) -> Self {
        Self {
            reliable: true,
            transient_local: true,
            depth,
        }
    }
    /// rmw_zenoh's compact form.
    pub fn keyexpr(&self) -> String {
        let mut s = String::new();
        if !self.reliable {
            s.push('2');
        }
        s.push(':');
        if self.transient_local {
            s.push('1');
        }
        s.push_str(":,");
        if self.depth != 42 {
            let _ = write!(s, "{}", self.depth);
        }
        s.push_str(":,:,:,,");
        s
    }
}

/// `/` -> `%`.
pub fn mangle(name: &str) -> String {
    name.replace('/', "%")
}

/// `pkg/msg/Name` -> `pkg::msg::dds_::Name_` (None if not of that form).
pub fn dds_type_name(ros_type: &str) -> Option<String> {
    let mut parts = ros_type.split('/');
    let (pkg, kind, name) = (parts.next()?, parts.next()?, parts.next()?);
    if parts.next().is_some() || pkg.is_empty() || kind.is_empty() || name.is_empty() {
        return None;
    }
    Some(format!("{pkg}::{kind}::dds_::{name}_"))
}

/// A ROS 2 node as rmw_zenoh names it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeName {
    /// ROS domain id.
    pub domain: u32,
    /// Zenoh session id (as printed by Zenoh).
    pub zid: String,
    /// Node id within the session.
    pub node_id: usize,
    /// Namespace, `/` for the root or `/a/b`.
    pub namespace: String,
    /// Node name.
    pub name: String,
}

impl NodeName {
    /// The node for RosAria-style namespace `ns` (`RosAria`, `robot1`, `fleet/robot1`):
    /// the last segment is the node's name, the ones before it its namespace, and the
    /// topics are the node's private ones (`~/pose` = `/robot1/pose`), as RosAria's are.
    pub fn for_namespace(domain: u32, zid: String, node_id: usize, ns: &str) -> Self {
        let trimmed = ns.trim_matches('/');
        let (parent, name) = match trimmed.rsplit_once('/') {
            Some((p, n)) => (format!("/{p}"), n.to_owned()),
            None => ("/".to_owned(), trimmed.to_owned()),
        };
        Self {
            domain,
            zid,
            node_id,
            namespace: parent,
            name,
        }
    }

    /// Fully qualified name of the node's private topic `~/topic` (or `topic` itself when
    /// it starts with `/`).
    pub fn resolve(&self, topic: &str) -> String {
        if topic.starts_with('/') {
            return topic.to_owned();
        }
        let base = if self.namespace == "/" {
            String::new()
        } else {
            self.namespace.clone()
        };
        format!("{base}/{}/{topic}", self.name)
    }

    fn prefix(&self, entity_id: usize, kind: EntityKind) -> String {
        format!(
            "@ros2_lv/{}/{}/{}/{}/{}/%/{}/{}",
            self.domain,
            self.zid,
            self.node_id,
            entity_id,
            kind.code(),
            mangle(&self.namespace),
            mangle(&self.name)
        )
    }

    /// The node's own token.
    pub fn node_token(&self) -> String {
        self.prefix(self.node_id, EntityKind::Node)
    }

    /// The token of one of its endpoints.
    pub fn endpoint_token(&self, entity_id: usize, kind: EntityKind, ep: &Endpoint) -> String {
        format!(
            "{}/{}/{}/{}/{}",
            self.prefix(entity_id, kind),
            mangle(&ep.fq_name),
            ep.dds_type,
            ep.type_hash,
            ep.qos.keyexpr()
        )
    }
}

/// A topic or service of one node: what its key expression and token are made of.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Endpoint {
    /// ROS domain id.
    pub domain: u32,
    /// Fully qualified name (`/robot1/pose`).
    pub fq_name: String,
    /// DDS type name.
    pub dds_type: String,
    /// RIHS01 hash.
    pub type_hash: String,
    /// QoS.
    pub qos: Qos,
}

impl Endpoint {
    /// The data key expression.
    pub fn keyexpr(&self) -> String {
        format!(
            "{}/{}/{}/{}",
            self.domain,
            self.fq_name.trim_matches('/'),
            self.dds_type,
            self.type_hash
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STRING_HASH: &str =
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18";

    #[test]
    fn the_design_documents_examples() {
        // rmw_zenoh docs/design.md: talker's publisher on chatter, domain 2, depth 7.
        let talker =
            NodeName::for_namespace(2, "8b20917502ee955ac4476e0266340d5c".into(), 0, "talker");
        assert_eq!(talker.namespace, "/");
        assert_eq!(
            talker.node_token(),
            "@ros2_lv/2/8b20917502ee955ac4476e0266340d5c/0/0/NN/%/%/talker"
        );
        let chatter = Endpoint {
            domain: 2,
            fq_name: "/chatter".into(),
            dds_type: dds_type_name("std_msgs/msg/String").unwrap(),
            type_hash: STRING_HASH.into(),
            qos: Qos::keep_last(7),
        };
        assert_eq!(
            talker.endpoint_token(10, EntityKind::Publisher, &chatter),
            format!("@ros2_lv/2/8b20917502ee955ac4476e0266340d5c/0/10/MP/%/%/talker/%chatter/std_msgs::msg::dds_::String_/{STRING_HASH}/::,7:,:,:,,")
        );
        let ns_chatter = Endpoint {
            domain: 0,
            fq_name: "/robot1/chatter".into(),
            ..chatter
        };
        assert_eq!(
            ns_chatter.keyexpr(),
            format!("0/robot1/chatter/std_msgs::msg::dds_::String_/{STRING_HASH}")
        );
    }

    #[test]
    fn qos_strings() {
        assert_eq!(Qos::keep_last(42).keyexpr(), "::,:,:,:,,");
        assert_eq!(Qos::keep_last(1000).keyexpr(), "::,1000:,:,:,,");
        assert_eq!(Qos::latched(1).keyexpr(), ":1:,1:,:,:,,");
        let be = Qos {
            reliable: false,
            ..Qos::keep_last(5)
        };
        assert_eq!(be.keyexpr(), "2::,5:,:,:,,");
    }

    #[test]
    fn rosaria_namespaces() {
        let n = NodeName::for_namespace(0, "z".into(), 3, "RosAria");
        assert_eq!((n.namespace.as_str(), n.name.as_str()), ("/", "RosAria"));
        assert_eq!(n.resolve("pose"), "/RosAria/pose");
        assert_eq!(n.resolve("/tf"), "/tf");
        let n = NodeName::for_namespace(0, "z".into(), 3, "/fleet/robot7/");
        assert_eq!(
            (n.namespace.as_str(), n.name.as_str()),
            ("/fleet", "robot7")
        );
        assert_eq!(n.resolve("cmd_vel"), "/fleet/robot7/cmd_vel");
        assert_eq!(n.node_token(), "@ros2_lv/0/z/3/3/NN/%/%fleet/robot7");
        assert_eq!(
            dds_type_name("std_srvs/srv/Empty").unwrap(),
            "std_srvs::srv::dds_::Empty_"
        );
        assert_eq!(dds_type_name("bad"), None);
    }
}
