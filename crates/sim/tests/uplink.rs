//! The log uplink: a log arrives exactly as the robot recorded it, or is reported lost.

use preyswarm_robot::uplink::{
    AckStatus, MAX_PACKET, Packet, Sender, SenderState, UploadHeader, ack_packet, data_packet, parse_data, payloads,
};
use preyswarm_robot::uplink::{LostReason, Outcome, Receiver};
use preyswarm_robot::{Event, EventKind, RuleKind};
use preyswarm_sim::config::Loaded;
use preyswarm_sim::uplink::{Channel, UplinkParams, upload};
use preyswarm_sim::{RunOptions, output, run};
use preyswarm_world::rng::{Stream, stream};
use proptest::prelude::*;

fn header(duration_cycles: u32) -> UploadHeader {
    UploadHeader {
        robot: 3,
        rule: RuleKind::Fdr,
        p_init: 0.033,
        p_min: 0.0015,
        p_max: 0.05,
        delta: 0.005,
        constant_p: 1.0,
        t_l_cycles: 2280,
        duration_cycles,
        own: [0.0; preyswarm_robot::leaving::MAX_OWN],
    }
}

/// Delivers every packet and acknowledgement intact and returns what the base rebuilt.
fn perfect(h: &UploadHeader, log: &[Event]) -> (Outcome, u32) {
    let mut s = Sender::new(h, log, 1000, 10);
    let mut r = Receiver::new();
    let mut now = 0;
    while s.state() == SenderState::Sending {
        let p = s.poll_transmit(now).expect("a packet every turn");
        assert!(p.len() <= MAX_PACKET);
        let ack = r.receive(p.as_bytes()).expect("an acknowledgement for every packet");
        s.handle_ack(ack.as_bytes());
        now += 40;
    }
    assert_eq!(s.state(), SenderState::Delivered);
    (r.outcome(), s.packet_count() as u32)
}

#[test]
fn an_empty_log_is_format_constants_count_and_trailer() {
    let (o, packets) = perfect(&header(0), &[]);
    assert_eq!(packets, 1 + 9 + 1 + 1);
    assert_eq!(o, Outcome::Whole { header: header(0), records: vec![] });
}

#[test]
fn every_event_code_and_the_longest_run_round_trip() {
    // The longest run the configuration allows: 1e8 s = 1e9 control cycles.
    let longest = (preyswarm_sim::config::MAX_DURATION_S * 10.0) as u32;
    let log: Vec<Event> = EventKind::ALL
        .iter()
        .enumerate()
        .map(|(i, &kind)| Event { cycle: i as u32 * 7, kind })
        .chain([Event { cycle: longest, kind: EventKind::Timeout }])
        .collect();
    let (o, packets) = perfect(&header(longest), &log);
    assert_eq!(packets, 12 + EventKind::ALL.len() as u32 + 1);
    assert_eq!(o, Outcome::Whole { header: header(longest), records: log });
    // Every payload fits a packet: 1 sequence byte, at most 5 of payload, 2 of check.
    assert!(payloads(&header(longest), &[]).iter().all(|p| (1..=5).contains(&p.len())));
}

#[test]
fn more_than_256_packets_keep_their_order_through_sequence_wrap_around() {
    let log: Vec<Event> = (0..1000).map(|i| Event { cycle: i * 3, kind: EventKind::ALL[i as usize % 3] }).collect();
    let (o, packets) = perfect(&header(3000), &log);
    assert_eq!(packets, 1012);
    assert_eq!(o, Outcome::Whole { header: header(3000), records: log });
}

