//! What the stream says about the sonar that produced it: which sensor model reads it
//! (`--sonar-model auto`) and which transducer arrays the robot has.
//!
//! * A real robot's sonar is a beam: the echo is the nearest surface anywhere in a 30° cone.
//! * MobileSim and AMRISim trace one ray per transducer along its axis.
//! * `p3d sim` answers as "MobileSim" (so ARIA treats it as a simulator) but by default runs a
//!   beam-like sonar; it says which in its SIMINFO reply (a sonar device of type `sonar/beam`
//!   or `sonar/ray`), which ARIA does not read. The client asks every simulator for SIMINFO
//!   right after connecting, so the answer is in every recording it makes.
//!
//! So `auto` reads a robot that is not a simulator (SYNC2 name other than MobileSim/AMRISim
//! and CONFIG serial number other than "SIM") with the beam model, and a simulator with the
//! ray model unless its SIMINFO announces a beam. A stream that starts without identifying
//! the robot is read as a real robot's.
//!
//! The arrays come from CONFIG (FRONT_SONAR, REAR_SONAR); without a CONFIG both are assumed
//! present, and a transducer that never reports simply contributes nothing.

use p3d_protocol::packet::{ConfigPacket, RobotId, SimInfo};
use serde::Serialize;

use crate::mapping::SonarModelKind;

/// `--sonar-model`: how sonar readings are interpreted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum SonarModelChoice {
    /// From the robot's identity: ray for MobileSim/AMRISim (and `p3d sim --sonar
    /// mobilesim`), beam for a real robot and for `p3d sim`'s realistic sonar.
    #[default]
    Auto,
    /// One ray per transducer along its axis.
    Ray,
    /// A 30° cone per transducer.
    Beam,
}

pub use p3d_protocol::packet::simulator::{SONAR_BEAM_DEVICE, SONAR_RAY_DEVICE};

/// Simulator names ARIA and p3d know (SYNC2 name).
const SIMULATOR_NAMES: [&str; 2] = ["MobileSim", "AMRISim"];

/// How many SIPs to hold back, waiting for a simulator's SIMINFO, before reading it with the
/// ray model (2 s: the client asks right after the handshake, the answer comes next cycle).
pub const SIMINFO_WAIT_SIPS: usize = 20;

/// The sonar as far as the stream has told.
#[derive(Debug, Clone)]
pub(super) struct SonarSource {
    choice: SonarModelChoice,
    simulator: bool,
    identified: bool,
    announced: Option<SonarModelKind>,
    /// FRONT_SONAR / REAR_SONAR from CONFIG (both assumed until a CONFIG says otherwise).
    pub front_array: bool,
    pub rear_array: bool,
    /// Whether a CONFIG told the arrays.
    pub arrays_from_config: bool,
}

impl SonarSource {
    pub(super) fn new(choice: SonarModelChoice) -> Self {
        Self {
            choice,
            simulator: false,
            identified: false,
            announced: None,
            front_array: true,
            rear_array: true,
            arrays_from_config: false,
        }
    }

    /// A new session starts (SYNC2 reply).
    pub(super) fn on_robot_id(&mut self, id: &RobotId) {
        self.simulator = SIMULATOR_NAMES.contains(&id.name.as_str());
        self.identified = true;
        self.announced = None;
        self.front_array = true;
        self.rear_array = true;
        self.arrays_from_config = false;
    }

    pub(super) fn on_config(&mut self, c: &ConfigPacket) {
        self.simulator |= c.serial_number == "SIM";
        self.identified = true;
        self.front_array = c.front_sonar != 0;
        self.rear_array = c.rear_sonar != 0;
        self.arrays_from_config = true;
    }

    pub(super) fn on_sim_info(&mut self, info: &SimInfo) {
        let announced = info.devices.iter().find_map(|d| match d.kind.as_str() {
            SONAR_BEAM_DEVICE => Some(SonarModelKind::Beam),
            SONAR_RAY_DEVICE => Some(SonarModelKind::Ray),
            _ => None,
        });
        // A simulator that does not say traces rays, as MobileSim does.
        self.announced = Some(announced.unwrap_or(SonarModelKind::Ray));
    }

