//! Simulated sonar, two models (`--sonar`).
//!
//! * [`SonarModel::MobileSim`]: parity with MobileSim 0.9.8 (protocol.md §7.4): one ray on
//!   each transducer's axis, all 16 readings in every SIP, uniform ±0.25 mm noise, exactly
//!   5000 mm when nothing is hit, readings below 100 mm clamped up to 100 mm.
//! * [`SonarModel::Realistic`] (default): what a P3-DX's sonar actually does, with the
//!   parameters of [`RealisticSonar`]:
//!   - firing timing: two banks (front 0–7, rear 8–15) fire one transducer each every
//!     `fire_period` (40 ms), in order, so each SIP carries only the readings taken since the
//!     previous SIP (about five), each taken at its own instant and robot pose;
//!   - a beam of `half_beam` (15°) whose echo is the nearest surface anywhere in the cone;
//!   - specular reflection: a smooth surface seen more than `specular_limit` (27°) off its
//!     normal reflects the pulse away and there is no echo (the reading is max range);
//!   - range noise growing with range: Gaussian with σ = `noise_base` + `noise_per_mm` × r;
//!   - a minimum range (`min_range`, 100 mm): closer surfaces read as the minimum (the
//!     transducer is still ringing);
//!   - multipath: a pulse that met a smooth surface at a glancing angle (no direct echo) may
//!     travel on, mirrored, to another surface and come back along the same way, so the
//!     reading is the length of that path, longer than the distance to the wall it faced
//!     (`multipath_probability` of those readings, 0.5). A real P3-DX recording showed such
//!     echoes without counting them; at 0.5, about 8% of the echoes of a 10-minute wall
//!     following in mapping-room are multipath (measured against the world's geometry);
//!   - a fixed-range artefact: `artefact_probability` (5%) of firings read exactly
//!     `artefact_range` (2,465 mm) whatever is in front. A real P3-DX recording (RosAria, a
//!     2.3 m corridor and back) had 12% of its echoes under 3 m at exactly 2,465 mm, from
//!     every transducer and pose; at 5% per firing, 10-11% of the echoes under 3 m of
//!     `p3d demo` in world1 and mapping-room are artefacts (20% in box10m, where less is
//!     near), and 6-20% in `realistic_phenomena_have_their_measured_shares`.
//!
//!   - edges and corners: where the nearest point in the cone is a wall's end or a corner,
//!     the pulse is scattered back whatever the incidence (up to `edge_max_range`, 3 m), so
//!     door jambs, pillar corners and block corners are heard when met obliquely; without
//!     this a smooth wall's end met edge-on was silent up to contact.
//!
//! [`RealisticSonar::ideal`] (`--sonar textbook`) is the model without the last three.
//!
//! Which arrays fire comes from the robot model: with the front array only (REAR_SONAR 0,
//! `p3d sim --no-rear-sonar`) one transducer fires every 40 ms, as on such a robot.

use std::sync::Arc;

use arrayvec::ArrayVec;
use nalgebra::{Isometry2, Point2, UnitComplex};
use p3d_protocol::packet::sip::MAX_SONAR_PER_SIP;
use rand::Rng;
use rand_distr::{Distribution, Normal};

use crate::fleet::Obstacles;
use crate::world::{Beam, Segment, Surface};
use p3d_protocol::packet::SonarReading;
use p3d_protocol::params::SonarUnit;

/// A firing this close after the step's end is due in that step (the clock's rounding).
const DUE_SLACK_S: f64 = 1e-9;

