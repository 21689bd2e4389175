//! ROS 2 type hashes (REP-2011 "RIHS01"), computed from type descriptions written here.
//!
//! The facts, from rosidl's `rosidl_generator_type_description` (Jazzy/Rolling, 2024): a
//! type's hash is `RIHS01_` + the hex SHA-256 of the JSON text of its *full* type
//! description, `{"type_description": T, "referenced_type_descriptions": [R...]}`, where T
//! is `{"type_name": "pkg/msg/Name", "fields": [F...]}`, each field is `{"name": n, "type":
//! {"type_id": id, "capacity": c, "string_capacity": s, "nested_type_name": t}}` (the default
//! values are dropped before hashing), R are the descriptions of every type reachable from T,
//! each once, sorted by name, and the JSON is written with `", "` and `": "` separators, keys
//! in that order, ASCII only. Field type ids are those of `type_description_interfaces/
//! FieldType` (1 nested, 2-9 integers, 10 float, 11 double, 15 boolean, 17 string; +48 for a
//! fixed array, +96 a bounded sequence, +144 an unbounded one). Constants are not part of it.
//! An empty message holds rosidl's placeholder field `uint8 structure_needs_at_least_one_member`.
//! A service `pkg/srv/S` is a type with the fields `request_message`, `response_message` and
//! `event_message` (`S_Request`, `S_Response`, `S_Event`).
//!
//! `std_msgs/msg/String`, `geometry_msgs/msg/Twist`, `nav_msgs/msg/Odometry`,
//! `tf2_msgs/msg/TFMessage` and `sensor_msgs/msg/PointCloud2` are pinned by the tests to the
//! hashes Jazzy publishes (rmw_zenoh's design document gives the first; the others appear in
//! public captures of rmw_zenoh key expressions).

use sha2::{Digest, Sha256};

/// `type_description_interfaces/msg/FieldType` ids used here.
pub mod field_type {
    /// Another message.
    pub const NESTED: u8 = 1;
    /// `int8`.
    pub const INT8: u8 = 2;
    /// `uint8`.
    pub const UINT8: u8 = 3;
    /// `int32`.
    pub const INT32: u8 = 6;
    /// `uint32`.
    pub const UINT32: u8 = 7;
    /// `int64`.
    pub const INT64: u8 = 8;
    /// `float32`.
    pub const FLOAT: u8 = 10;
    /// `float64`.
    pub const DOUBLE: u8 = 11;
    /// `bool`.
    pub const BOOLEAN: u8 = 15;
    /// `string`.
    pub const STRING: u8 = 17;
    /// Offset of a fixed-size array of the element type.
    pub const ARRAY: u8 = 48;
    /// Offset of a bounded sequence.
    pub const BOUNDED_SEQUENCE: u8 = 96;
    /// Offset of an unbounded sequence.
    pub const SEQUENCE: u8 = 144;
}

use field_type as ft;

/// One field of a type description.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    /// Field name.
    pub name: &'static str,
    /// `FieldType` id.
    pub type_id: u8,
    /// Array size or sequence bound (0 otherwise).
    pub capacity: u64,
    /// Bound of a bounded string (0 otherwise).
    pub string_capacity: u64,
    /// `pkg/msg/Name` of a nested type ("" otherwise).
    pub nested_type_name: &'static str,
}

const fn f(name: &'static str, type_id: u8) -> Field {
    Field {
        name,
        type_id,
        capacity: 0,
        string_capacity: 0,
        nested_type_name: "",
    }
}

const fn nested(name: &'static str, type_name: &'static str) -> Field {
    Field {
        name,
        type_id: ft::NESTED,
        capacity: 0,
        string_capacity: 0,
        nested_type_name: type_name,
    }
}

const fn nested_seq(name: &'static str, type_name: &'static str) -> Field {
    Field {
        type_id: ft::NESTED + ft::SEQUENCE,
        ..nested(name, type_name)
    }
}

const fn with_capacity(mut field: Field, type_id: u8, capacity: u64) -> Field {
    field.type_id = type_id;
    field.capacity = capacity;
    field
}

/// One type's own description (its fields, not those of the types it uses).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TypeDescription {
    /// `pkg/msg/Name` (or `pkg/srv/Name`).
    pub type_name: &'static str,
    /// Fields in declaration order.
    pub fields: &'static [Field],
}

macro_rules! td {
    ($name:expr, [$($field:expr),* $(,)?]) => {
        TypeDescription { type_name: $name, fields: &[$($field),*] }
    };
}

