//! Campaigns: many runs at once, in parallel, with results that do not depend on how they
//! were spread over threads.
//!
//! Every run is single-threaded and seeded from (master seed, experiment, replicate), so a
//! campaign's results are the same on one thread or many. Paired designs use common random
//! numbers: the base and the control run of a pair share their seed, hence the prey
//! schedule (drawn from its own stream), the robots and every other stream; only the
//! leaving rule differs.

use crate::config::Checked;
use crate::run::{RunOptions, RunResult, run};
use crate::step::RunError;
use preyswarm_world::rng::{Stream, stream, stream_seed};
use rand::RngExt;
#[cfg(feature = "parallel")]
use rayon::prelude::*;

/// The experiments of a campaign, for seeding.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Experiment {
    /// E0, time to find a prey.
    TimeToFind = 0,
    /// E1, FDR against VDR.
    Rules = 1,
    /// E2, efficiency in pairs.
    Efficiency = 2,
}

/// The seed of replicate `replicate` of `experiment` under `master`.
pub fn run_seed(master: u64, experiment: Experiment, replicate: u64) -> u64 {
    stream_seed(master, Stream::Campaign, ((experiment as u64) << 40) | replicate)
}

/// `team` distinct pool numbers out of 1..=`pool`, drawn for pair `pair`, in increasing order.
pub fn draw_team(master: u64, pair: u64, pool: u32, team: u32) -> Vec<u32> {
    let mut rng = stream(master, Stream::Campaign, (0xFFu64 << 40) | pair);
    let mut ids: Vec<u32> = (1..=pool).collect();
    // Partial Fisher–Yates: the first `team` places are a uniform draw without replacement.
    for i in 0..team.min(pool) as usize {
        let j = rng.random_range(i..ids.len());
        ids.swap(i, j);
    }
    let mut t = ids[..team.min(pool) as usize].to_vec();
    t.sort_unstable();
    t
}

pub use crate::progress::Progress;

/// Runs every (configuration, seed) on `threads` threads (all cores when `None`), turns
/// each result into what the caller keeps with `keep(index, configuration, result)` on the
/// worker (so large results need not pile up), and returns them in the order given.
/// Without the `parallel` feature the runs go one after another, with the same results.
#[cfg(feature = "parallel")]
pub fn run_all<T: Send>(
    jobs: &[(Checked, u64)],
    options: RunOptions,
    threads: Option<usize>,
    progress: &Progress,
    keep: impl Fn(usize, &Checked, RunResult) -> T + Sync,
) -> Result<Vec<T>, RunError> {
    let work = || jobs.par_iter().enumerate().map(|(i, job)| run_one(i, job, options, progress, &keep)).collect();
    match threads {
        Some(n) => rayon::ThreadPoolBuilder::new().num_threads(n.max(1)).build().expect("a thread pool").install(work),
        None => work(),
    }
}

/// See the `parallel` version: the same results, one run after another.
#[cfg(not(feature = "parallel"))]
pub fn run_all<T: Send>(
    jobs: &[(Checked, u64)],
    options: RunOptions,
    _threads: Option<usize>,
    progress: &Progress,
    keep: impl Fn(usize, &Checked, RunResult) -> T + Sync,
) -> Result<Vec<T>, RunError> {
    jobs.iter().enumerate().map(|(i, job)| run_one(i, job, options, progress, &keep)).collect()
}

/// Job `i` of [`run_all`]: its run, kept, and a tick of the progress line.
fn run_one<T>(
    i: usize,
    (c, s): &(Checked, u64),
    options: RunOptions,
    progress: &Progress,
    keep: &impl Fn(usize, &Checked, RunResult) -> T,
) -> Result<T, RunError> {
    let r = run(c, *s, options).map(|r| keep(i, c, r));
    progress.tick();
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn teams_are_distinct_pool_members_and_vary_between_pairs() {
        let mut seen = std::collections::BTreeSet::new();
        for pair in 0..50 {
            let t = draw_team(3, pair, 6, 4);
            assert_eq!(t.len(), 4);
            assert!(t.windows(2).all(|w| w[0] < w[1]) && t.iter().all(|&i| (1..=6).contains(&i)));
            seen.insert(t);
        }
        assert!(seen.len() > 5, "only {} different teams", seen.len());
        assert_eq!(draw_team(3, 7, 6, 4), draw_team(3, 7, 6, 4));
    }
}
