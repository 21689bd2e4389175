//! Parameter sets: `thesis` (the thesis program as written) and `fixed` (its mistakes
//! corrected and tuned for the realistic sonar), every parameter named, overridable from a
//! TOML file and from `name=value` pairs.
//!
//! Names are `behaviour.parameter`, e.g. `parallel.target_mm`, `avoid_front.latch_turn`. A
//! parameter file may start from a preset (`preset = "thesis"`) and then give any subset of
//! tables and keys; an unknown name is an error that lists the known ones.
//!
//! ```toml
//! preset = "fixed"
//! [parallel]
//! target_mm = 420
//! max_speed_mm_s = 150
//! ```
//!
//! # `fixed` versus `thesis`
//!
//! | parameter | thesis | fixed | why |
//! |---|---|---|---|
//! | `parallel.measure` | `sonar` | `body` | the thesis band is on the raw ranges of transducers 7/8, which sit 136 mm right of the centre, so it keeps the body 236–336 mm from the wall; everywhere else the thesis means distance from the body (polar − radius), and so does the band metric |
//! | `parallel.steering` | `thesis` | `heading` | fixed ±1–2° nudges every cycle oscillate through a 100 mm band; an absolute heading from the wall line plus an approach angle proportional to the error converges without overshoot and does not drift while the side transducers wait for their next echo (320 ms on the realistic sonar) |
//! | `parallel.band_high_mm` gap | `right == 450` does nothing | closed (heading steering has no gap) | the thesis's `>`/`<` conditions leave the band edge out |
//! | `avoid_front.signed_wall_angle` | `false` | `true` | the code takes \|s4 − s3\|, so a wall nearer on the right makes it turn 90 + \|z\| instead of 90 − \|z\| |
//! | `avoid_front.max_wall_angle_deg` | 90 | 35 | eq. 4.4 from two beams 20° apart is only trustworthy near head-on |
//! | `avoid_front.latch_turn` | `false` | `true` | asking for +90° every cycle spins the robot at its top rotational speed and overshoots when the front clears |
//! | `avoid_front.set_speed` / `turn_speed_mm_s` | no / – | yes / 0 | the thesis creeps forward at the follower's speed while turning, closing in on the wall it is avoiding |
//! | `avoid_front.obstacle_mm` | 400 | 430 | the turn starts one sonar update and a stop later than the reading: start it early enough to end 400 mm from the new wall |
//! | `turn_corner.mode` | `thesis` (−178° each cycle) | `arc` | a −178° HEAD every cycle spins in place and the corner condition flickers; an arc orbiting the corner point at the following distance keeps the wall |
//! | `find_wall.equal_tolerance_mm` | 0 | 30 | with sonar noise "front ≤ nearest" must allow a few cm |
//! | `find_wall.settle_s` | 0 | 1 | the thesis decides whether to search on the first SIP, before any echo has arrived |
//! | `turn_corner.wall_memory_s` etc. | – | see [`TurnCornerParams`] | the arc's own parameters; the thesis mode ignores them |
//!
//! | `follow.enabled` (and `parallel`, `turn_corner`, `avoid_front` off) | off | on | one follower for walls, corners of any angle and islands of any width ([`FollowParams`]): the thesis's line follower and corner action lose a free-standing block, a pillar or a chamfer before the corner action recognises it (box10m: 4 collisions in 4 seeds, band 9-73%) |
//!
//! `leave_island` ([`LeaveIslandParams`]) is off in both presets: wall following stays on the
//! wall it found. `p3d demo` turns it on for the `fixed` preset (`--no-explore` keeps it off),
//! and `--param leave_island.enabled=true` does on `p3d connect`: a right-wall follower
//! circles a free-standing obstacle for ever (box10m's demo mapped the block and glimpses of
//! the room, log-odds recall 0.797); after one clockwise circuit it turns away and heads for
//! another wall (recall 0.940). In the generated office worlds of `tests/controller_suite.rs`
//! it lowers the time in the band (the crossings count as following time away from any
//! wall: realistic median 85.0% to 83.4%), which is why plain wall following leaves it off.
//! On office worlds it was never looked at while it was written (the demo in random:20-39,
//! both sonar models) it left the maps as good as before (log-odds recall better in 5 worlds,
//! worse in 5, mean 0.781 against 0.785 on the realistic sonar) and brought the closest
//! approach down (44 mm against 145 mm at the least with MobileSim's sonar; no collision):
//! it pays where a room has free-standing obstacles in open floor, as box10m and warehouse.
//!
//! Stall recovery and bumpers are ARIA's stock actions with ARIA's defaults in both presets.
//! Both presets run the safety layer below every behaviour ([`SafetyParams`]: the body keeps
//! `safety.clearance_mm` from every echo it remembers, [`MemoryParams`]); it is not part of
//! the thesis, and `--param safety.enabled=false` runs the thesis exactly as written.

