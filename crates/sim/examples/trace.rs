//! Prints a second-by-second trace of one run: each robot's state, behaviour, pose and
//! readings. `cargo run -p preyswarm-lab --example trace -- PRESET SEED SECONDS [key=value...]`
use preyswarm_robot::CYCLES_PER_S;
use preyswarm_sim::Sim;
use preyswarm_sim::config::Loaded;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let preset = args.first().map(String::as_str).unwrap_or("thesis-time-to-find");
    let seed: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let seconds: u32 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(300);
    let sets: Vec<String> = args.iter().skip(3).cloned().collect();
    let fail = |e: &dyn std::fmt::Display| -> ! {
        eprintln!("trace: {e}");
        std::process::exit(2)
    };
    let loaded = Loaded::preset(preset, &sets).unwrap_or_else(|e| fail(&e));
    let mut sim = Sim::new(&loaded.config, seed).unwrap_or_else(|e| fail(&e));
    for c in &sim.controllers {
        println!("thresholds {:?}", c.thresholds());
    }
    for q in sim.world.prey() {
        println!("prey at ({:.3}, {:.3}) r={:.3}", q.pos.x, q.pos.y, q.pos.norm());
    }
    for step in 1..=seconds * CYCLES_PER_S {
        sim.step();
        if step % CYCLES_PER_S == 0 || std::env::var("EVERY").is_ok() {
            for (i, c) in sim.controllers.iter().enumerate() {
                let v = sim.world.robot(i);
                println!(
                    "t={:7.1} r{i} {:?} {:?}/{:?} pos=({:.3},{:.3}) |p|={:.3} hd={:.0} hold={} fb={} bb={} pl={:.4}",
                    preyswarm_robot::seconds(step as u64),
                    sim.readings()[i],
                    c.state(),
                    c.behaviour(),
                    v.pos.x,
                    v.pos.y,
                    v.pos.norm(),
                    v.heading.to_degrees().rem_euclid(360.0),
                    v.holding,
                    v.front_bumper,
                    v.back_bumper,
                    c.leaving_probability()
                );
            }
        }
    }
    println!("retrieved {} appeared {}", sim.world.prey_retrieved(), sim.world.prey_appeared());
}
