//! The robot's event log: what the analysis of the experiments is computed from.
//!
//! The log is bounded (docs/model.md §7.10): an [`EventLog`] keeps its events in a
//! [`LogBuffer`] of fixed capacity, an [`ArrayLog`] sized by a const generic on a robot's
//! microcontroller, or (with the `std` feature) a [`HeapLog`] whose capacity is the
//! configuration's `controller.log_capacity`. A log of capacity N keeps the first N − 1
//! events as they happened. The event that would take the last place is replaced by an
//! [`EventKind::Overflow`] record at its cycle, and every event from that one on is
//! counted ([`EventLog::dropped`]) but not kept. A full log is therefore always a true
//! prefix of what happened, closed by a record that says where it stops; nothing in it is
//! overwritten or reordered.

use crate::seconds;

/// The kinds of event a robot logs (docs/model.md §7.10).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum EventKind {
    /// The robot left the nest to search (Rest → Search).
    Exit,
    /// The robot deposited a prey in the nest and went to rest (Deposit → Rest).
    Retrieval,
    /// The robot gave up searching (Search → GiveUp): after T_L, or as its leaving rule
    /// decided.
    Timeout,
    /// Searching, the robot bumped into something (logged only under a rule that
    /// listens to cues, such as `argos`).
    Collision,
    /// Resting, the robot heard a nest-mate broadcast a retrieval (rules that listen only).
    HeardSuccess,
    /// Resting, the robot heard a nest-mate broadcast a give-up (rules that listen only).
    HeardFailure,
    /// The log was full: nothing after this record's cycle was kept. Always the last
    /// record of a log, and only of a full one.
    Overflow,
}

preyswarm_params::names!(EventKind, "event", [
    Exit => "exit",
    Retrieval => "retrieval",
    Timeout => "timeout",
    Collision => "collision",
    HeardSuccess => "heard_success",
    HeardFailure => "heard_failure",
    Overflow => "overflow",
]);

impl EventKind {
    /// The one-byte code of this event on the log uplink.
    pub fn code(self) -> u8 {
        match self {
            EventKind::Exit => 1,
            EventKind::Retrieval => 2,
            EventKind::Timeout => 3,
            EventKind::Collision => 4,
            EventKind::HeardSuccess => 5,
            EventKind::HeardFailure => 6,
            EventKind::Overflow => 7,
        }
    }

    /// Whether the event ends a trip (a retrieval or a give-up): what moves every rule.
    pub fn ends_trip(self) -> bool {
        matches!(self, EventKind::Retrieval | EventKind::Timeout)
    }

    /// The event kind of an uplink code.
    pub fn from_code(code: u8) -> Option<EventKind> {
        EventKind::ALL.into_iter().find(|k| k.code() == code)
    }
}

/// One logged event, stamped with the robot's own clock.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Event {
    /// Control cycles since the start of the experiment (10 per second).
    pub cycle: u32,
    /// What happened.
    pub kind: EventKind,
}

impl Event {
    /// The event's time in seconds since the start of the experiment.
    pub fn time_s(&self) -> f64 {
        seconds(self.cycle as u64)
    }
}

/// The storage of an [`EventLog`]: a fixed number of places for events.
pub trait LogBuffer {
    /// A buffer that holds at most `capacity` events (at least one).
    fn with_capacity(capacity: u32) -> Self;
    /// The events kept, oldest first.
    fn events(&self) -> &[Event];
    /// How many events it can hold.
    fn capacity(&self) -> usize;
    /// Appends `e`; called only while there is room.
    fn push(&mut self, e: Event);
}

/// An event buffer of at most `N` events in place, allocation-free: the firmware's log.
/// Its capacity is the smaller of `N` and the one asked for.
#[derive(Clone, Debug)]
pub struct ArrayLog<const N: usize> {
    events: [Event; N],
    len: usize,
    capacity: usize,
}

impl<const N: usize> LogBuffer for ArrayLog<N> {
    fn with_capacity(capacity: u32) -> Self {
        const { assert!(N >= 1, "a log holds at least one record") };
        let capacity = (capacity as usize).clamp(1, N);
        ArrayLog { events: [Event { cycle: 0, kind: EventKind::Exit }; N], len: 0, capacity }
    }
    fn events(&self) -> &[Event] {
        &self.events[..self.len]
    }
    fn capacity(&self) -> usize {
        self.capacity
    }
    fn push(&mut self, e: Event) {
        self.events[self.len] = e;
        self.len += 1;
    }
}

/// An event buffer on the heap that grows as events come, up to its capacity: the host's
/// log, whose capacity is the configuration's.
#[cfg(feature = "std")]
#[derive(Clone, Debug)]
pub struct HeapLog {
    events: Vec<Event>,
    capacity: usize,
}

