//! E2 task allocation: foragers and loafers by the leaving probability at the end of the
//! base runs, and how its distribution spreads over time.

use super::{E2, FORAGER_BOUNDARY};
use crate::analysis::common::f;
use crate::logs::{natural, p_at};
use crate::stats::{self, quantile};
use preyswarm_report::{Figure, Item, PALETTE, Plot, Section, Table, line};
use preyswarm_robot::CYCLES_PER_S;
use std::collections::BTreeMap;

/// What the allocation analysis found.
#[derive(Clone, Debug, PartialEq)]
pub struct Allocation {
    /// Pairs whose base run has at least one forager and one loafer.
    pub split_pairs: usize,
    /// Share of final P_l observations at or below the boundary.
    pub loafer_share: f64,
    /// Final P_l observations at or below the boundary, and in all.
    pub loafers: (u64, u64),
    /// The test of division within colonies on the base runs' final P_l (`None` with
    /// fewer than two colonies of two robots, or no spread at all).
    pub division: Option<stats::DivisionTest>,
    /// Per robot of the pool (by its natural sort key): runs, runs as forager, as loafer.
    pub per_robot: BTreeMap<(String, u64), [u64; 3]>,
}

/// Random deals of the division test, and bootstrap resamples of its effect.
const DIVISION_DEALS: u64 = 9999;
const DIVISION_RESAMPLES: u32 = 2000;

/// The task-allocation section; `seed` seeds the division test's deals and bootstrap.
pub fn allocation(e: &E2<'_>, seed: u64) -> (Section, Allocation) {
    let (pairs, duration, n) = (e.pairs, e.duration, e.pairs.len());
    let mut pl_final = Table::new(
        "e2_pl_final",
        &format!(
            "Each robot's P_l at {duration:.0} s in the base runs, replayed from its log, and its class (forager above {FORAGER_BOUNDARY}, loafer below)."
        ),
        &["pair", "robot", "p_l", "class"],
        false,
    );
    let mut alloc = Table::new(
        "e2_allocation",
        "Foragers and loafers in each pair's base run.",
        &["pair", "foragers", "loafers"],
        true,
    );
    let mut all_final = Vec::new();
    let mut colonies: Vec<stats::Colony> = Vec::with_capacity(n);
    // Each robot's identity across pairs: its name.
    let mut ids: BTreeMap<&str, usize> = BTreeMap::new();
    let mut per_robot: BTreeMap<(String, u64), [u64; 3]> = BTreeMap::new();
    let end_cycle = (duration * CYCLES_PER_S as f64) as u32;
    let mut split = 0;
    // Each base-run robot's P_l, replayed once from its log.
    let replays: Vec<Vec<Vec<(u32, f64)>>> =
        pairs.iter().map(|p| p.base.robots.iter().map(|r| p.base.replay_p_leave(r)).collect()).collect();
    for (i, p) in pairs.iter().enumerate() {
        let (mut fo, mut lo) = (0, 0);
        let mut colony = Vec::with_capacity(p.base.robots.len());
        for (r, replay) in p.base.robots.iter().zip(&replays[i]) {
            let v = p_at(replay, end_cycle);
            all_final.push(v);
            let next = ids.len();
            colony.push((*ids.entry(r.name.as_str()).or_insert(next), v));
            let forager = v > FORAGER_BOUNDARY;
            if forager {
                fo += 1
            } else {
                lo += 1
            }
            pl_final.push(vec![
                (i + 1).to_string(),
                r.name.clone(),
                f(v, 4),
                if forager { "forager" } else { "loafer" }.into(),
            ]);
            let key = natural(&r.name);
            let e = per_robot.entry(key).or_insert([0; 3]);
            e[0] += 1;
            e[if forager { 1 } else { 2 }] += 1;
        }
        colonies.push(colony);
        if fo > 0 && lo > 0 {
            split += 1;
        }
        alloc.push(vec![(i + 1).to_string(), fo.to_string(), lo.to_string()]);
    }
    let below = all_final.iter().filter(|&&v| v <= FORAGER_BOUNDARY).count();
    let share = if all_final.is_empty() { 0.0 } else { below as f64 / all_final.len() as f64 };
    let share_ci = stats::wilson95(below as u64, all_final.len() as u64);
    let (division, div_t, div_par) = division(&colonies, ids.len(), duration, seed);
    let p_max = pairs.first().map_or(0.05, |p| p.base.leaving.p_max);
    let bins = 20usize;
    let width = p_max / bins as f64;
    let mut counts = vec![0u32; bins];
    for &v in &all_final {
        counts[((v / width) as usize).min(bins - 1)] += 1;
    }
    let hist = Plot::new(
        &format!("P_l at {duration:.0} s, base runs"),
        "leaving probability P_l",
        "robots",
        (0.0, p_max),
        (0.0, counts.iter().copied().max().unwrap_or(1) as f64 * 1.15 + 0.5),
    )
    .with(Item::Bars {
        label: Some(format!("{} observations", all_final.len())),
        bars: counts.iter().enumerate().map(|(k, &c)| (k as f64 * width, (k + 1) as f64 * width, c as f64)).collect(),
        color: PALETTE[0].into(),
    })
    .with(Item::VLine {
        label: Some(format!("forager boundary {FORAGER_BOUNDARY}")),
        x: FORAGER_BOUNDARY,
        color: PALETTE[1].into(),
    });
    let (over, dist) = over_time(&replays, duration, p_max);
    let allocation = Section {
        id: "e2-allocation".into(),
        title: "E2 — Task allocation".into(),
        paragraphs: vec![
            format!(
                "At {duration:.0} s, {below} of {} robot observations in the base runs ({:.0} %{}) have P_l at or below {FORAGER_BOUNDARY} (loafers); {split} of {n} pairs contain both a forager and a loafer.",
                all_final.len(),
                100.0 * share,
                share_ci.map_or(String::new(), |(a, b)| format!(
                    ", Wilson 95 % interval {:.0}–{:.0} %, which treats the robots of a pair as independent",
                    100.0 * a,
                    100.0 * b
                ))
            ),
            div_par,
        ],
        tables: vec![alloc, div_t, over, pl_final],
        figures: vec![Figure {
            name: "e2_allocation".into(),
            caption: format!(
                "Left: histogram of every robot's P_l at {duration:.0} s in the base runs, with the forager/loafer boundary. Right: how the distribution of P_l spreads from the common start (P_init) to 1800 s — median, interquartile and 10–90 % bands."
            ),
            panels: vec![hist, dist],
            columns: 2,
        }],
    };
    (
        allocation,
        Allocation {
            split_pairs: split,
            loafer_share: share,
            loafers: (below as u64, all_final.len() as u64),
            division,
            per_robot,
        },
    )
}