/// Parameters of the realistic model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RealisticSonar {
    /// Half the beam width, rad.
    pub half_beam: f64,
    /// Maximum range, mm; also the value of a reading with no echo.
    pub max_range: f64,
    /// Minimum range, mm.
    pub min_range: f64,
    /// Incidence beyond which a smooth surface gives no echo, rad.
    pub specular_limit: f64,
    /// Noise σ at zero range, mm.
    pub noise_base: f64,
    /// Additional noise σ per mm of range.
    pub noise_per_mm: f64,
    /// Time between two firings of one bank, s.
    pub fire_period: f64,
    /// Share of glancing smooth-surface hits whose pulse comes back by a mirrored path.
    pub multipath_probability: f64,
    /// Share of firings that read [`Self::artefact_range`].
    pub artefact_probability: f64,
    /// The artefact's fixed range, mm.
    pub artefact_range: f64,
    /// Edges and corners echo whatever the incidence, up to this range, mm (0: never).
    /// When the nearest surface point in the cone is a segment's end (a wall's end, a door
    /// jamb, a pillar's or a block's corner, or the joint of a concave corner), the pulse is
    /// scattered back (an edge diffracts; a concave corner is a retro-reflector) instead of
    /// being mirrored away, so a smooth surface's end is heard even when it is met
    /// obliquely. Edge echoes are weak, hence the shorter range (3,000 mm, an estimate
    /// from the sonar literature, Kuc & Siegel 1987 and Leonard & Durrant-Whyte 1992, not
    /// a measurement of ours).
    pub edge_max_range: f64,
}

impl Default for RealisticSonar {
    fn default() -> Self {
        Self {
            half_beam: 15f64.to_radians(),
            max_range: 5000.0,
            min_range: 100.0,
            specular_limit: 27f64.to_radians(),
            noise_base: 2.0,
            noise_per_mm: 0.005,
            fire_period: 0.040,
            multipath_probability: 0.5,
            artefact_probability: 0.05,
            artefact_range: 2465.0,
            edge_max_range: 3000.0,
        }
    }
}

impl RealisticSonar {
    /// The model without the real sonar's multipath, artefact and edge readings (the
    /// textbook sonar: cone, specular loss, noise).
    pub fn ideal() -> Self {
        Self {
            multipath_probability: 0.0,
            artefact_probability: 0.0,
            edge_max_range: 0.0,
            ..Self::default()
        }
    }
}

/// The sonar model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SonarModel {
    /// MobileSim parity.
    MobileSim,
    /// The realistic model.
    Realistic(RealisticSonar),
}

/// MobileSim's sonar range limits and noise.
const MS_MAX: f64 = 5000.0;
const MS_MIN: f64 = 100.0;
const MS_NOISE: f64 = 0.5;

/// One transducer, with its mounting precomputed.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Transducer {
    number: u8,
    offset: Point2<f64>,
    axis: UnitComplex<f64>,
}

/// The transducers of a ring and the order each bank fires them in. The same for every
/// robot of a model: a fleet shares one ([`SonarRing::share_layout`]), so a thousand rings
/// firing read the same few cache lines, not a thousand scattered ones.
#[derive(Debug, Clone, PartialEq)]
pub struct SonarLayout {
    units: Vec<Transducer>,
    banks: [Vec<usize>; 2],
}

/// The sonar ring of one robot.
#[derive(Debug, Clone)]
pub struct SonarRing {
    model: SonarModel,
    layout: Arc<SonarLayout>,
    next_in_bank: [usize; 2],
    next_fire: f64,
    /// The newest unsent reading of each transducer, in the ring itself (no allocation per
    /// SIP); as many as one SIP carries, the rest dropped as the SIP would drop them.
    pending: ArrayVec<SonarReading, MAX_SONAR_PER_SIP>,
    beam: Beam,
}

impl SonarRing {
    /// A ring with the given transducers (numbers < 8 form the front bank, the rest the
    /// rear bank).
    pub fn new(model: SonarModel, units: &[SonarUnit]) -> Self {
        let units: Vec<Transducer> = units
            .iter()
            .map(|u| Transducer {
                number: u.number,
                offset: Point2::new(u.x_mm, u.y_mm),
                axis: UnitComplex::new(u.heading_deg.to_radians()),
            })
            .collect();
        let mut banks = [Vec::new(), Vec::new()];
        for (i, u) in units.iter().enumerate() {
            banks[usize::from(u.number >= 8)].push(i);
        }
        let beam = match model {
            SonarModel::MobileSim => Beam::new(0.0, MS_MAX),
            SonarModel::Realistic(p) => Beam::new(p.half_beam, p.max_range),
        };
        Self {
            model,
            layout: Arc::new(SonarLayout { units, banks }),
            next_in_bank: [0, 0],
            next_fire: 0.0,
            pending: ArrayVec::new(),
            beam,
        }
    }