#[test]
fn a_silent_link_gets_each_packet_ten_times_one_second_apart_then_the_robot_gives_up() {
    let mut s = Sender::new(&header(0), &[], 1000, 10);
    let mut sent_at = vec![];
    let mut now = 0;
    while s.state() == SenderState::Sending {
        if s.poll_transmit(now).is_some() {
            sent_at.push(now);
        }
        // Nothing comes back; the robot is asked again at every tick of 100 ms.
        now += 100;
    }
    assert_eq!(sent_at, (0..10).map(|k| k * 1000).collect::<Vec<u64>>());
    assert_eq!(s.state(), SenderState::GaveUp);
    assert_eq!(s.packets_sent(), 10);
    assert!((10_000..=10_100).contains(&now), "gave up at {now} ms, after the tenth wait");
}

#[test]
fn an_acknowledgement_sends_the_next_packet_at_once_and_stale_ones_are_ignored() {
    let mut s = Sender::new(&header(0), &[], 1000, 10);
    let p0 = s.poll_transmit(0).unwrap();
    assert_eq!(parse_data(p0.as_bytes()).unwrap().0, 0);
    assert!(s.poll_transmit(500).is_none(), "waits for the acknowledgement");
    s.handle_ack(ack_packet(5, AckStatus::Processed).as_bytes());
    assert!(s.poll_transmit(600).is_none(), "an acknowledgement of another packet changes nothing");
    let mut bad = ack_packet(0, AckStatus::Processed);
    bad.as_bytes_mut()[2] ^= 0x40;
    s.handle_ack(bad.as_bytes());
    assert!(s.poll_transmit(700).is_none(), "a corrupted acknowledgement changes nothing");
    s.handle_ack(ack_packet(0, AckStatus::Processed).as_bytes());
    let p1 = s.poll_transmit(700).unwrap();
    assert_eq!(parse_data(p1.as_bytes()).unwrap().0, 1);
    // A refusal stops the upload.
    s.handle_ack(ack_packet(1, AckStatus::Refused).as_bytes());
    assert_eq!(s.state(), SenderState::GaveUp);
}

#[test]
fn a_repeated_packet_is_acknowledged_again_but_never_taken_twice() {
    let log = vec![Event { cycle: 10, kind: EventKind::Exit }, Event { cycle: 20, kind: EventKind::Timeout }];
    let mut s = Sender::new(&header(20), &log, 1000, 10);
    let mut r = Receiver::new();
    let mut now = 0;
    while s.state() == SenderState::Sending {
        if let Some(p) = s.poll_transmit(now) {
            // Every packet arrives twice; the first acknowledgement of each is lost.
            let _lost = r.receive(p.as_bytes());
            if let Some(a) = r.receive(p.as_bytes()) {
                s.handle_ack(a.as_bytes());
            }
        }
        now += 100;
    }
    assert_eq!(r.outcome(), Outcome::Whole { header: header(20), records: log });
}

#[test]
fn a_log_cut_short_is_reported_lost_with_what_arrived() {
    let log: Vec<Event> = (0..5).map(|i| Event { cycle: i, kind: EventKind::Exit }).collect();
    let all = payloads(&header(5), &log);
    let mut r = Receiver::new();
    // Everything but the trailer.
    for (i, p) in all[..all.len() - 1].iter().enumerate() {
        r.receive(data_packet(i as u8, p).as_bytes()).unwrap();
    }
    assert!(!r.is_complete());
    assert_eq!(r.outcome(), Outcome::Lost(LostReason::Incomplete { packets: 16, records: 5, announced: Some(5) }));
}

#[test]
fn a_corruption_that_passes_a_packet_check_is_caught_by_the_trailer() {
    let log = vec![Event { cycle: 10, kind: EventKind::Exit }, Event { cycle: 25, kind: EventKind::Retrieval }];
    let mut all = payloads(&header(25), &log);
    // Alter a record's time and re-seal its packet, as a corruption that happens to match
    // the CRC-16 would look.
    all[12][1] ^= 0x04;
    let mut r = Receiver::new();
    for (i, p) in all.iter().enumerate() {
        r.receive(data_packet(i as u8, p).as_bytes());
    }
    assert_eq!(r.outcome(), Outcome::Lost(LostReason::ChecksumMismatch));
}