/// Every type p3d publishes, subscribes or serves, and all they reference.
pub const TYPES: &[TypeDescription] = &[
    td!(
        "builtin_interfaces/msg/Time",
        [f("sec", ft::INT32), f("nanosec", ft::UINT32)]
    ),
    td!(
        "std_msgs/msg/Header",
        [
            nested("stamp", "builtin_interfaces/msg/Time"),
            f("frame_id", ft::STRING)
        ]
    ),
    td!("std_msgs/msg/String", [f("data", ft::STRING)]),
    td!("std_msgs/msg/Float64", [f("data", ft::DOUBLE)]),
    td!("std_msgs/msg/Bool", [f("data", ft::BOOLEAN)]),
    td!(
        "geometry_msgs/msg/Point",
        [f("x", ft::DOUBLE), f("y", ft::DOUBLE), f("z", ft::DOUBLE)]
    ),
    td!(
        "geometry_msgs/msg/Point32",
        [f("x", ft::FLOAT), f("y", ft::FLOAT), f("z", ft::FLOAT)]
    ),
    td!(
        "geometry_msgs/msg/Vector3",
        [f("x", ft::DOUBLE), f("y", ft::DOUBLE), f("z", ft::DOUBLE)]
    ),
    td!(
        "geometry_msgs/msg/Quaternion",
        [
            f("x", ft::DOUBLE),
            f("y", ft::DOUBLE),
            f("z", ft::DOUBLE),
            f("w", ft::DOUBLE)
        ]
    ),
    td!(
        "geometry_msgs/msg/Pose",
        [
            nested("position", "geometry_msgs/msg/Point"),
            nested("orientation", "geometry_msgs/msg/Quaternion")
        ]
    ),
    td!(
        "geometry_msgs/msg/PoseWithCovariance",
        [
            nested("pose", "geometry_msgs/msg/Pose"),
            with_capacity(f("covariance", 0), ft::DOUBLE + ft::ARRAY, 36),
        ]
    ),
    td!(
        "geometry_msgs/msg/Twist",
        [
            nested("linear", "geometry_msgs/msg/Vector3"),
            nested("angular", "geometry_msgs/msg/Vector3")
        ]
    ),
    td!(
        "geometry_msgs/msg/TwistWithCovariance",
        [
            nested("twist", "geometry_msgs/msg/Twist"),
            with_capacity(f("covariance", 0), ft::DOUBLE + ft::ARRAY, 36),
        ]
    ),
    td!(
        "geometry_msgs/msg/Transform",
        [
            nested("translation", "geometry_msgs/msg/Vector3"),
            nested("rotation", "geometry_msgs/msg/Quaternion")
        ]
    ),
    td!(
        "geometry_msgs/msg/TransformStamped",
        [
            nested("header", "std_msgs/msg/Header"),
            f("child_frame_id", ft::STRING),
            nested("transform", "geometry_msgs/msg/Transform"),
        ]
    ),
    td!(
        "tf2_msgs/msg/TFMessage",
        [nested_seq(
            "transforms",
            "geometry_msgs/msg/TransformStamped"
        )]
    ),
    td!(
        "nav_msgs/msg/Odometry",
        [
            nested("header", "std_msgs/msg/Header"),
            f("child_frame_id", ft::STRING),
            nested("pose", "geometry_msgs/msg/PoseWithCovariance"),
            nested("twist", "geometry_msgs/msg/TwistWithCovariance"),
        ]
    ),
    td!(
        "nav_msgs/msg/MapMetaData",
        [
            nested("map_load_time", "builtin_interfaces/msg/Time"),
            f("resolution", ft::FLOAT),
            f("width", ft::UINT32),
            f("height", ft::UINT32),
            nested("origin", "geometry_msgs/msg/Pose"),
        ]
    ),
    td!(
        "nav_msgs/msg/OccupancyGrid",
        [
            nested("header", "std_msgs/msg/Header"),
            nested("info", "nav_msgs/msg/MapMetaData"),
            f("data", ft::INT8 + ft::SEQUENCE),
        ]
    ),
    td!(
        "sensor_msgs/msg/ChannelFloat32",
        [f("name", ft::STRING), f("values", ft::FLOAT + ft::SEQUENCE)]
    ),
    td!(
        "sensor_msgs/msg/PointCloud",
        [
            nested("header", "std_msgs/msg/Header"),
            nested_seq("points", "geometry_msgs/msg/Point32"),
            nested_seq("channels", "sensor_msgs/msg/ChannelFloat32"),
        ]
    ),
    td!(
        "sensor_msgs/msg/PointField",
        [
            f("name", ft::STRING),
            f("offset", ft::UINT32),
            f("datatype", ft::UINT8),
            f("count", ft::UINT32)
        ]
    ),
    td!(
        "sensor_msgs/msg/PointCloud2",
        [
            nested("header", "std_msgs/msg/Header"),
            f("height", ft::UINT32),
            f("width", ft::UINT32),
            nested_seq("fields", "sensor_msgs/msg/PointField"),
            f("is_bigendian", ft::BOOLEAN),
            f("point_step", ft::UINT32),
            f("row_step", ft::UINT32),
            f("data", ft::UINT8 + ft::SEQUENCE),
            f("is_dense", ft::BOOLEAN),
        ]
    ),
    // RosAria's BumperState.msg (ROS 1 package `rosaria`), under the same package name so
    // that a ROS 2 `rosaria` package built from the same .msg has the same hash.
    td!(
        "rosaria/msg/BumperState",
        [
            nested("header", "std_msgs/msg/Header"),
            f("front_bumpers", ft::BOOLEAN + ft::SEQUENCE),
            f("rear_bumpers", ft::BOOLEAN + ft::SEQUENCE),
        ]
    ),
    td!(
        "service_msgs/msg/ServiceEventInfo",
        [
            f("event_type", ft::UINT8),
            nested("stamp", "builtin_interfaces/msg/Time"),
            // `char[16]` in the .msg; ROS 2 maps `char` to uint8.
            with_capacity(f("client_gid", 0), ft::UINT8 + ft::ARRAY, 16),
            f("sequence_number", ft::INT64),
        ]
    ),
    td!(
        "std_srvs/srv/Empty",
        [
            nested("request_message", "std_srvs/srv/Empty_Request"),
            nested("response_message", "std_srvs/srv/Empty_Response"),
            nested("event_message", "std_srvs/srv/Empty_Event"),
        ]
    ),
    td!(
        "std_srvs/srv/Empty_Request",
        [f("structure_needs_at_least_one_member", ft::UINT8)]
    ),
    td!(
        "std_srvs/srv/Empty_Response",
        [f("structure_needs_at_least_one_member", ft::UINT8)]
    ),
    td!(
        "std_srvs/srv/Empty_Event",
        [
            nested("info", "service_msgs/msg/ServiceEventInfo"),
            with_capacity(
                nested("request", "std_srvs/srv/Empty_Request"),
                ft::NESTED + ft::BOUNDED_SEQUENCE,
                1
            ),
            with_capacity(
                nested("response", "std_srvs/srv/Empty_Response"),
                ft::NESTED + ft::BOUNDED_SEQUENCE,
                1
            ),
        ]
    ),
];