#[cfg(feature = "std")]
impl LogBuffer for HeapLog {
    fn with_capacity(capacity: u32) -> Self {
        let capacity = (capacity as usize).max(1);
        HeapLog { events: Vec::new(), capacity }
    }
    fn events(&self) -> &[Event] {
        &self.events
    }
    fn capacity(&self) -> usize {
        self.capacity
    }
    fn push(&mut self, e: Event) {
        self.events.push(e);
    }
}

/// The buffer a [`crate::Controller`] uses unless told otherwise: a [`HeapLog`] with the
/// `std` feature, else an [`ArrayLog`] of [`DEFAULT_FIRMWARE_CAPACITY`] events.
#[cfg(feature = "std")]
pub type DefaultLog = HeapLog;
/// The buffer a [`crate::Controller`] uses unless told otherwise: a [`HeapLog`] with the
/// `std` feature, else an [`ArrayLog`] of [`DEFAULT_FIRMWARE_CAPACITY`] events.
#[cfg(not(feature = "std"))]
pub type DefaultLog = ArrayLog<DEFAULT_FIRMWARE_CAPACITY>;

/// The firmware's default log capacity, in events (8 bytes each): a 2400 s thesis run logs
/// about 20–60 per robot.
pub const DEFAULT_FIRMWARE_CAPACITY: usize = 2048;

/// A bounded event log: a true prefix of what happened, closed by an
/// [`EventKind::Overflow`] record if it filled up (see the [module](self) documentation).
#[derive(Clone, Debug)]
pub struct EventLog<B> {
    buffer: B,
    dropped: u32,
}

impl<B: LogBuffer> EventLog<B> {
    /// An empty log of at most `capacity` records (at least 1).
    pub fn new(capacity: u32) -> Self {
        EventLog { buffer: B::with_capacity(capacity), dropped: 0 }
    }

    /// Records `e`, or, if only the last place is left, an overflow record at its cycle; once
    /// full, only counts it.
    pub fn record(&mut self, e: Event) {
        if self.dropped > 0 {
            self.dropped = self.dropped.saturating_add(1);
        } else if self.buffer.events().len() + 1 < self.buffer.capacity() {
            self.buffer.push(e);
        } else {
            self.buffer.push(Event { cycle: e.cycle, kind: EventKind::Overflow });
            self.dropped = 1;
        }
    }

    /// The records kept, oldest first.
    pub fn events(&self) -> &[Event] {
        self.buffer.events()
    }

    /// The most records it keeps, the overflow record included.
    pub fn capacity(&self) -> usize {
        self.buffer.capacity()
    }

    /// Whether it filled up (its last record is then [`EventKind::Overflow`]).
    pub fn overflowed(&self) -> bool {
        self.dropped > 0
    }

    /// Events that happened but were not kept, the one the overflow record replaced
    /// included (saturating at `u32::MAX`).
    pub fn dropped(&self) -> u32 {
        self.dropped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fill<B: LogBuffer>(log: &mut EventLog<B>, n: u32) -> Vec<Event> {
        let kinds = [EventKind::Exit, EventKind::Timeout, EventKind::Exit, EventKind::Retrieval];
        (0..n)
            .map(|i| {
                let e = Event { cycle: 10 * i, kind: kinds[i as usize % 4] };
                log.record(e);
                e
            })
            .collect()
    }

    fn overflow_keeps_a_true_prefix<B: LogBuffer>() {
        let mut log = EventLog::<B>::new(5);
        let happened = fill(&mut log, 4);
        assert_eq!(log.events(), &happened[..], "four events fit in five places");
        assert!(!log.overflowed());
        let more = fill(&mut log, 9);
        // The fifth event finds the last place: it becomes the overflow record, at its cycle.
        assert_eq!(&log.events()[..4], &happened[..]);
        assert_eq!(log.events()[4], Event { cycle: more[0].cycle, kind: EventKind::Overflow });
        assert_eq!(log.events().len(), 5);
        assert!(log.overflowed());
        assert_eq!(log.dropped(), 9);
    }

    #[test]
    fn an_array_log_that_overflows_says_so_and_keeps_what_it_had() {
        overflow_keeps_a_true_prefix::<ArrayLog<5>>();
        // Asked for more than it has room for, an array log keeps N.
        let mut log = EventLog::<ArrayLog<3>>::new(1000);
        fill(&mut log, 3);
        assert_eq!(log.capacity(), 3);
        assert_eq!(log.events().last().map(|e| e.kind), Some(EventKind::Overflow));
        assert_eq!(log.dropped(), 1);
    }

    #[test]
    fn a_heap_log_that_overflows_says_so_and_keeps_what_it_had() {
        overflow_keeps_a_true_prefix::<HeapLog>();
        // Capacity 1: the first event is already the overflow.
        let mut log = EventLog::<HeapLog>::new(1);
        fill(&mut log, 2);
        assert_eq!(log.events(), &[Event { cycle: 0, kind: EventKind::Overflow }]);
        assert_eq!(log.dropped(), 2);
    }
}