use std::fmt;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::behaviours::avoid_front::{AvoidFront, AvoidFrontParams};
use super::behaviours::avoid_side::{AvoidSide, AvoidSideParams};
use super::behaviours::bumpers::{Bumpers, BumpersParams};
use super::behaviours::find_wall::{FindWall, FindWallParams};
use super::behaviours::follow::{Follow, FollowParams};
use super::behaviours::leave_island::{LeaveIsland, LeaveIslandParams};
use super::behaviours::parallel::{Measure, Parallel, ParallelParams, Steering};
use super::behaviours::stall_recover::{StallRecover, StallRecoverParams};
use super::behaviours::turn_corner::{CornerMode, TurnCorner, TurnCornerParams};
use super::behaviours::Behaviour;
use super::memory::MemoryParams;
use super::safety::SafetyParams;

/// A named parameter set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// The thesis program's parameters and logic, mistakes included.
    Thesis,
    /// Mistakes corrected, tuned for the realistic sonar (the default).
    #[default]
    Fixed,
}

impl Preset {
    /// By name.
    pub fn parse(name: &str) -> Result<Self, ParamsError> {
        match name {
            "thesis" => Ok(Self::Thesis),
            "fixed" => Ok(Self::Fixed),
            other => Err(ParamsError::UnknownPreset(other.to_string())),
        }
    }

    /// The name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Thesis => "thesis",
            Self::Fixed => "fixed",
        }
    }
}

impl fmt::Display for Preset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Every behaviour's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// The preset these started from (informational once overridden).
    pub preset: Preset,
    /// ARIA's stall recovery.
    pub stall_recover: StallRecoverParams,
    /// ARIA's bumpers.
    pub bumpers: BumpersParams,
    /// Concave corners.
    pub avoid_front: AvoidFrontParams,
    /// Convex corners.
    pub turn_corner: TurnCornerParams,
    /// Side clearance.
    pub avoid_side: AvoidSideParams,
    /// Right-wall following.
    pub parallel: ParallelParams,
    /// Wall search.
    pub find_wall: FindWallParams,
    /// Following the nearest echo on the right (the `fixed` preset's follower).
    pub follow: FollowParams,
    /// Leaving a free-standing obstacle after a circuit round it (the `fixed` preset).
    pub leave_island: LeaveIslandParams,
    /// The safety layer below every behaviour.
    pub safety: SafetyParams,
    /// The echo memory the follower and the safety layer use.
    pub memory: MemoryParams,
}

/// Why parameters could not be read or set.
#[derive(Debug, thiserror::Error)]
pub enum ParamsError {
    /// Not a preset name.
    #[error("unknown preset {0:?} (known: thesis, fixed)")]
    UnknownPreset(String),
    /// A name that no parameter has.
    #[error("unknown parameter {name:?}; known parameters: {known}")]
    UnknownName {
        /// The name given.
        name: String,
        /// Every valid name, comma-separated.
        known: String,
    },
    /// `--param` without `=`.
    #[error("--param {0:?}: expected name=value")]
    NotAssignment(String),
    /// A value of the wrong type.
    #[error("parameter {name}: {reason}")]
    BadValue {
        /// The parameter.
        name: String,
        /// What is wrong, as the TOML reader put it.
        reason: String,
    },
    /// The file is not TOML.
    #[error("{path}: {reason}")]
    BadFile {
        /// The file.
        path: String,
        /// The parser's message.
        reason: String,
    },
    /// The file cannot be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
}

impl Params {
    /// A preset's parameters.
    pub fn preset(p: Preset) -> Self {
        match p {
            Preset::Thesis => Self::thesis(),
            Preset::Fixed => Self::fixed(),
        }
    }

    /// The thesis program: its actions, constructor arguments and priorities (thesis
    /// appendix 1 `main`), ARIA's defaults for the stock actions.
    pub fn thesis() -> Self {
        Self {
            preset: Preset::Thesis,
            stall_recover: StallRecoverParams::aria(),
            bumpers: BumpersParams::aria(),
            avoid_front: AvoidFrontParams::thesis(),
            turn_corner: TurnCornerParams::thesis(),
            avoid_side: AvoidSideParams::thesis(),
            parallel: ParallelParams::thesis(),
            find_wall: FindWallParams::thesis(),
            follow: FollowParams::off(),
            leave_island: LeaveIslandParams::off(),
            safety: SafetyParams::default(),
            memory: MemoryParams::default(),
        }
    }