/// The description of a type known here.
pub fn description(type_name: &str) -> Option<&'static TypeDescription> {
    TYPES.iter().find(|t| t.type_name == type_name)
}

fn push_json_str(out: &mut String, s: &str) {
    // Type and field names are ASCII identifiers and slashes; escape anyway, as json.dumps.
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 || (c as u32) > 0x7e => {
                out.push_str(&format!("\\u{:04x}", c as u32));
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

fn push_individual(out: &mut String, t: &TypeDescription) {
    out.push_str("{\"type_name\": ");
    push_json_str(out, t.type_name);
    out.push_str(", \"fields\": [");
    for (i, fld) in t.fields.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        out.push_str("{\"name\": ");
        push_json_str(out, fld.name);
        out.push_str(&format!(
            ", \"type\": {{\"type_id\": {}, \"capacity\": {}, \"string_capacity\": {}, \"nested_type_name\": ",
            fld.type_id, fld.capacity, fld.string_capacity
        ));
        push_json_str(out, fld.nested_type_name);
        out.push_str("}}");
    }
    out.push_str("]}");
}

/// A type name unknown here (a missing nested description is a bug in [`TYPES`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("no type description for `{0}`")]
pub struct UnknownType(pub String);

/// The hashed JSON text of a type's full description (what RIHS01 hashes).
pub fn hashable_json(type_name: &str) -> Result<String, UnknownType> {
    let top = description(type_name).ok_or_else(|| UnknownType(type_name.to_owned()))?;
    let mut refs: Vec<&'static str> = Vec::new();
    let mut queue: Vec<&'static str> = top
        .fields
        .iter()
        .filter(|x| !x.nested_type_name.is_empty())
        .map(|x| x.nested_type_name)
        .collect();
    while let Some(name) = queue.pop() {
        if refs.contains(&name) {
            continue;
        }
        let d = description(name).ok_or_else(|| UnknownType(name.to_owned()))?;
        refs.push(name);
        queue.extend(
            d.fields
                .iter()
                .filter(|x| !x.nested_type_name.is_empty())
                .map(|x| x.nested_type_name),
        );
    }
    refs.sort_unstable();
    let mut out = String::with_capacity(1024);
    out.push_str("{\"type_description\": ");
    push_individual(&mut out, top);
    out.push_str(", \"referenced_type_descriptions\": [");
    for (i, name) in refs.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        let d = description(name).ok_or_else(|| UnknownType((*name).to_owned()))?;
        push_individual(&mut out, d);
    }
    out.push_str("]}");
    Ok(out)
}

