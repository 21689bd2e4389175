//! Worlds shipped inside the crate (`sim/worlds/*.map`), so a binary finds them from any directory.
//!
//! They rebuild the thesis's test worlds (thesis-digest.md section 3) in ARIA map format:
//! * `world1`: 6 x 4 m room, robot 400 mm from the wall on its right, heading along it (pure
//!   right-wall following, 90 deg concave corners).
//! * `world2`: 7 x 5 m room, robot near the middle with no wall within 1 m on its right (find wall,
//!   then follow).
//! * `world3`: 10 x 8 m room with a thin partition on the south wall (going around its end is a
//!   180 deg convex corner) and a 2 x 2 m block on the east wall (two 90 deg convex corners); every
//!   passage is at least 3 m wide.
//! * `mapping-room`: 8 x 6 m room with an alcove, a chamfered corner and a box on a wall, for
//!   mapping while wall following (thesis figure 6.19).
//! * `box10m`: 10 x 10 m box centred on the origin with a 0.5 x 2 m block, robot at the origin.
//! * `warehouse`: a 40 x 30 m hall for fleets: five 16 m racks with 4.5 m aisles in its east
//!   half, an open floor with six pillars in its west half, robots starting on that floor
//!   (a thousand P3-DX fit).
//!
//! And one family that is not shipped but made on demand: `random:SEED` is the office world
//! [`generate::office`](super::generate::office) builds from `SEED` (any `u64`), the same on
//! every machine.

const WORLDS: [(&str, &str); 6] = [
    ("world1", include_str!("../../worlds/world1.map")),
    ("world2", include_str!("../../worlds/world2.map")),
    ("world3", include_str!("../../worlds/world3.map")),
    (
        "mapping-room",
        include_str!("../../worlds/mapping-room.map"),
    ),
    ("box10m", include_str!("../../worlds/box10m.map")),
    ("warehouse", include_str!("../../worlds/warehouse.map")),
];

/// The `.map` text of a bundled world, by name with or without the `.map` extension.
pub fn bundled(name: &str) -> Option<&'static str> {
    let name = name.strip_suffix(".map").unwrap_or(name);
    WORLDS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
}

/// Names accepted by [`bundled`].
pub fn bundled_names() -> impl Iterator<Item = &'static str> {
    WORLDS.iter().map(|(n, _)| *n)
}

/// What names a generated world: `random:SEED`.
pub const GENERATED_PREFIX: &str = "random:";

/// Whether `spec` names a world that is not a file: a bundled one or a generated one
/// (`random:...`, even with a bad seed, which [`resolve`] refuses).
pub fn is_built_in(spec: &str) -> bool {
    bundled(spec).is_some() || spec.starts_with(GENERATED_PREFIX)
}

/// A bundled world by name, a generated one (`random:SEED`), or else a map file by path;
/// returns the map and a label for messages (the name, or the path as given).
pub fn resolve(spec: &str) -> Result<(super::MapFile, String), super::MapError> {
    if let Some(seed) = spec.strip_prefix(GENERATED_PREFIX) {
        let seed = seed.parse::<u64>().map_err(|_| super::MapError::BadSeed {
            seed: seed.to_string(),
        })?;
        return Ok((super::generate::office(seed), spec.to_string()));
    }
    match bundled(spec) {
        Some(text) => Ok((super::MapFile::parse(text)?, spec.to_string())),
        None => Ok((super::MapFile::load(spec)?, spec.to_string())),
    }
}