    /// The thesis with its mistakes corrected (see the module docs for each difference).
    pub fn fixed() -> Self {
        let mut p = Self::thesis();
        p.preset = Preset::Fixed;
        p.parallel.measure = Measure::Body;
        p.parallel.steering = Steering::Heading;
        p.avoid_front.signed_wall_angle = true;
        p.avoid_front.max_wall_angle_deg = 35.0;
        p.avoid_front.latch_turn = true;
        p.avoid_front.set_speed = true;
        p.avoid_front.turn_speed_mm_s = 0.0;
        p.avoid_front.obstacle_mm = 430.0;
        p.turn_corner.mode = CornerMode::Arc;
        p.find_wall.equal_tolerance_mm = 30.0;
        p.find_wall.settle_s = 1.0;
        // One follower for walls, corners of any angle and islands of any width.
        p.follow = FollowParams::default();
        // Off: wall following stays on the wall it found. Mapping runs (`p3d demo`) and
        // `--param leave_island.enabled=true` turn it on to explore.
        p.leave_island = LeaveIslandParams::off();
        p.parallel.enabled = false;
        p.turn_corner.enabled = false;
        p.avoid_front.enabled = false;
        p
    }

    /// The behaviours these parameters describe, each with its priority and whether it is
    /// enabled.
    pub fn behaviours(&self) -> Vec<(i32, bool, Box<dyn Behaviour>)> {
        fn entry(
            priority: i32,
            enabled: bool,
            b: impl Behaviour + 'static,
        ) -> (i32, bool, Box<dyn Behaviour>) {
            (priority, enabled, Box::new(b))
        }
        let p = self;
        vec![
            entry(
                p.stall_recover.priority,
                p.stall_recover.enabled,
                StallRecover::new(p.stall_recover.clone()),
            ),
            entry(
                p.bumpers.priority,
                p.bumpers.enabled,
                Bumpers::new(p.bumpers.clone()),
            ),
            entry(
                p.avoid_front.priority,
                p.avoid_front.enabled,
                AvoidFront::new(p.avoid_front.clone()),
            ),
            entry(
                p.turn_corner.priority,
                p.turn_corner.enabled,
                TurnCorner::new(p.turn_corner.clone()),
            ),
            entry(
                p.avoid_side.priority,
                p.avoid_side.enabled,
                AvoidSide::new(p.avoid_side.clone()),
            ),
            entry(
                p.parallel.priority,
                p.parallel.enabled,
                Parallel::new(p.parallel.clone()),
            ),
            entry(
                p.leave_island.priority,
                p.leave_island.enabled,
                LeaveIsland::new(p.leave_island.clone()),
            ),
            entry(
                p.follow.priority,
                p.follow.enabled,
                Follow::new(p.follow.clone()),
            ),
            entry(
                p.find_wall.priority,
                p.find_wall.enabled,
                FindWall::new(p.find_wall.clone()),
            ),
        ]
    }

    /// Every parameter name, `behaviour.parameter`, in order.
    pub fn names(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let Ok(toml::Value::Table(t)) = toml::Value::try_from(self) {
            for (k, v) in &t {
                match v {
                    toml::Value::Table(inner) => {
                        out.extend(inner.keys().map(|n| format!("{k}.{n}")));
                    }
                    _ => out.push(k.clone()),
                }
            }
        }
        out
    }

    /// The parameters as a TOML document (what `--param-file` accepts).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Reads a parameter file: its `preset` (else `base`; always `base` when `base_wins`,
    /// for an explicit `--preset`) overlaid with its other keys.
    pub fn from_file(path: &Path, base: Preset, base_wins: bool) -> Result<Self, ParamsError> {
        let body =
            crate::fsutil::read_text_io(path, crate::fsutil::MAX_TEXT_BYTES).map_err(|source| {
                ParamsError::Read {
                    path: path.display().to_string(),
                    source,
                }
            })?;
        Self::from_toml(&body, base, base_wins).map_err(|e| match e {
            ParamsError::BadFile { reason, .. } => ParamsError::BadFile {
                path: path.display().to_string(),
                reason,
            },
            other => other,
        })
    }