    /// Uses an equal layout from `shared` if there is one, else adds this ring's to it.
    pub fn share_layout(&mut self, shared: &mut Vec<Arc<SonarLayout>>) {
        match shared.iter().find(|l| ***l == *self.layout) {
            Some(l) => self.layout = Arc::clone(l),
            None => shared.push(Arc::clone(&self.layout)),
        }
    }

    /// The model.
    pub fn model(&self) -> SonarModel {
        self.model
    }

    /// Starts firing again from the first transducer of each bank at time `t`, dropping
    /// readings not yet sent (sonar switched on, session start).
    pub fn reset(&mut self, t: f64) {
        self.next_in_bank = [0, 0];
        self.next_fire = t;
        self.pending.clear();
    }

    /// Whether a transducer fires between SIPs by time `t` ([`SonarRing::step`] has work).
    pub fn fires_by(&self, t: f64) -> bool {
        matches!(self.model, SonarModel::Realistic(_)) && self.next_fire <= t + DUE_SLACK_S
    }

    /// Fires the transducers due in `(t0, t1]` from the robot's true pose at `t1` (the step
    /// is short against the firing period). Only the realistic model fires between SIPs.
    pub fn step<R: Rng, O: Obstacles + ?Sized>(
        &mut self,
        t1: f64,
        pose: &Isometry2<f64>,
        world: &O,
        clear: f64,
        rng: &mut R,
    ) {
        let SonarModel::Realistic(p) = self.model else {
            return;
        };
        while self.next_fire <= t1 + DUE_SLACK_S {
            for bank in 0..2 {
                let Some(list) = self.layout.banks.get(bank) else {
                    continue;
                };
                if list.is_empty() {
                    continue;
                }
                let k = self.next_in_bank[bank] % list.len();
                self.next_in_bank[bank] = (k + 1) % list.len();
                if let Some(u) = list.get(k).and_then(|&i| self.layout.units.get(i)).copied() {
                    let range = self.realistic_reading(&p, &u, pose, world, clear, rng);
                    let reading = SonarReading {
                        number: u.number,
                        range_raw: range,
                    };
                    // Like the firmware, keep only the newest unsent reading of each
                    // transducer: with no SIP going out (before OPEN, after CLOSE) older
                    // ones are overwritten, so a SIP never carries more than one per disc.
                    match self.pending.iter_mut().find(|r| r.number == u.number) {
                        Some(old) => *old = reading,
                        // Full: more transducers than a SIP has room for; the SIP would
                        // leave this one out.
                        None => {
                            let _ = self.pending.try_push(reading);
                        }
                    }
                }
            }
            self.next_fire += p.fire_period;
        }
    }

    fn realistic_reading<R: Rng, O: Obstacles + ?Sized>(
        &self,
        p: &RealisticSonar,
        u: &Transducer,
        pose: &Isometry2<f64>,
        world: &O,
        clear: f64,
        rng: &mut R,
    ) -> u16 {
        // Draws in a fixed order whatever the outcome, so one phenomenon's setting does
        // not shift the others' random sequence.
        let artefact = rng.random_bool(p.artefact_probability.clamp(0.0, 1.0));
        let multipath = rng.random_bool(p.multipath_probability.clamp(0.0, 1.0));
        if artefact {
            return to_raw(p.artefact_range.clamp(p.min_range, p.max_range));
        }
        let origin = pose * u.offset;
        let heading = pose.rotation * u.axis;
        // The nearest wall or other robot in the beam.
        let Some(hit) = world.see_beam(origin, heading, &self.beam, clear) else {
            return to_raw(p.max_range);
        };
        let segment = Some(hit.segment);
        let smooth = hit.segment.surface == Surface::Smooth;
        // A glancing smooth surface mirrors the pulse away, unless the point met is an edge
        // or a corner, which scatters it back whatever the incidence.
        let mirrored = smooth
            && hit.incidence_angle > p.specular_limit
            && !(hit.distance <= p.edge_max_range && hit.edge);
        let distance = if mirrored {
            match segment.filter(|_| multipath) {
                Some(s) => match mirrored_path(world, origin, hit.point, &s, p.max_range, clear) {
                    Some(d) => d,
                    None => return to_raw(p.max_range),
                },
                None => return to_raw(p.max_range),
            }
        } else {
            hit.distance
        };
        let sigma = p.noise_base + p.noise_per_mm * distance;
        let noise = Normal::new(0.0, sigma)
            .map(|n| n.sample(rng))
            .unwrap_or(0.0);
        let r = (distance + noise).clamp(p.min_range, p.max_range);
        to_raw(r)
    }