#[test]
fn an_unknown_format_is_refused() {
    let mut r = Receiver::new();
    let ack = r.receive(data_packet(0, &[9]).as_bytes()).unwrap();
    assert_eq!(preyswarm_robot::uplink::parse_ack(ack.as_bytes()), Some((0, AckStatus::Refused)));
    assert!(matches!(r.outcome(), Outcome::Lost(LostReason::Malformed(_))));
}

fn arb_log() -> impl Strategy<Value = Vec<Event>> {
    prop::collection::vec((0u32..5000, 0usize..3), 0..80).prop_map(|steps| {
        let mut cycle = 0u32;
        steps
            .into_iter()
            .map(|(d, k)| {
                cycle += d;
                Event { cycle, kind: EventKind::ALL[k] }
            })
            .collect()
    })
}

proptest! {
    // A fixed seed: the suite explores the same cases on every machine and every run.
    #![proptest_config(ProptestConfig {
        cases: 400,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5EED_1AB5),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Over random logs, loss and corruption patterns: the base has exactly the robot's
    /// log, or reports it lost; no record is ever duplicated, reordered or altered.
    #[test]
    fn the_base_rebuilds_the_log_exactly_or_reports_it_lost(
        log in arb_log(),
        loss in 0.0f64..0.6,
        corruption in 0.0f64..0.5,
        ack_loss in 0.0f64..0.6,
        ack_corruption in 0.0f64..0.5,
        tries in 1u32..12,
        seed in any::<u64>(),
        rule in 0..RuleKind::ALL.len(),
    ) {
        let params =
            UplinkParams { loss, corruption, ack_loss: Some(ack_loss), ack_corruption, tries, ..UplinkParams::default() };
        // Every rule: formats 1 and 2 alike.
        let leaving = preyswarm_robot::LeavingParams { rule: RuleKind::ALL[rule], ..Default::default() };
        let h = UploadHeader::new(3, &leaving, 2280, log.last().map_or(0, |e| e.cycle));
        let mut channel = Channel::new(params, stream(seed, Stream::Uplink, 0));
        let report = upload(&h, &log, &params, &mut channel);
        match report.outcome {
            Outcome::Whole { header, records } => {
                prop_assert_eq!(header, h);
                prop_assert_eq!(records, log);
            }
            Outcome::Lost(_) => {}
        }
        prop_assert!(report.packets_sent <= report.packets * tries);
        if report.robot_delivered {
            prop_assert!(report.packets_sent >= report.packets);
        }
    }

    /// Bounded version of the fuzz target `base_receiver`: any bytes, in any order, never
    /// make the base panic, and whatever it accepts passed every check.
    #[test]
    fn the_base_survives_arbitrary_packets(
        packets in prop::collection::vec(
            prop_oneof![
                // Raw bytes: almost all fail the check.
                prop::collection::vec(any::<u8>(), 0..12),
                // Sealed packets with any sequence byte and payload: they reach the parser.
                (0u8..24, prop::collection::vec(any::<u8>(), 1..=5)).prop_map(|(seq, p)| data_packet(seq, &p).as_bytes().to_vec()),
                // Well-formed payloads of the format, in a plausible place.
                (0u8..24, 0u8..3, any::<u32>()).prop_map(|(seq, k, v)| {
                    let tag = [1u8, 0x10, 0x20][k as usize];
                    let b = v.to_le_bytes();
                    data_packet(seq, &[if (1..=9).contains(&seq) { seq } else { tag }, b[0], b[1], b[2], b[3]]).as_bytes().to_vec()
                }),
            ],
            0..60,
        )
    ) {
        let mut r = Receiver::new();
        for p in &packets {
            if let Some(ack) = r.receive(p) {
                prop_assert!(ack.len() <= MAX_PACKET);
            }
        }
        if let Outcome::Whole { records, .. } = r.outcome() {
            prop_assert!(records.windows(2).all(|w| w[0].cycle <= w[1].cycle));
        }
    }

    /// Bounded version of the fuzz target `config_loader`: any text is a configuration or
    /// an error, never a panic.
    #[test]
    fn the_configuration_loader_survives_arbitrary_text(text in "(\\PC|\n){0,400}", key in "[a-z_.]{1,30}", value in "\\PC{0,20}") {
        if let Ok(l) = Loaded::from_text(&text, preyswarm_sim::config::Source::File("fuzz.toml".into()), &[]) {
            let again = Loaded::from_text(&l.config.to_toml(), preyswarm_sim::config::Source::File("again.toml".into()), &[]).unwrap();
            prop_assert_eq!(again.config, l.config);
        }
        let _ = Loaded::from_text("", preyswarm_sim::config::Source::File("fuzz.toml".into()), &[format!("{key}={value}")]);
    }
}