/// `RIHS01_<sha256 hex>` of a type known here.
pub fn type_hash(type_name: &str) -> Result<String, UnknownType> {
    let json = hashable_json(type_name)?;
    let digest = Sha256::digest(json.as_bytes());
    let mut s = String::with_capacity(7 + 64);
    s.push_str("RIHS01_");
    for b in digest {
        s.push_str(&format!("{b:02x}"));
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn string_matches_the_hash_in_rmw_zenohs_design_document() {
        assert_eq!(
            hashable_json("std_msgs/msg/String").unwrap(),
            r#"{"type_description": {"type_name": "std_msgs/msg/String", "fields": [{"name": "data", "type": {"type_id": 17, "capacity": 0, "string_capacity": 0, "nested_type_name": ""}}]}, "referenced_type_descriptions": []}"#
        );
        assert_eq!(
            type_hash("std_msgs/msg/String").unwrap(),
            "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
        );
    }

    #[test]
    fn nested_types_match_published_jazzy_hashes() {
        for (name, want) in [
            (
                "geometry_msgs/msg/Twist",
                "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a",
            ),
            (
                "nav_msgs/msg/Odometry",
                "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
            ),
            (
                "tf2_msgs/msg/TFMessage",
                "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
            ),
            (
                "sensor_msgs/msg/PointCloud2",
                "RIHS01_9198cabf7da3796ae6fe19c4cb3bdd3525492988c70522628af5daa124bae2b5",
            ),
        ] {
            assert_eq!(type_hash(name).unwrap(), want, "{name}");
        }
    }

    #[test]
    fn other_types_match_rosbags_jazzy_typestore() {
        // Computed by the pure-Python `rosbags` (0.11, Stores.ROS2_JAZZY), an implementation
        // independent of rosidl's and of this one. (Not ServiceEventInfo: rosbags hashes its
        // `char[16] client_gid` as a char array, where rosidl_adapter turns .msg `char` into
        // uint8 first; p3d follows rosidl.)
        for (name, want) in [
            (
                "sensor_msgs/msg/PointCloud",
                "RIHS01_614593df71d3c2b9bd4604a71b750fd218f0d65c045ea988b713719455a65b3b",
            ),
            (
                "nav_msgs/msg/OccupancyGrid",
                "RIHS01_8d348150c12913a31ee0ec170fbf25089e4745d17035792a1ba94d6f0bc0cfc7",
            ),
            (
                "std_msgs/msg/Float64",
                "RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a",
            ),
            (
                "std_msgs/msg/Bool",
                "RIHS01_feb91e995ff9ebd09c0cb3d2aed18b11077585839fb5db80193b62d74528f6c9",
            ),
            (
                "std_msgs/msg/Header",
                "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01",
            ),
        ] {
            assert_eq!(type_hash(name).unwrap(), want, "{name}");
        }
    }

    #[test]
    fn every_type_resolves_and_references_are_sorted_once() {
        for t in TYPES {
            assert!(type_hash(t.type_name).is_ok(), "{}", t.type_name);
        }
        let j = hashable_json("nav_msgs/msg/Odometry").unwrap();
        let order = [
            "\"builtin_interfaces/msg/Time\"",
            "\"geometry_msgs/msg/Point\"",
            "\"geometry_msgs/msg/Pose\"",
            "\"geometry_msgs/msg/PoseWithCovariance\"",
        ];
        let at: Vec<usize> = order
            .iter()
            .map(|n| j.find(&format!("{{\"type_name\": {n}")).unwrap())
            .collect();
        assert!(at.windows(2).all(|w| w[0] < w[1]), "{j}");
        assert_eq!(
            j.matches("{\"type_name\": \"std_msgs/msg/Header\"").count(),
            1
        );
        assert!(matches!(type_hash("nope/msg/X"), Err(UnknownType(_))));
    }
}
