//! A recorded trace holds everything a robot's controller needs: replayed on a fresh
//! controller built from its header (with the firmware's bounded buffer), it gives the
//! simulator's commands cycle for cycle, its log and its upload.

use preyswarm_robot::log::ArrayLog;
use preyswarm_robot::trace::{Trace, after_step};
use preyswarm_robot::uplink::payloads;
use preyswarm_sim::Loaded;
use preyswarm_sim::config::Checked;
use preyswarm_sim::trace::record;

fn checked(preset: &str, sets: &[&str]) -> Checked {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Loaded::preset(preset, &sets).unwrap().config
}

fn replays_exactly(config: &Checked, seed: u64, robot: usize) -> usize {
    let rec = record(config, seed, robot).unwrap();
    let trace = Trace::from_bytes(&rec.trace.to_bytes()).unwrap();
    assert_eq!(trace, rec.trace, "the trace file reads back whole");
    let mut c = trace.header.controller::<ArrayLog<2048>>();
    for (k, cycle) in trace.cycles.iter().enumerate() {
        assert_eq!(c.step(&cycle.readings), cycle.command, "cycle {}", k + 1);
        after_step(&mut c, &cycle.heard);
    }
    assert_eq!(c.log(), &rec.log[..]);
    let header = c.upload_header(trace.header.robot);
    assert_eq!(header, rec.upload_header);
    assert_eq!(payloads(&header, c.log()), payloads(&rec.upload_header, &rec.log));
    rec.log.len()
}

#[test]
fn a_thesis_robot_replays_from_its_trace_cycle_for_cycle() {
    let config = checked("thesis-efficiency", &[]);
    for robot in 1..=4 {
        assert!(replays_exactly(&config, 3, robot) > 5);
    }
}

#[test]
fn a_listening_robot_replays_with_the_cues_it_heard() {
    let config = checked("thesis-efficiency", &["leaving.rule=\"argos\"", "run.duration=1200"]);
    let rec = record(&config, 2, 1).unwrap();
    let heard = rec.trace.cycles.iter().filter(|c| c.heard[0].is_some()).count();
    assert!(heard > 0, "the robot heard nest-mates");
    replays_exactly(&config, 2, 1);
}

#[test]
fn an_e0_robot_starts_searching_in_its_trace_too() {
    let config = checked("thesis-time-to-find", &[]);
    assert!(record(&config, 5, 1).unwrap().trace.header.start_searching);
    replays_exactly(&config, 5, 1);
}

#[test]
fn a_robot_the_colony_lacks_is_refused() {
    let config = checked("thesis-efficiency", &["run.duration=10"]);
    let e = record(&config, 1, 5).unwrap_err().to_string();
    assert!(e.contains("robots 1 to 4"), "{e}");
    assert!(record(&config, 1, 0).is_err());
}