    /// Fixes the model for the rest of the session.
    pub(super) fn settle(&mut self, kind: SonarModelKind) {
        if self.announced.is_none() {
            self.announced = Some(kind);
        }
    }

    /// The model to read readings with, or `None` while a simulator's SIMINFO may still come
    /// (`held` SIPs are already waiting for it).
    pub(super) fn kind(&self, held: usize) -> Option<SonarModelKind> {
        match self.choice {
            SonarModelChoice::Ray => Some(SonarModelKind::Ray),
            SonarModelChoice::Beam => Some(SonarModelKind::Beam),
            SonarModelChoice::Auto if !self.identified || !self.simulator => {
                Some(SonarModelKind::Beam)
            }
            SonarModelChoice::Auto => match self.announced {
                Some(k) => Some(k),
                None if held >= SIMINFO_WAIT_SIPS => Some(SonarModelKind::Ray),
                None => None,
            },
        }
    }

    /// Whether the robot has the transducer numbered `number` (0-7 front, 8-15 rear).
    pub(super) fn has_transducer(&self, number: u8) -> bool {
        if number < 8 {
            self.front_array
        } else {
            self.rear_array
        }
    }

    /// How many banks fire at once: one reading every fire period from each array the robot
    /// has (at least one: a robot whose CONFIG claims no sonar but sends readings has one).
    pub(super) fn banks(&self) -> usize {
        (usize::from(self.front_array) + usize::from(self.rear_array)).max(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use p3d_protocol::packet::SimDevice;

    fn id(name: &str) -> RobotId {
        RobotId {
            name: name.into(),
            class: "Pioneer".into(),
            subclass: "p3dx".into(),
        }
    }

    fn info(kind: &str) -> SimInfo {
        SimInfo {
            app_name: "MobileSim".into(),
            version: "x".into(),
            flags: 0,
            devices: vec![SimDevice {
                name: "sonar_1".into(),
                kind: kind.into(),
                index: 0,
                status: 1,
            }],
        }
    }

    #[test]
    fn auto_reads_robots_as_beams_and_simulators_as_rays_unless_told() {
        let mut s = SonarSource::new(SonarModelChoice::Auto);
        // Nothing known yet: a real robot.
        assert_eq!(s.kind(0), Some(SonarModelKind::Beam));
        s.on_robot_id(&id("Pioneer3"));
        assert_eq!(s.kind(0), Some(SonarModelKind::Beam));
        for name in ["MobileSim", "AMRISim"] {
            s.on_robot_id(&id(name));
            assert_eq!(s.kind(0), None, "{name}: waits for SIMINFO");
            assert_eq!(s.kind(SIMINFO_WAIT_SIPS), Some(SonarModelKind::Ray));
            s.on_sim_info(&info("sonar"));
            assert_eq!(s.kind(0), Some(SonarModelKind::Ray));
            s.on_sim_info(&info(SONAR_BEAM_DEVICE));
            assert_eq!(s.kind(0), Some(SonarModelKind::Beam));
        }
        // CONFIG serial "SIM" makes any name a simulator.
        s.on_robot_id(&id("robot7"));
        let cfg = ConfigPacket {
            serial_number: "SIM".into(),
            ..ConfigPacket::default()
        };
        s.on_config(&cfg);
        assert_eq!(s.kind(0), None);
        // Overrides win.
        assert_eq!(
            SonarSource::new(SonarModelChoice::Ray).kind(0),
            Some(SonarModelKind::Ray)
        );
        let mut b = SonarSource::new(SonarModelChoice::Beam);
        b.on_robot_id(&id("MobileSim"));
        assert_eq!(b.kind(0), Some(SonarModelKind::Beam));
    }

    #[test]
    fn arrays_come_from_config() {
        let mut s = SonarSource::new(SonarModelChoice::Auto);
        assert!(s.has_transducer(3) && s.has_transducer(12));
        assert_eq!(s.banks(), 2);
        let cfg = ConfigPacket {
            front_sonar: 1,
            rear_sonar: 0,
            ..ConfigPacket::default()
        };
        s.on_config(&cfg);
        assert!(s.has_transducer(7) && !s.has_transducer(8));
        assert_eq!(s.banks(), 1);
        assert!(s.arrays_from_config);
    }
}