/// The test of division within colonies on the base runs' final P_l (`robots` identities),
/// its table and its paragraph.
fn division(
    colonies: &[stats::Colony],
    robots: usize,
    duration: f64,
    seed: u64,
) -> (Option<stats::DivisionTest>, Table, String) {
    let division = stats::division_test(colonies, robots, DIVISION_DEALS, DIVISION_RESAMPLES, seed);
    let mut div_t = Table::new(
        "e2_division",
        &format!(
            "Division within colonies: W, the mean over the base runs of the variance of their robots' P_l at {duration:.0} s; E0[W], its expectation when each robot's P_l are dealt at random among its own runs (each robot keeps its own distribution and its colonies; only the link between teammates' fates is broken); the effect ρ = 1 − W/E0[W], the correlation between teammates beyond what each robot brings (below 0: divided colonies), with its bootstrap 95 % interval over pairs; and the one-sided p-value, the share of {} such deals (the observed one included) with W at least the observed.",
            DIVISION_DEALS + 1
        ),
        &["colonies", "within_variance", "expected_within_variance", "rho", "ci_low", "ci_high", "p", "deals"],
        true,
    );
    if let Some(d) = &division {
        div_t.push(vec![
            d.colonies.to_string(),
            format!("{:.6e}", d.within),
            format!("{:.6e}", d.expected),
            f(d.rho, 4),
            d.ci.map_or(String::new(), |c| f(c.0, 4)),
            d.ci.map_or(String::new(), |c| f(c.1, 4)),
            f(d.p, 5),
            d.permutations.to_string(),
        ]);
    }
    let paragraph = match &division {
        Some(d) => format!(
            "Division within colonies: teammates' final P_l are correlated at ρ = {:.3}{} beyond what each robot brings, over {} colonies; one-sided p = {:.4} for a division (ρ below 0). Robots that differ in ability, and teams of distinct robots, spread a colony's P_l by themselves, and pooling every robot's P_l would find two classes even where whole colonies end alike; so the test deals each robot's own P_l among its own runs, which keeps both, and asks whether one robot's foraging goes with its teammates' loafing.",
            d.rho,
            d.ci.map_or(String::new(), |(a, b)| format!(" (95 % interval {a:.3} to {b:.3})")),
            d.colonies,
            d.p
        ),
        None => "Division within colonies: no test (fewer than two colonies of two robots, or no robot whose P_l differs between its runs).".into(),
    };
    (division, div_t, paragraph)
}

/// The distribution of P_l over all robots of all base runs (`replays`), every 100 s from
/// 0 to 1800 s: its quantiles' table and their figure.
fn over_time(replays: &[Vec<Vec<(u32, f64)>>], duration: f64, p_max: f64) -> (Table, Plot) {
    let mut over = Table::new(
        "e2_pl_over_time",
        "Distribution of P_l over all robots of all base runs, every 100 s from 0 to 1800 s: quantiles.",
        &["time_s", "min", "q10", "q25", "median", "q75", "q90", "max"],
        true,
    );
    let (mut med, mut iqr, mut dec) = (Vec::new(), Vec::new(), Vec::new());
    let horizon = duration.min(1800.0) as u32;
    for t in (0..=horizon).step_by(100) {
        let mut v: Vec<f64> = replays.iter().flatten().map(|replay| p_at(replay, t * CYCLES_PER_S)).collect();
        if v.is_empty() {
            continue;
        }
        v.sort_by(f64::total_cmp);
        let q: Vec<f64> = [0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0].iter().map(|&q| quantile(&v, q)).collect();
        over.push(std::iter::once(t.to_string()).chain(q.iter().map(|x| f(*x, 4))).collect());
        let tf = t as f64;
        med.push((tf, q[3]));
        iqr.push((tf, q[2], q[4]));
        dec.push((tf, q[1], q[5]));
    }
    let dist = Plot::new(
        "Distribution of P_l over time, base runs",
        "time (s)",
        "leaving probability P_l",
        (0.0, horizon as f64),
        (0.0, p_max * 1.1),
    )
    .with(Item::Band { label: Some("10–90 % of robots".into()), points: dec, color: PALETTE[5].into() })
    .with(Item::Band { label: Some("25–75 %".into()), points: iqr, color: PALETTE[0].into() })
    .with(line("median", med, PALETTE[0]))
    .with(Item::HLine { label: Some("forager boundary".into()), y: FORAGER_BOUNDARY, color: PALETTE[1].into() });
    (over, dist)
}