    /// [`Params::from_file`] on text.
    pub fn from_toml(text: &str, base: Preset, base_wins: bool) -> Result<Self, ParamsError> {
        let file: toml::Table =
            text.parse()
                .map_err(|e: toml::de::Error| ParamsError::BadFile {
                    path: "parameters".into(),
                    reason: e.to_string(),
                })?;
        let preset = match file.get("preset") {
            Some(toml::Value::String(s)) => {
                let p = Preset::parse(s)?;
                if base_wins {
                    base
                } else {
                    p
                }
            }
            Some(other) => {
                return Err(ParamsError::BadValue {
                    name: "preset".into(),
                    reason: format!("expected \"thesis\" or \"fixed\", got {other}"),
                })
            }
            None => base,
        };
        let mut p = Self::preset(preset);
        for (k, v) in &file {
            if k == "preset" {
                continue;
            }
            match v {
                toml::Value::Table(inner) => {
                    for (n, val) in inner {
                        p.set_value(&format!("{k}.{n}"), val.clone())?;
                    }
                }
                other => p.set_value(k, other.clone())?,
            }
        }
        Ok(p)
    }

    /// `--param name=value`: the value is read as TOML (`400`, `true`, `"arc"`, `[-30, 30]`);
    /// a bare word that is not TOML counts as a string (`mode=arc`).
    pub fn set(&mut self, assignment: &str) -> Result<(), ParamsError> {
        let (name, raw) = assignment
            .split_once('=')
            .ok_or_else(|| ParamsError::NotAssignment(assignment.to_string()))?;
        let (name, raw) = (name.trim(), raw.trim());
        let value = format!("v = {raw}")
            .parse::<toml::Table>()
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| toml::Value::String(raw.to_string()));
        self.set_value(name, value)
    }

    /// Sets one parameter by name.
    pub fn set_value(&mut self, name: &str, value: toml::Value) -> Result<(), ParamsError> {
        let unknown = || ParamsError::UnknownName {
            name: name.to_string(),
            known: self.names().join(", "),
        };
        let mut doc = toml::Value::try_from(&*self).map_err(|e| ParamsError::BadValue {
            name: name.to_string(),
            reason: e.to_string(),
        })?;
        let slot = match name.split_once('.') {
            Some((table, key)) => doc
                .get_mut(table)
                .and_then(|t| t.as_table_mut())
                .and_then(|t| t.get_mut(key)),
            None => doc.as_table_mut().and_then(|t| t.get_mut(name)),
        };
        let Some(slot) = slot else {
            return Err(unknown());
        };
        if slot.is_table() {
            return Err(unknown());
        }
        // NaN or infinity would reach `clamp` bounds and comparisons inside the behaviours
        // (a NaN bound panics, a NaN threshold never fires).
        if !all_finite(&value) {
            return Err(ParamsError::BadValue {
                name: name.to_string(),
                reason: format!("{value} is not a finite number"),
            });
        }
        // An integer where a float is expected is fine ("target_mm = 420").
        let value = match (&*slot, value) {
            (toml::Value::Float(_), toml::Value::Integer(i)) => toml::Value::Float(i as f64),
            (_, v) => v,
        };
        *slot = value;
        *self = doc
            .try_into()
            .map_err(|e: toml::de::Error| ParamsError::BadValue {
                name: name.to_string(),
                reason: e.message().to_string(),
            })?;
        Ok(())
    }
}

/// Whether every float in `v` (and in any array inside it) is finite.
fn all_finite(v: &toml::Value) -> bool {
    match v {
        toml::Value::Float(f) => f.is_finite(),
        toml::Value::Array(a) => a.iter().all(all_finite),
        toml::Value::Table(t) => t.values().all(all_finite),
        _ => true,
    }
}

