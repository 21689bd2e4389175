//! Fixed-range artefacts: a range that a real sonar reports far more often than any scene
//! explains.
//!
//! A real P3-DX recording showed 12% of its echoes under 3 m at exactly one range
//! (2,465 mm), from every transducer and every pose, and only 2% of those near a wall
//! (57% of the other echoes were). Such readings are electronics, not echoes; mapped, they draw
//! a ring of phantom arcs around the robot's path.
//!
//! A range value (the raw SIP value, so exact) is taken for an artefact when all of these hold:
//!
//! * it was read at least [`ArtefactConfig::min_count`] times;
//! * by at least half the robot's transducers plus one (a wall parallel to a robot centred in
//!   a corridor gives the same range on the four transducers of each symmetric group, 0/7/8/15
//!   for example, never on more);
//! * at [`ArtefactConfig::min_places`] places at least [`ArtefactConfig::place_spacing_mm`]
//!   apart (a robot standing still repeats whatever it sees);
//! * at least [`ArtefactConfig::min_ratio`] times as often as the most frequent of its
//!   neighbouring values within +-[`ArtefactConfig::neighbourhood`] (a real surface gives a
//!   spread of nearby ranges; the artefact is one exact value).
//!
//! The detector runs on the stream as it comes, so the first few artefact readings, before
//! the counts suffice, are used like any other (a handful among thousands); from then on every
//! reading of that value is dropped and counted. Memory is bounded: one entry per distinct
//! range value below the sonar's maximum.

use std::collections::HashMap;

use serde::Serialize;

/// Parameters of `ArtefactDetector`; see the module doc.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ArtefactConfig {
    /// Detection on.
    pub enabled: bool,
    /// Readings of one value before it can be an artefact (12).
    pub min_count: u32,
    /// Distinct robot positions it must be read at (4).
    pub min_places: usize,
    /// Distance between those positions, at least, mm (500).
    pub place_spacing_mm: f64,
    /// How many times as often as its most frequent neighbour value it must occur (3).
    pub min_ratio: f64,
    /// Neighbour values considered: within this many raw units either side (5).
    pub neighbourhood: u16,
}

impl Default for ArtefactConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            min_count: 12,
            min_places: 4,
            place_spacing_mm: 500.0,
            min_ratio: 3.0,
            neighbourhood: 5,
        }
    }
}

/// What is known about one range value.
#[derive(Debug, Clone, Default)]
struct ValueStats {
    count: u32,
    /// Bit n: transducer n read this value (numbers >= 32 share bit 31).
    transducers: u32,
    /// Distinct places it was read at (at most `min_places` kept).
    places: Vec<(f64, f64)>,
    flagged: bool,
}

/// The online detector.
#[derive(Debug, Clone)]
pub(super) struct ArtefactDetector {
    cfg: ArtefactConfig,
    values: HashMap<u16, ValueStats>,
    /// Values flagged so far, for the report.
    flagged: Vec<u16>,
}

impl ArtefactDetector {
    pub(super) fn new(cfg: ArtefactConfig) -> Self {
        Self {
            cfg,
            values: HashMap::new(),
            flagged: Vec::new(),
        }
    }

    /// Records an echo of raw range `raw` by transducer `number` with the robot at
    /// `(x_mm, y_mm)`, and says whether that value is an artefact. `transducers` is how many
    /// the robot has.
    pub(super) fn observe(
        &mut self,
        raw: u16,
        number: u8,
        x_mm: f64,
        y_mm: f64,
        transducers: usize,
    ) -> bool {
        if !self.cfg.enabled {
            return false;
        }
        let cfg = self.cfg;
        let v = self.values.entry(raw).or_default();
        if v.flagged {
            return true;
        }
        v.count = v.count.saturating_add(1);
        v.transducers |= 1u32 << number.min(31);
        let spacing2 = cfg.place_spacing_mm * cfg.place_spacing_mm;
        if v.places.len() < cfg.min_places
            && v.places
                .iter()
                .all(|(px, py)| (px - x_mm).powi(2) + (py - y_mm).powi(2) >= spacing2)
        {
            v.places.push((x_mm, y_mm));
        }
        let needed_transducers = (transducers / 2 + 1).max(3) as u32;
        if v.count < cfg.min_count
            || v.transducers.count_ones() < needed_transducers
            || v.places.len() < cfg.min_places
        {
            return false;
        }
        let count = v.count;
        let neighbours = (1..=cfg.neighbourhood)
            .flat_map(|k| [raw.checked_sub(k), raw.checked_add(k)])
            .flatten()
            .filter_map(|n| self.values.get(&n))
            .map(|s| s.count)
            .max()
            .unwrap_or(0);
        if f64::from(count) < cfg.min_ratio * f64::from(neighbours.max(1)) {
            return false;
        }
        if let Some(v) = self.values.get_mut(&raw) {
            v.flagged = true;
        }
        self.flagged.push(raw);
        tracing::info!(
            range_raw = raw,
            count,
            "sonar range {raw} repeats across transducers and places far more than any \
             surface explains: treated as an artefact from now on"
        );
        true
    }

    /// The raw values flagged so far, in the order they were.
    pub(super) fn flagged(&self) -> &[u16] {
        &self.flagged
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_value_from_every_transducer_and_place_is_flagged() {
        let mut d = ArtefactDetector::new(ArtefactConfig::default());
        let mut flagged_at = None;
        for i in 0..200u32 {
            let place = f64::from(i / 8) * 300.0;
            // Ordinary echoes spread over many values...
            d.observe(1000 + (i % 97) as u16, (i % 8) as u8, place, 0.0, 8);
            // ...and one exact value from every transducer.
            if d.observe(2465, (i % 8) as u8, place, 0.0, 8) && flagged_at.is_none() {
                flagged_at = Some(i);
            }
        }
        assert!(flagged_at.is_some_and(|i| i < 64), "{flagged_at:?}");
        assert_eq!(d.flagged(), &[2465]);
    }

    #[test]
    fn symmetric_transducers_on_a_corridor_are_not_an_artefact() {
        // A robot centred in a corridor reads the same range on 0, 7, 8 and 15 everywhere.
        let mut d = ArtefactDetector::new(ArtefactConfig::default());
        for i in 0..500u32 {
            for n in [0u8, 7, 8, 15] {
                assert!(!d.observe(1014, n, f64::from(i) * 50.0, 0.0, 16));
            }
        }
        // A robot standing still repeats everything.
        let mut d = ArtefactDetector::new(ArtefactConfig::default());
        for _ in 0..500 {
            for n in 0..16u8 {
                assert!(!d.observe(777, n, 10.0, 10.0, 16));
            }
        }
        // A value whose neighbours are as common is a surface, not an artefact.
        let mut d = ArtefactDetector::new(ArtefactConfig::default());
        for i in 0..400u32 {
            let n = (i % 16) as u8;
            let p = f64::from(i) * 100.0;
            d.observe(1500, n, p, 0.0, 16);
            d.observe(1501, n, p, 0.0, 16);
            assert!(!d.observe(1502, n, p, 0.0, 16));
        }
        // Off: nothing is ever flagged.
        let mut d = ArtefactDetector::new(ArtefactConfig {
            enabled: false,
            ..ArtefactConfig::default()
        });
        for i in 0..200u32 {
            assert!(!d.observe(2465, (i % 8) as u8, f64::from(i) * 300.0, 0.0, 8));
        }
    }
}
