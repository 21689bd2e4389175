//! The behaviour controller: the thesis's wall-following behaviours (and ARIA's stall
//! recovery and bumpers) run natively through ARIA's priority arbiter.
//!
//! Layers, pure to async:
//! * [`desired`]: what a behaviour asks for (`ArActionDesired`);
//! * [`resolver`]: the priority resolver (protocol.md §6.2);
//! * [`behaviours`]: one file per behaviour, each a pure function of a [`Perception`], its own
//!   memory and the time;
//! * [`presets`]: the `thesis` and `fixed` parameter sets, TOML files and `name=value`;
//! * [`commands`]: the resolved desired as robot commands, as ARIA's `ArRobot` sends them;
//! * [`Controller`]: one cycle = perception in, [`Cycle`] (what fired, what won, the orders)
//!   out, no I/O;
//! * [`trace`]: the cycles as JSON lines; [`task`]: the async loop that runs one cycle per
//!   SIP against a [`crate::client::Robot`] and stops the robot first when it ends.
//!
//! ```no_run
//! # async fn demo(robot: p3d::client::Robot) -> Result<(), p3d::controller::ControllerError> {
//! use p3d::controller::{presets::Params, task, Controller};
//! let mut c = Controller::from_params(&Params::fixed());
//! let stop = tokio::time::sleep(std::time::Duration::from_secs(60));
//! let stats = task::run(&robot, &mut c, None, &mut |_| {}, stop).await?;
//! eprintln!("{} cycles", stats.cycles);
//! # Ok(()) }
//! ```

#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod behaviours;
pub mod commands;
pub mod desired;
pub mod memory;
pub mod perception;
pub mod presets;
pub mod resolver;
pub mod safety;
pub mod task;
pub mod trace;

use serde::Serialize;

pub use behaviours::Behaviour;
pub use commands::{Defaults, Order, OrderTranslator};
pub use desired::{Channel, ChannelKind, Desired};
pub use perception::{Perception, Scripted};
pub use presets::{Params, ParamsError, Preset};
pub use task::{ControllerError, EndReason, Observers, RunStats};
pub use trace::TraceWriter;

use desired::round3;

#[derive(Debug)]
struct Entry {
    priority: i32,
    behaviour: Box<dyn Behaviour>,
}

/// The behaviours, their priorities, the echo memory, the safety layer and the command
/// converter.
#[derive(Debug)]
pub struct Controller {
    entries: Vec<Entry>,
    priorities: Vec<i32>,
    commands: OrderTranslator,
    memory: memory::EchoMemory,
    safety: safety::Safety,
}

/// One behaviour's part in a cycle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fired {
    /// Behaviour name.
    pub name: &'static str,
    /// Its priority.
    pub priority: i32,
    /// Its state, for behaviours with memory.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phase: Option<&'static str>,
    /// What it asked (absolute headings already made relative).
    pub asked: Desired,
}

/// A resolved channel and who set it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Won {
    /// The channel.
    pub channel: ChannelKind,
    /// Its value.
    pub value: f64,
    /// Its strength.
    pub strength: f64,
    /// The behaviours that contributed, largest share first.
    pub by: Vec<&'static str>,
}

/// Everything about one cycle: the trace record.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cycle {
    /// SIP time, s.
    pub t: f64,
    /// SIP number.
    pub sip: u64,
    /// Odometric pose: x mm, y mm, th degrees.
    pub pose: [f64; 3],
    /// The behaviours that asked for something, highest priority first.
    pub fired: Vec<Fired>,
    /// The resolved channels.
    pub resolved: Vec<Won>,
    /// What the safety layer changed, if anything.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub safety: Option<safety::Limited>,
    /// What was sent.
    pub orders: Vec<Order>,
}

impl Cycle {
    /// The behaviour that moved the robot this cycle (the largest share of the speed, else of
    /// the turn), with " (safety)" when the safety layer changed what it asked.
    pub fn winner(&self) -> Option<String> {
        let by = |k: ChannelKind| {
            self.resolved
                .iter()
                .find(|w| w.channel == k)
                .and_then(|w| w.by.first().copied())
        };
        let name = by(ChannelKind::Vel)
            .or_else(|| by(ChannelKind::DeltaHeading))
            .or_else(|| by(ChannelKind::RotVel))?;
        Some(match &self.safety {
            Some(_) => format!("{name} (safety)"),
            None => name.to_string(),
        })
    }
}

impl Controller {
    /// A controller with no behaviours (it stops the robot every cycle), the default echo
    /// memory and no safety layer.
    pub fn new(defaults: Defaults) -> Self {
        Self {
            entries: Vec::new(),
            priorities: Vec::new(),
            commands: OrderTranslator::new(defaults),
            memory: memory::EchoMemory::new(memory::MemoryParams::default()),
            safety: safety::Safety::new(safety::SafetyParams {
                enabled: false,
                ..safety::SafetyParams::default()
            }),
        }
    }

    /// The enabled behaviours of a parameter set; limits unknown until
    /// [`Controller::set_defaults`].
    pub fn from_params(p: &Params) -> Self {
        let mut c = Self::new([0.0; 6]);
        c.memory = memory::EchoMemory::new(p.memory.clone());
        c.safety = safety::Safety::new(p.safety.clone());
        for (prio, on, b) in p.behaviours() {
            if on {
                c.add(prio, b);
            }
        }
        c
    }