    /// The readings for the SIP about to be sent. MobileSim's model computes all transducers
    /// now, from `pose`; the realistic model hands over what fired since the last SIP.
    pub fn take_for_sip<R: Rng, O: Obstacles + ?Sized>(
        &mut self,
        pose: &Isometry2<f64>,
        world: &O,
        clear: f64,
        rng: &mut R,
    ) -> ArrayVec<SonarReading, MAX_SONAR_PER_SIP> {
        match self.model {
            SonarModel::Realistic(_) => std::mem::take(&mut self.pending),
            // As many as a SIP has room for.
            SonarModel::MobileSim => self
                .layout
                .units
                .iter()
                .take(MAX_SONAR_PER_SIP)
                .map(|u| {
                    let origin = pose * u.offset;
                    let heading = pose.rotation * u.axis;
                    let range = match world.see_ray(origin, heading, MS_MAX, clear) {
                        Some(h) => {
                            let noise = rng.random_range(-0.5..=0.5) * MS_NOISE;
                            (h.distance + noise).clamp(MS_MIN, MS_MAX)
                        }
                        None => MS_MAX,
                    };
                    SonarReading {
                        number: u.number,
                        range_raw: to_raw(range),
                    }
                })
                .collect(),
        }
    }
}

/// The length of the path of a pulse from `origin` that met segment `s` at `hit` and went on
/// mirrored to the next surface (and back the same way): `|hit - origin|` plus the mirrored
/// ray's distance, if that is within `max_range`.
fn mirrored_path<O: Obstacles + ?Sized>(
    world: &O,
    origin: Point2<f64>,
    hit: Point2<f64>,
    s: &Segment,
    max_range: f64,
    clear: f64,
) -> Option<f64> {
    let d1 = (hit - origin).norm();
    let along = (s.b - s.a).try_normalize(1e-9)?;
    let incoming = (hit - origin).try_normalize(1e-9)?;
    let mirrored = along * (2.0 * incoming.dot(&along)) - incoming;
    // Start a millimetre off the wall so the ray does not hit the wall it left.
    let start = hit + mirrored;
    let heading = UnitComplex::new(mirrored.y.atan2(mirrored.x));
    // No body is nearer the origin than `clear`, so none nearer the wall than `clear - d1`.
    let second = world.see_ray(start, heading, max_range - d1, (clear - d1 - 1.0).max(0.0))?;
    let total = d1 + 1.0 + second.distance;
    (total < max_range).then_some(total)
}

