//! ARIA's priority resolver (`ArPriorityResolver`, protocol.md §6.2).
//!
//! Behaviours are visited from the highest priority down. Each is fired with the total
//! accumulated from the priorities above it (so a behaviour can see that it is masked), its
//! absolute heading request becomes a relative one, and the behaviours of one priority are
//! first combined among themselves:
//! * vel, deltaHeading, rotVel: strength-weighted average; strengths add, clipped at 1;
//! * maxima and accelerations ("useSlowest"): the most conservative value — the minimum, or
//!   the maximum for decelerations and the (negative) backwards maximum — strengths add;
//! * rotVel and deltaHeading exclude each other: whichever of the two the total already
//!   holds is the only one that keeps accumulating (if neither, both do).
//!
//! The group is then merged into the total: it contributes only the strength still unused
//! (1 − accumulated), and the value becomes the strength-weighted mix of the old and the new,
//! so a channel at full strength masks every lower priority.
//!
//! The resolver also says how much each behaviour ended up contributing to each channel
//! (its share of its group times what the group got in), which is what the trace reports as
//! "what won".

use super::desired::{
    Channel, ChannelKind, Combine, Desired, CHANNELS, MAX_STRENGTH, MIN_STRENGTH,
};

/// What one behaviour contributed to each channel of the total, as strength.
pub type Contribution = [f64; CHANNELS];

/// The result of one resolution.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolution {
    /// The merged desired.
    pub total: Desired,
    /// What each behaviour asked (heading already made relative), in input order.
    pub asked: Vec<Desired>,
    /// What each behaviour contributed to the total, in input order.
    pub contributions: Vec<Contribution>,
}

/// Resolves one cycle. `priorities[i]` is the priority of behaviour `i`; `fire(i, current)`
/// runs behaviour `i` with the total accumulated from higher priorities. Behaviours of equal
/// priority are fired in input order, all with the same `current`. `robot_th_deg` turns
/// absolute heading requests into relative ones.
pub fn resolve(
    priorities: &[i32],
    robot_th_deg: f64,
    mut fire: impl FnMut(usize, &Desired) -> Desired,
) -> Resolution {
    let n = priorities.len();
    let mut order: Vec<usize> = (0..n).collect();
    // Stable: equal priorities keep their input order.
    order.sort_by_key(|i| std::cmp::Reverse(priorities.get(*i).copied().unwrap_or(i32::MIN)));
    let mut total = Desired::new();
    let mut asked = vec![Desired::new(); n];
    let mut contributions = vec![[0.0; CHANNELS]; n];
    let mut start = 0;
    while start < order.len() {
        let p = order.get(start).and_then(|i| priorities.get(*i)).copied();
        let end = order
            .iter()
            .skip(start)
            .position(|i| priorities.get(*i).copied() != p)
            .map_or(order.len(), |k| start + k);
        let members: Vec<usize> = order.get(start..end).unwrap_or_default().to_vec();
        let current = total;
        let mut group = Vec::with_capacity(members.len());
        for &i in &members {
            let mut d = fire(i, &current);
            d.account_for_heading(robot_th_deg);
            if let Some(slot) = asked.get_mut(i) {
                *slot = d;
            }
            group.push(d);
        }
        let (avg, shares) = average(&group, &total);
        let got = merge(&mut total, &avg);
        for (m, share) in members.iter().zip(&shares) {
            if let Some(c) = contributions.get_mut(*m) {
                for (k, slot) in c.iter_mut().enumerate() {
                    *slot =
                        got.get(k).copied().unwrap_or(0.0) * share.get(k).copied().unwrap_or(0.0);
                }
            }
        }
        start = end;
    }
    Resolution {
        total,
        asked,
        contributions,
    }
}

/// Which of rotVel / deltaHeading may accumulate, given what the total already holds.
fn rotation_allowed(total: &Desired, kind: ChannelKind) -> bool {
    let has_rot = total.get(ChannelKind::RotVel).is_set();
    let has_delta = total.get(ChannelKind::DeltaHeading).is_set();
    match kind {
        ChannelKind::RotVel => !has_delta,
        ChannelKind::DeltaHeading => !has_rot,
        _ => true,
    }
}

/// Combines desires of equal priority. Returns the combination and, per member, its share
/// of each channel (0..1, summing to 1 over the members that count).
pub fn average(group: &[Desired], total: &Desired) -> (Desired, Vec<Contribution>) {
    let mut out = Desired::new();
    let mut shares = vec![[0.0; CHANNELS]; group.len()];
    for (k, kind) in ChannelKind::ALL.iter().enumerate() {
        if !rotation_allowed(total, *kind) {
            continue;
        }
        let set: Vec<(usize, Channel)> = group
            .iter()
            .enumerate()
            .map(|(i, d)| (i, d.get(*kind)))
            .filter(|(_, c)| c.is_set())
            .collect();
        if set.is_empty() {
            continue;
        }
        let strength: f64 = set.iter().map(|(_, c)| c.strength).sum();
        let value = match kind.combine() {
            Combine::Average => {
                set.iter().map(|(_, c)| c.value * c.strength).sum::<f64>() / strength
            }
            Combine::Min => set
                .iter()
                .map(|(_, c)| c.value)
                .fold(f64::INFINITY, f64::min),
            Combine::Max => set
                .iter()
                .map(|(_, c)| c.value)
                .fold(f64::NEG_INFINITY, f64::max),
        };
        match kind.combine() {
            Combine::Average => {
                for (i, c) in &set {
                    if let Some(s) = shares.get_mut(*i).and_then(|s| s.get_mut(k)) {
                        *s = c.strength / strength;
                    }
                }
            }
            Combine::Min | Combine::Max => {
                // The member(s) whose value was taken won the channel.
                let winners: Vec<usize> = set
                    .iter()
                    .filter(|(_, c)| c.value == value)
                    .map(|(i, _)| *i)
                    .collect();
                let each = 1.0 / winners.len().max(1) as f64;
                for i in winners {
                    if let Some(s) = shares.get_mut(i).and_then(|s| s.get_mut(k)) {
                        *s = each;
                    }
                }
            }
        }
        out.put(*kind, Channel::new(value, strength));
    }
    (out, shares)
}

/// Merges a priority group into the total. Returns, per channel, the strength the group got
/// in (0 where it was masked).
pub fn merge(total: &mut Desired, group: &Desired) -> Contribution {
    let before = *total;
    let mut got = [0.0; CHANNELS];
    for (k, kind) in ChannelKind::ALL.iter().enumerate() {
        if !rotation_allowed(&before, *kind) {
            continue;
        }
        let g = group.get(*kind);
        if !g.is_set() {
            continue;
        }
        let t = total.get(*kind);
        let t_s = if t.is_set() { t.strength } else { 0.0 };
        let other = g.strength.min(MAX_STRENGTH - t_s);
        if other < MIN_STRENGTH {
            continue;
        }
        let s = t_s + other;
        let v = (t_s * t.value + other * g.value) / s;
        total.put(*kind, Channel::new(v, s));
        if let Some(slot) = got.get_mut(k) {
            *slot = other;
        }
    }
    got
}

#[cfg(test)]
#[path = "resolver_tests.rs"]
mod tests;