impl Default for Params {
    fn default() -> Self {
        Self::fixed()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_differ_only_where_documented() {
        let t = Params::thesis();
        let f = Params::fixed();
        assert_eq!(t.stall_recover, f.stall_recover);
        assert_eq!(t.bumpers, f.bumpers);
        assert_eq!(t.avoid_side, f.avoid_side);
        assert_eq!(t.parallel.band_low_mm, f.parallel.band_low_mm);
        assert_eq!(t.parallel.priority, 85);
        assert_eq!(f.parallel.measure, Measure::Body);
        assert!(!t.avoid_front.signed_wall_angle && f.avoid_front.signed_wall_angle);
        let prio: Vec<i32> = t.behaviours().iter().map(|(p, _, _)| *p).collect();
        assert_eq!(prio, vec![100, 99, 98, 95, 88, 85, 92, 90, 70]);
        // The thesis runs its own followers; fixed runs `follow` (and `leave_island`)
        // instead of parallel, turn corner and avoid front, and both have the safety layer.
        let on = |p: &Params| -> Vec<bool> { p.behaviours().iter().map(|(_, e, _)| *e).collect() };
        assert_eq!(
            on(&t),
            vec![true, true, true, true, true, true, false, false, true]
        );
        assert_eq!(
            on(&f),
            vec![true, true, false, false, true, false, false, true, true]
        );
        assert!(t.safety.enabled && f.safety.enabled);
    }

    #[test]
    fn a_file_overlays_a_preset_and_integers_fill_floats() {
        let p = Params::from_toml(
            "preset = \"thesis\"\n[parallel]\ntarget_mm = 420\nmeasure = \"body\"\n",
            Preset::Fixed,
            false,
        )
        .unwrap();
        assert_eq!(p.preset, Preset::Thesis);
        assert_eq!(p.parallel.target_mm, 420.0);
        // An explicit preset wins over the file's.
        let q = Params::from_toml("preset = \"thesis\"\n", Preset::Fixed, true).unwrap();
        assert_eq!(q, Params::fixed());
        assert_eq!(p.parallel.measure, Measure::Body);
        assert_eq!(p.parallel.steering, Steering::Thesis);
        // No preset key: the base.
        let p = Params::from_toml("[find_wall]\nstop_mm = 500\n", Preset::Fixed, false).unwrap();
        assert_eq!(p.preset, Preset::Fixed);
        assert_eq!(p.find_wall.stop_mm, 500.0);
    }

    #[test]
    fn unknown_names_and_bad_values_are_clear_errors() {
        let e = Params::from_toml("[parallel]\ntraget_mm = 1\n", Preset::Fixed, false).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("unknown parameter \"parallel.traget_mm\""),
            "{msg}"
        );
        assert!(msg.contains("parallel.target_mm"), "{msg}");
        let e = Params::from_toml("[nope]\nx = 1\n", Preset::Fixed, false).unwrap_err();
        assert!(e.to_string().contains("\"nope.x\""));
        let e = Params::from_toml("preset = \"best\"\n", Preset::Fixed, false).unwrap_err();
        assert!(e.to_string().contains("unknown preset \"best\""));
        let e = Params::from_toml("[parallel\n", Preset::Fixed, false).unwrap_err();
        assert!(matches!(e, ParamsError::BadFile { .. }));
        let mut p = Params::fixed();
        let e = p.set("parallel.target_mm=far").unwrap_err();
        assert!(
            e.to_string().starts_with("parameter parallel.target_mm:"),
            "{e}"
        );
        let e = p.set("parallel").unwrap_err();
        assert!(matches!(e, ParamsError::NotAssignment(_)));
        for bad in ["nan", "inf", "-inf"] {
            let e = p
                .set(&format!("parallel.max_approach_deg={bad}"))
                .unwrap_err();
            assert!(e.to_string().contains("not a finite number"), "{e}");
        }
        let e = Params::from_toml("[parallel]\nmax_approach_deg = nan\n", Preset::Fixed, false)
            .unwrap_err();
        assert!(matches!(e, ParamsError::BadValue { .. }), "{e}");
        assert!(p.parallel.max_approach_deg.is_finite());
        let e = p.set("parallel=1").unwrap_err();
        assert!(
            matches!(e, ParamsError::UnknownName { .. }),
            "a table is not a parameter"
        );
    }

    #[test]
    fn cli_assignments() {
        let mut p = Params::fixed();
        p.set("parallel.max_speed_mm_s=150").unwrap();
        p.set("turn_corner.mode=thesis").unwrap();
        p.set("avoid_front.front_sector_deg = [-20, 20]").unwrap();
        p.set("stall_recover.enabled=false").unwrap();
        p.set("stall_recover.cycles_to_move=30").unwrap();
        assert_eq!(p.parallel.max_speed_mm_s, 150.0);
        assert_eq!(p.turn_corner.mode, CornerMode::Thesis);
        assert_eq!(p.avoid_front.front_sector_deg, [-20.0, 20.0]);
        assert!(!p.stall_recover.enabled);
        assert_eq!(p.stall_recover.cycles_to_move, 30);
    }

    #[test]
    fn the_toml_form_round_trips_and_lists_every_name() {
        let p = Params::fixed();
        let back = Params::from_toml(&p.to_toml(), Preset::Thesis, false).unwrap();
        assert_eq!(back, p);
        let names = p.names();
        assert!(names.contains(&"parallel.approach_gain_deg_per_mm".to_string()));
        assert!(names.contains(&"stall_recover.degrees_to_turn".to_string()));
        assert!(names.contains(&"preset".to_string()));
    }
}