#[test]
fn with_a_perfect_link_the_uploaded_logs_give_the_same_outputs_as_direct_logs() {
    let dir = std::env::temp_dir().join(format!("preyswarm-uplink-{}", std::process::id()));
    let mut files = vec![];
    for sets in [
        vec!["uplink.enabled=false"],
        vec!["uplink.loss=0", "uplink.corruption=0", "uplink.ack_loss=0", "uplink.ack_corruption=0"],
        vec![],
    ] {
        let sets: Vec<String> = sets.into_iter().map(String::from).collect();
        let l = Loaded::preset("thesis-efficiency", &sets).unwrap();
        let r = run(&l.config, 21, RunOptions::default()).unwrap();
        let d = dir.join(files.len().to_string());
        output::write_run(&d, output::Existing::Replace, &l, &r).unwrap();
        files.push((std::fs::read(d.join("events.csv")).unwrap(), std::fs::read(d.join("timeseries.csv")).unwrap(), r));
    }
    assert_eq!(files[0].0, files[1].0);
    assert_eq!(files[0].1, files[1].1);
    // The default link is lossy, but with 10 tries these short logs get through.
    assert_eq!(files[0].0, files[2].0);
    assert!(files[2].2.robots.iter().all(|r| r.upload.as_ref().unwrap().whole));
    assert!(
        files[2].2.robots.iter().any(|r| {
            let u = r.upload.as_ref().unwrap();
            u.packets_sent > u.packets
        }),
        "some packets were resent"
    );
    assert!(files[0].2.robots.iter().all(|r| r.upload.is_none()));
}