    /// Adds a behaviour at a priority (higher runs first; equal ones are averaged).
    pub fn add(&mut self, priority: i32, behaviour: Box<dyn Behaviour>) {
        self.priorities.push(priority);
        self.entries.push(Entry {
            priority,
            behaviour,
        });
    }

    /// The robot's limits when the controller starts, for channels that are not set.
    pub fn set_defaults(&mut self, defaults: Defaults) {
        self.commands = OrderTranslator::new(defaults);
    }

    /// Forget what was sent (after a reconnect): the next cycle sends everything.
    pub fn resend(&mut self) {
        self.commands.reset();
    }

    /// Names of the behaviours, in the order added.
    pub fn names(&self) -> Vec<&'static str> {
        self.entries.iter().map(|e| e.behaviour.name()).collect()
    }

    /// One cycle: remember, fire, resolve, limit, convert.
    pub fn cycle(&mut self, input: &Perception) -> Cycle {
        let now = input.t_s;
        // The perception the behaviours see carries the echo memory (and whatever recent
        // points a scripted perception brought along).
        let mut seen = input.clone();
        seen.recent.extend(self.memory.update(input));
        let input = &seen;
        let entries = &mut self.entries;
        let mut r = resolver::resolve(&self.priorities, input.pose.th_deg, |i, current| {
            entries
                .get_mut(i)
                .map(|e| e.behaviour.fire(input, current, now))
                .unwrap_or_default()
        });
        let limited = self.safety.limit(&mut r.total, input);
        let orders = self
            .commands
            .convert(&r.total, input.pose.th_deg, input.encoder_th_deg);
        let mut fired: Vec<(usize, Fired)> = self
            .entries
            .iter()
            .zip(&r.asked)
            .enumerate()
            .filter(|(_, (_, a))| !a.is_empty())
            .map(|(i, (e, a))| {
                (
                    i,
                    Fired {
                        name: e.behaviour.name(),
                        priority: e.priority,
                        phase: e.behaviour.phase(),
                        asked: *a,
                    },
                )
            })
            .collect();
        fired.sort_by_key(|(i, f)| (std::cmp::Reverse(f.priority), *i));
        let resolved = r
            .total
            .set_channels()
            .map(|(kind, c)| {
                let mut by: Vec<(f64, usize)> = r
                    .contributions
                    .iter()
                    .enumerate()
                    .filter_map(|(i, contrib)| {
                        let s = contrib.get(kind as usize).copied().unwrap_or(0.0);
                        (s > 0.0).then_some((s, i))
                    })
                    .collect();
                by.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
                Won {
                    channel: kind,
                    value: round3(c.value),
                    strength: round3(c.strength),
                    by: by
                        .iter()
                        .filter_map(|(_, i)| self.entries.get(*i).map(|e| e.behaviour.name()))
                        .collect(),
                }
            })
            .collect();
        Cycle {
            t: round3(input.t_s),
            sip: input.sip,
            pose: [
                round3(input.pose.x_mm),
                round3(input.pose.y_mm),
                round3(input.pose.th_deg),
            ],
            fired: fired.into_iter().map(|(_, f)| f).collect(),
            resolved,
            safety: limited,
            orders,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cycle_reports_who_fired_and_who_won() {
        let mut c = Controller::from_params(&Params::thesis());
        c.set_defaults([1500.0, 300.0, 300.0, 150.0, 100.0, 100.0]);
        // Open room, nothing near: only find-wall has an opinion (search: rotate in place).
        let p = Scripted::at(0.0, 0.0, 0.0, 1.0).point(90.0, 2000.0).build();
        let cy = c.cycle(&p);
        let names: Vec<&str> = cy.fired.iter().map(|f| f.name).collect();
        assert_eq!(names, vec!["find_wall"]);
        assert_eq!(cy.fired[0].phase, Some("search"));
        let dh = cy
            .resolved
            .iter()
            .find(|w| w.channel == ChannelKind::DeltaHeading)
            .unwrap();
        assert_eq!((dh.value, dh.by.clone()), (5.0, vec!["find_wall"]));
        assert!(cy.orders.contains(&Order::Vel(0)));
        assert!(matches!(
            cy.orders.last(),
            Some(Order::Head { raw_deg: 5, .. })
        ));
        // Wall following masks find-wall's heading and speed.
        let p = Scripted::at(0.0, 0.0, 0.0, 1.1)
            .sonar(7, 400.0)
            .sonar(8, 400.0)
            .sonar(3, 3000.0)
            .build();
        let cy = c.cycle(&p);
        let names: Vec<&str> = cy.fired.iter().map(|f| f.name).collect();
        assert_eq!(names, vec!["parallel", "find_wall"]);
        let vel = cy
            .resolved
            .iter()
            .find(|w| w.channel == ChannelKind::Vel)
            .unwrap();
        assert_eq!(vel.by, vec!["parallel"]);
        let line = serde_json::to_string(&cy).unwrap();
        assert!(
            line.contains(r#""name":"parallel","priority":85,"phase":"band""#),
            "{line}"
        );
    }
}
