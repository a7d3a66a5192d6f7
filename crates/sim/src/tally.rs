//! The colony's bookkeeping, defined once: trips, duty time, retrievals and ν
//! (docs/model.md §7.12).
//!
//! A *trip* runs from a robot's *exit* to its next *retrieval* or *timeout*; a robot's duty
//! time is the time it spent in trips, a trip under way counted up to now; the colony's
//! duty time is the sum over its robots; ν is retrievals over colony duty time. The
//! [`Trips`] tally is fed events in time order and keeps every time in control cycles;
//! seconds and hours are derived from it only where a figure is shown. The run's time
//! series and summary, the analyses and the viewer all use it.

use preyswarm_robot::{EventKind, seconds};

/// The colony's bookkeeping from its event logs, fed events in time order (see the
/// module). Times are in control cycles.
#[derive(Clone, Debug)]
pub struct Trips {
    done: Vec<u64>,
    open_since: Vec<Option<u32>>,
    retrievals: u32,
}

impl Trips {
    /// No trips yet, for `robots` robots.
    pub fn new(robots: usize) -> Trips {
        Trips { done: vec![0; robots], open_since: vec![None; robots], retrievals: 0 }
    }

    /// Robot `robot` logged `kind` at `cycle` (no earlier than any event before it).
    pub fn on(&mut self, robot: usize, kind: EventKind, cycle: u32) {
        match kind {
            EventKind::Exit => self.open_since[robot] = Some(cycle),
            EventKind::Retrieval | EventKind::Timeout => {
                if let Some(s) = self.open_since[robot].take() {
                    self.done[robot] += (cycle - s) as u64;
                }
                self.retrievals += (kind == EventKind::Retrieval) as u32;
            }
            // An overflow record ends what the log knows; the run warns of it.
            EventKind::Collision | EventKind::HeardSuccess | EventKind::HeardFailure | EventKind::Overflow => {}
        }
    }

    /// Robot `robot`'s duty time by `cycle`, in cycles.
    pub fn duty(&self, robot: usize, cycle: u32) -> u64 {
        self.done[robot] + self.open_since[robot].map_or(0, |s| cycle.saturating_sub(s) as u64)
    }

    /// The colony's duty time by `cycle`, in cycles.
    pub fn colony_duty(&self, cycle: u32) -> u64 {
        (0..self.done.len()).map(|i| self.duty(i, cycle)).sum()
    }

    /// Retrievals so far.
    pub fn retrievals(&self) -> u32 {
        self.retrievals
    }

    /// Robots in a trip now.
    pub fn under_way(&self) -> u32 {
        self.open_since.iter().filter(|o| o.is_some()).count() as u32
    }
}

impl Trips {
    /// The colony's duty time by `cycle`, in seconds.
    pub fn colony_duty_s(&self, cycle: u32) -> f64 {
        seconds(self.colony_duty(cycle))
    }

    /// ν by `cycle`, in retrievals per second of colony duty time; `None` before any duty.
    pub fn nu(&self, cycle: u32) -> Option<f64> {
        let duty = self.colony_duty(cycle);
        (duty > 0).then(|| self.retrievals as f64 / seconds(duty))
    }

    /// ν by `cycle` in prey per robot-hour of search, the unit of the report's figures.
    pub fn nu_per_hour(&self, cycle: u32) -> Option<f64> {
        let duty = self.colony_duty(cycle);
        (duty > 0).then(|| 3600.0 * self.retrievals as f64 / seconds(duty))
    }

    /// Feeds every event of `events` (sorted by cycle) up to and including `cycle`, from
    /// position `*next` on, and leaves `*next` at the first event after it.
    pub fn feed_until(&mut self, events: &[(u32, usize, EventKind)], next: &mut usize, cycle: u32) {
        while let Some(&(c, robot, kind)) = events.get(*next).filter(|e| e.0 <= cycle) {
            self.on(robot, kind, c);
            *next += 1;
        }
    }
}