#[test]
fn a_lost_log_is_named_and_left_out_of_the_analysis() {
    let sets: Vec<String> = ["uplink.loss=0.6", "uplink.tries=2"].into_iter().map(String::from).collect();
    let l = Loaded::preset("thesis-efficiency", &sets).unwrap();
    let r = run(&l.config, 5, RunOptions::default()).unwrap();
    let lost = r.logs_lost();
    assert!(!lost.is_empty(), "at this loss some log is lost");
    let summary = output::summary_json(&r);
    let named: Vec<&str> = summary["logs_lost"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    assert_eq!(named, lost);
    for robot in &r.robots {
        let u = robot.upload.as_ref().unwrap();
        assert_eq!(robot.exits.is_some(), u.whole);
        if !u.whole {
            assert!(u.lost_reason.is_some());
            assert!(r.events().iter().all(|e| r.robots[e.robot].name != robot.name), "no event of a lost log");
        }
    }
    // The colony's duty time counts only the logs that arrived.
    let arrived: f64 = r.robots.iter().filter_map(|x| x.duty_time_s).sum();
    assert!((arrived - r.duty_time_s).abs() < 1e-6);
}

/// A run with lost logs (no counts, an upload's lost reason), a log that overflowed, and
/// whole ones: every kind of robot record.
fn lossy_run() -> preyswarm_sim::RunResult {
    let sets: Vec<String> =
        ["uplink.loss=0.1", "uplink.tries=2", "controller.log_capacity=10"].into_iter().map(String::from).collect();
    let l = Loaded::preset("thesis-efficiency", &sets).unwrap();
    let r = run(&l.config, 5, RunOptions::default()).unwrap();
    assert!(!r.logs_lost().is_empty() && r.robots.iter().any(|x| x.log_dropped > 0));
    r
}

#[test]
fn summary_and_events_written_a_record_at_a_time_are_the_files_built_whole() {
    let r = lossy_run();
    let mut streamed = Vec::new();
    output::write_summary_json(&r, &mut streamed).unwrap();
    let whole = serde_json::to_string_pretty(&output::summary_json(&r)).unwrap() + "\n";
    assert_eq!(String::from_utf8(streamed).unwrap(), whole);
    let mut streamed = Vec::new();
    output::write_events_csv(&r, &mut streamed).unwrap();
    let mut rows = String::from("time_s,robot,event\n");
    for e in r.events() {
        let t = e.cycle as f64 / 10.0;
        rows += &format!("{t:.1},{},{}\n", r.robots[e.robot].name, e.kind.name());
    }
    assert!(rows.lines().count() > 5);
    assert_eq!(String::from_utf8(streamed).unwrap(), rows);
}

#[test]
fn the_robot_summary_table_holds_each_robot_s_figures_of_summary_json() {
    let r = lossy_run();
    let mut bytes = Vec::new();
    output::write_robot_summary_csv(&r, &mut bytes).unwrap();
    let mut table = csv::Reader::from_reader(bytes.as_slice());
    let columns: Vec<String> = table.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(columns, output::ROBOT_SUMMARY_COLUMNS);
    let summary = output::summary_json(&r);
    let robots = summary["robots"].as_array().unwrap();
    let rows: Vec<csv::StringRecord> = table.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), robots.len());
    // Where each column's value sits in the robot's record of summary.json.
    let pointer = |c: &str| match c {
        "robot" => "/name".to_string(),
        "b_t" | "p_t" | "n_t" | "front_sd" | "back_sd" => format!("/thresholds/{c}"),
        "front_gain" | "front_offset" | "front_noise" | "back_gain" | "back_noise" | "speed" | "grip_loss" => {
            format!("/traits/{c}")
        }
        _ => match c.strip_prefix("upload_") {
            Some(k) => format!("/upload/{k}"),
            None => format!("/{c}"),
        },
    };
    let mut empty = 0;
    for (row, robot) in rows.iter().zip(robots) {
        for (c, field) in columns.iter().zip(row) {
            // Absent from the JSON when 0 (log_dropped), or null: an empty field.
            let v = robot.pointer(&pointer(c)).cloned().unwrap_or(if c == "log_dropped" {
                serde_json::json!(0)
            } else {
                serde_json::Value::Null
            });
            match &v {
                serde_json::Value::Null => {
                    assert_eq!(field, "", "{c}");
                    empty += 1;
                }
                serde_json::Value::String(s) => assert_eq!(field, s, "{c}"),
                serde_json::Value::Bool(b) => assert_eq!(field, b.to_string(), "{c}"),
                // The same number, in the same text.
                serde_json::Value::Number(n) => assert_eq!(field, n.to_string(), "{c}"),
                other => panic!("{c}: {other}"),
            }
        }
    }
    assert!(empty > 0, "a lost log's counts are empty fields");
}

#[test]
fn packets_never_exceed_eight_bytes() {
    let log: Vec<Event> = (0..50).map(|i| Event { cycle: u32::MAX - 50 + i, kind: EventKind::Retrieval }).collect();
    let s = Sender::new(&header(u32::MAX), &log, 1000, 10);
    assert_eq!(s.packet_count(), 62);
    let _: Option<Packet> = Packet::from_bytes(&[0; MAX_PACKET]);
}