fn to_raw(mm: f64) -> u16 {
    mm.round().clamp(0.0, f64::from(u16::MAX)) as u16
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::World;
    use nalgebra::{Isometry2, Vector2};
    use p3d_protocol::params::RobotParams;
    use rand::SeedableRng;

    fn wall_world(x: f64, surface: Surface) -> World {
        // A long wall across the x axis at distance `x`.
        World::from_segments(
            vec![Segment {
                a: Point2::new(x, -5000.0),
                b: Point2::new(x, 5000.0),
                surface,
            }],
            Isometry2::identity(),
        )
    }

    fn rng() -> rand_pcg::Pcg64 {
        rand_pcg::Pcg64::seed_from_u64(7)
    }

    fn one_unit(heading_deg: f64) -> Vec<SonarUnit> {
        vec![SonarUnit {
            number: 3,
            x_mm: 0.0,
            y_mm: 0.0,
            heading_deg,
        }]
    }

    #[test]
    fn mobilesim_model_sends_every_transducer_every_sip() {
        let params = RobotParams::p3dx();
        let mut ring = SonarRing::new(SonarModel::MobileSim, &params.sonar);
        let w = wall_world(2000.0, Surface::Smooth);
        let r = ring.take_for_sip(&Isometry2::identity(), &w, 0.0, &mut rng());
        assert_eq!(r.len(), 16);
        // Sonar 3 at x = 166 pointing 10° left: 1834 / cos(10°).
        let s3 = r.iter().find(|s| s.number == 3).unwrap();
        let expected = (2000.0 - 166.0) / 10f64.to_radians().cos();
        assert!((f64::from(s3.range_raw) - expected).abs() <= 1.0, "{s3:?}");
        // Rear sonar see nothing: exactly max range.
        assert!(r
            .iter()
            .filter(|s| s.number >= 8)
            .all(|s| s.range_raw == 5000));
    }

    #[test]
    fn cone_sees_the_nearest_surface_off_axis() {
        // A wall 1000 mm away whose nearest point is 12° off the axis: a ray on the axis
        // misses it, the cone does not.
        let w = World::from_segments(
            vec![Segment {
                a: Point2::new(1000.0, 150.0),
                b: Point2::new(1000.0, 400.0),
                surface: Surface::Rough,
            }],
            Isometry2::identity(),
        );
        let p = RealisticSonar {
            noise_base: 0.0,
            noise_per_mm: 0.0,
            ..RealisticSonar::ideal()
        };
        let mut ring = SonarRing::new(SonarModel::Realistic(p), &one_unit(0.0));
        ring.step(0.0, &Isometry2::identity(), &w, 0.0, &mut rng());
        let r = ring.take_for_sip(&Isometry2::identity(), &w, 0.0, &mut rng());
        assert_eq!(r.len(), 1);
        let expected = (1000.0f64.powi(2) + 150.0f64.powi(2)).sqrt();
        assert!((f64::from(r[0].range_raw) - expected).abs() <= 1.0, "{r:?}");
        let mut ms = SonarRing::new(SonarModel::MobileSim, &one_unit(0.0));
        let r = ms.take_for_sip(&Isometry2::identity(), &w, 0.0, &mut rng());
        assert_eq!(r[0].range_raw, 5000);
    }

    #[test]
    fn specular_dropout_on_smooth_walls_only() {
        let p = RealisticSonar {
            noise_base: 0.0,
            noise_per_mm: 0.0,
            ..RealisticSonar::ideal()
        };
        // The nearest point of the wall inside the cone is seen at (heading − 15°) from the
        // wall's normal, so a smooth wall goes silent beyond 15° + 27° = 42°.
        for (heading, smooth_echo) in [
            (0.0, true),
            (20.0, true),
            (40.0, true),
            (45.0, false),
            (60.0, false),
        ] {
            for surface in [Surface::Smooth, Surface::Rough] {
                let w = wall_world(1500.0, surface);
                let mut ring = SonarRing::new(SonarModel::Realistic(p), &one_unit(heading));
                ring.step(0.0, &Isometry2::identity(), &w, 0.0, &mut rng());
                let r = ring.take_for_sip(&Isometry2::identity(), &w, 0.0, &mut rng())[0].range_raw;
                let echo = r < 5000;
                let want = smooth_echo || surface == Surface::Rough;
                assert_eq!(echo, want, "heading {heading} {surface:?}: {r}");
            }
        }
    }

    /// One firing of a unit at the origin pointing along +x, without noise or the random
    /// phenomena: the raw range.
    fn fire_once(p: RealisticSonar, w: &World) -> u16 {
        let p = RealisticSonar {
            noise_base: 0.0,
            noise_per_mm: 0.0,
            multipath_probability: 0.0,
            artefact_probability: 0.0,
            ..p
        };
        let mut ring = SonarRing::new(SonarModel::Realistic(p), &one_unit(0.0));
        ring.step(0.0, &Isometry2::identity(), w, 0.0, &mut rng());
        ring.take_for_sip(&Isometry2::identity(), w, 0.0, &mut rng())[0].range_raw
    }

    #[test]
    fn edges_and_corners_echo_at_any_incidence_but_joints_of_a_wall_do_not() {
        // A smooth wall running away from the beam at 60° to its axis, ending 1000 mm ahead:
        // its nearest point in the cone is its end, met 60° off its normal.
        let end = Point2::new(1000.0, 0.0);
        let far = end + Vector2::new(60f64.to_radians().cos(), 60f64.to_radians().sin()) * 2000.0;
        let wall = |pieces: &[(Point2<f64>, Point2<f64>)]| {
            World::from_segments(
                pieces
                    .iter()
                    .map(|(a, b)| Segment {
                        a: *a,
                        b: *b,
                        surface: Surface::Smooth,
                    })
                    .collect(),
                Isometry2::identity(),
            )
        };
        let alone = wall(&[(end, far)]);
        let r = fire_once(RealisticSonar::default(), &alone);
        assert!(
            (f64::from(r) - 1000.0).abs() <= 1.0,
            "the wall's end echoes: {r}"
        );
        // The textbook sonar has no edges: silent.
        assert_eq!(fire_once(RealisticSonar::ideal(), &alone), 5000);
        // Beyond the edges' range, silent too.
        let shifted = wall(&[(end * 3.2, end * 3.2 + (far - end))]);
        assert_eq!(fire_once(RealisticSonar::default(), &shifted), 5000);
        // The same wall drawn in two collinear pieces: their joint is no edge, their far
        // ends are.
        let behind = end - (far - end);
        let w = wall(&[(behind, end), (end, far)]);
        assert!(!w.is_edge(0, end) && !w.is_edge(1, end));
        assert!(w.is_edge(0, behind) && w.is_edge(1, far));
        // A convex corner at the same place is an edge.
        let corner = wall(&[(end, far), (end, end + Vector2::new(0.0, -800.0))]);
        assert!(corner.is_edge(0, end) && corner.is_edge(1, end));
    }

    #[test]
    fn firing_order_and_timing() {
        let params = RobotParams::p3dx();
        let mut ring = SonarRing::new(
            SonarModel::Realistic(RealisticSonar::default()),
            &params.sonar,
        );
        let w = World::empty();
        let mut g = rng();
        ring.reset(0.0);
        let mut per_sip = Vec::new();
        let mut order = Vec::new();
        let mut t = 0.0;
        for sip in 1..=32 {
            while t < sip as f64 * 0.1 - 1e-9 {
                t += 0.01;
                ring.step(t, &Isometry2::identity(), &w, 0.0, &mut g);
            }
            let r = ring.take_for_sip(&Isometry2::identity(), &w, 0.0, &mut g);
            per_sip.push(r.len());
            order.extend(r.iter().map(|s| s.number));
        }
        // Two transducers every 40 ms: 5 per 100 ms on average.
        let total: usize = per_sip.iter().sum();
        assert_eq!(total, 2 * (3200 / 40 + 1));
        assert!(per_sip.iter().all(|n| (4..=6).contains(n)), "{per_sip:?}");
        // Banks fire in step: 0 and 8, then 1 and 9, …
        assert_eq!(&order[..6], &[0, 8, 1, 9, 2, 10]);
        assert_eq!(order[16], 0);
    }

    #[test]
    fn unsent_readings_are_overwritten_not_piled_up() {
        let params = RobotParams::p3dx();
        let mut ring = SonarRing::new(
            SonarModel::Realistic(RealisticSonar::default()),
            &params.sonar,
        );
        let w = World::empty();
        let mut g = rng();
        // A minute of firing with no SIP taken.
        for k in 1..=6000 {
            ring.step(k as f64 * 0.01, &Isometry2::identity(), &w, 0.0, &mut g);
        }
        let r = ring.take_for_sip(&Isometry2::identity(), &w, 0.0, &mut g);
        assert_eq!(r.len(), 16);
        let mut numbers: Vec<u8> = r.iter().map(|s| s.number).collect();
        numbers.sort();
        numbers.dedup();
        assert_eq!(numbers.len(), 16);
    }

    #[test]
    fn noise_grows_with_range_and_min_range_clamps() {
        let p = RealisticSonar::ideal();
        let spread = |x: f64| {
            let w = wall_world(x, Surface::Rough);
            let mut g = rng();
            let vals: Vec<f64> = (0..400)
                .map(|_| {
                    let mut ring = SonarRing::new(SonarModel::Realistic(p), &one_unit(0.0));
                    ring.step(0.0, &Isometry2::identity(), &w, 0.0, &mut g);
                    f64::from(
                        ring.take_for_sip(&Isometry2::identity(), &w, 0.0, &mut g)[0].range_raw,
                    )
                })
                .collect();
            let mean = vals.iter().sum::<f64>() / vals.len() as f64;
            (vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / vals.len() as f64).sqrt()
        };
        let near = spread(500.0);
        let far = spread(4000.0);
        assert!(far > 3.0 * near, "near {near} far {far}");
        let w = wall_world(40.0, Surface::Rough);
        let mut ring = SonarRing::new(SonarModel::Realistic(p), &one_unit(0.0));
        ring.step(
            0.0,
            &Isometry2::new(Vector2::zeros(), 0.0),
            &w,
            0.0,
            &mut rng(),
        );
        assert_eq!(
            ring.take_for_sip(&Isometry2::identity(), &w, 0.0, &mut rng())[0].range_raw,
            100
        );
    }

    #[test]
    fn glancing_pulses_come_back_by_the_mirrored_path() {
        // A smooth wall along y = -500 seen at 60° from its normal (silent without
        // multipath), and a rough wall across x = 3000 that the mirrored pulse meets.
        let w = World::from_segments(
            vec![
                Segment {
                    a: Point2::new(-5000.0, -500.0),
                    b: Point2::new(5000.0, -500.0),
                    surface: Surface::Smooth,
                },
                Segment {
                    a: Point2::new(3000.0, -5000.0),
                    b: Point2::new(3000.0, 5000.0),
                    surface: Surface::Rough,
                },
            ],
            Isometry2::identity(),
        );
        let always = RealisticSonar {
            noise_base: 0.0,
            noise_per_mm: 0.0,
            multipath_probability: 1.0,
            artefact_probability: 0.0,
            ..RealisticSonar::default()
        };
        let read = |p: RealisticSonar| {
            let mut ring = SonarRing::new(SonarModel::Realistic(p), &one_unit(-30.0));
            ring.step(0.0, &Isometry2::identity(), &w, 0.0, &mut rng());
            f64::from(ring.take_for_sip(&Isometry2::identity(), &w, 0.0, &mut rng())[0].range_raw)
        };
        // The cone's nearest point on the smooth wall is at 45° (-30 - 15): 500 sqrt 2 away.
        // Mirrored there the pulse runs at +45° to x = 3000: 2500 sqrt 2 more.
        let r = read(always);
        let expected = 500.0 * 2f64.sqrt() + 1.0 + 2500.0 * 2f64.sqrt();
        assert!((r - expected).abs() <= 2.0, "{r} vs {expected}");
        // Longer than the wall the beam faced.
        assert!(r > 1000.0);
        let never = RealisticSonar {
            multipath_probability: 0.0,
            ..always
        };
        assert_eq!(read(never), 5000.0);
    }

    #[test]
    fn realistic_phenomena_have_their_measured_shares() {
        // A robot turning in place in a 4 m room: the share of readings at exactly the
        // artefact range among the echoes under 3 m is near the 12% of the real recording.
        let w = World::from_map(
            &crate::world::MapFile::parse(
                "2D-Map\nLINES\n-2000 -2000 2000 -2000\n2000 -2000 2000 2000\n\
                 2000 2000 -2000 2000\n-2000 2000 -2000 -2000\nDATA\n",
            )
            .unwrap(),
        );
        let params = RobotParams::p3dx();
        let mut ring = SonarRing::new(
            SonarModel::Realistic(RealisticSonar::default()),
            &params.sonar,
        );
        let mut g = rng();
        let (mut under3, mut artefacts, mut long) = (0u32, 0u32, 0u32);
        for k in 1..=6000 {
            let t = k as f64 * 0.01;
            let pose = Isometry2::new(Vector2::new(300.0, -200.0), t * 0.3);
            ring.step(t, &pose, &w, 0.0, &mut g);
            if k % 10 == 0 {
                for r in ring.take_for_sip(&pose, &w, 0.0, &mut g) {
                    if r.range_raw < 3000 {
                        under3 += 1;
                        artefacts += u32::from(r.range_raw == 2465);
                    }
                    // Nothing in this room is farther than 3.2 m from the robot's transducers.
                    long += u32::from((3300..5000).contains(&r.range_raw));
                }
            }
        }
        let share = f64::from(artefacts) / f64::from(under3);
        eprintln!(
            "artefact share {share:.3} of {under3} echoes under 3 m; {long} longer than the room"
        );
        assert!((0.06..0.2).contains(&share), "{share}");
        // Multipath echoes are longer than anything in the room.
        assert!(long > 20, "{long}");
        let ideal = RealisticSonar::ideal();
        assert_eq!(
            (ideal.artefact_probability, ideal.multipath_probability),
            (0.0, 0.0)
        );
    }

    #[test]
    fn rings_of_one_model_share_a_layout_and_another_model_keeps_its_own() {
        let params = RobotParams::p3dx();
        let front_only = &params.sonar[..8];
        let mut shared = Vec::new();
        let mut a = SonarRing::new(SonarModel::MobileSim, &params.sonar);
        let mut b = SonarRing::new(SonarModel::MobileSim, &params.sonar);
        let mut other = SonarRing::new(SonarModel::MobileSim, front_only);
        assert!(!Arc::ptr_eq(&a.layout, &b.layout));
        for ring in [&mut a, &mut b, &mut other] {
            ring.share_layout(&mut shared);
        }
        assert!(Arc::ptr_eq(&a.layout, &b.layout));
        assert!(!Arc::ptr_eq(&a.layout, &other.layout));
        assert_eq!(shared.len(), 2);
        // What a client is sent is the same as from a ring of its own.
        let w = wall_world(2000.0, Surface::Smooth);
        let pose = Isometry2::identity();
        let own = SonarRing::new(SonarModel::MobileSim, &params.sonar).take_for_sip(
            &pose,
            &w,
            0.0,
            &mut rng(),
        );
        assert_eq!(b.take_for_sip(&pose, &w, 0.0, &mut rng()), own);
        let own = SonarRing::new(SonarModel::MobileSim, front_only).take_for_sip(
            &pose,
            &w,
            0.0,
            &mut rng(),
        );
        assert_eq!(other.take_for_sip(&pose, &w, 0.0, &mut rng()), own);
        assert_eq!(own.len(), 8);
    }

    #[test]
    fn a_sip_gets_as_many_readings_as_it_holds_from_an_oversized_ring() {
        // A parameter file with 100 transducers: each model hands over the 77 a SIP holds,
        // one per transducer, and the ring goes on firing.
        let units: Vec<SonarUnit> = (0..100u8)
            .map(|n| SonarUnit {
                number: n,
                x_mm: 0.0,
                y_mm: 0.0,
                heading_deg: f64::from(n) * 3.6,
            })
            .collect();
        let w = wall_world(2000.0, Surface::Rough);
        let pose = Isometry2::identity();
        let distinct = |r: &[SonarReading]| {
            let mut n: Vec<u8> = r.iter().map(|s| s.number).collect();
            n.sort_unstable();
            n.dedup();
            n.len()
        };
        let mut ms = SonarRing::new(SonarModel::MobileSim, &units);
        let r = ms.take_for_sip(&pose, &w, 0.0, &mut rng());
        assert_eq!(r.len(), MAX_SONAR_PER_SIP);
        assert_eq!(distinct(&r), MAX_SONAR_PER_SIP);
        let p = RealisticSonar::ideal();
        let mut ring = SonarRing::new(SonarModel::Realistic(p), &units);
        let mut g = rng();
        // 250 firings of each bank: every transducer has fired, some many times.
        ring.step(10.0, &pose, &w, 0.0, &mut g);
        let r = ring.take_for_sip(&pose, &w, 0.0, &mut g);
        assert_eq!(r.len(), MAX_SONAR_PER_SIP);
        assert_eq!(distinct(&r), MAX_SONAR_PER_SIP);
        ring.step(10.04, &pose, &w, 0.0, &mut g);
        assert_eq!(ring.take_for_sip(&pose, &w, 0.0, &mut g).len(), 2);
    }
}
