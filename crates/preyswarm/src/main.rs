//! The `preyswarm` command line.

use anyhow::{Context, Result, anyhow, bail};
use clap::{Args, Parser, Subcommand};
use preyswarm_report::Report;
use preyswarm_sim::config::{Checked, Loaded};
use preyswarm_sim::{bench, output, presets};
use preyswarm_study::{model, reproduce};
use std::path::PathBuf;
use std::process::ExitCode;

/// `println!` that ends the program quietly when standard output is closed (as by
/// `preyswarm ... | head`) instead of panicking.
/// Prints a line on standard output. A failed write (a full disk, a closed pipe) is kept,
/// nothing more is printed, and the command still finishes its files; it then exits 1
/// ([`stdout_failed`]), never 0.
macro_rules! out {
    () => { out!("") };
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        if !$crate::STDOUT_FAILED.load(std::sync::atomic::Ordering::Relaxed)
            && let Err(e) = writeln!(std::io::stdout(), $($arg)*)
        {
            $crate::stdout_failed(e);
        }
    }};
}
pub(crate) use out;

/// `--threads`: 1 to 1024.
fn threads(s: &str) -> std::result::Result<usize, String> {
    let n: usize = s.parse().map_err(|_| format!("`{}` is not a whole number", preyswarm_sim::config::shorten(s)))?;
    if (1..=1024).contains(&n) { Ok(n) } else { Err(format!("{n} threads: give 1 to 1024")) }
}

/// `--seed`: 0 to 2⁶³ − 1, the whole numbers a configuration file can hold (TOML's), so
/// that every seed given on the command line can also be written in a file and a manifest.
fn seed(s: &str) -> std::result::Result<u64, String> {
    let n: u64 = s.parse().map_err(|_| format!("`{}` is not a whole number", preyswarm_sim::config::shorten(s)))?;
    if n <= i64::MAX as u64 { Ok(n) } else { Err(format!("{n}: give 0 to {}", i64::MAX)) }
}

/// A count flag bounded to `1..=max`.
fn bounded(s: &str, max: u32) -> std::result::Result<u32, String> {
    let n: u32 = s.parse().map_err(|_| format!("`{}` is not a whole number", preyswarm_sim::config::shorten(s)))?;
    if (1..=max).contains(&n) { Ok(n) } else { Err(format!("{n}: give 1 to {max}")) }
}

/// A number of seconds bounded to `(0, max]`, finite.
fn seconds(s: &str, max: f64) -> std::result::Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("`{}` is not a number", preyswarm_sim::config::shorten(s)))?;
    if v.is_finite() && v > 0.0 && v <= max {
        Ok(v)
    } else {
        Err(format!("{v} s: give a number of seconds in (0, {max}]"))
    }
}

/// Whether a write to standard output has failed.
static STDOUT_FAILED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
static STDOUT_ERROR: std::sync::Mutex<Option<String>> = std::sync::Mutex::new(None);

/// Records that standard output failed with `e`.
fn stdout_failed(e: std::io::Error) {
    STDOUT_FAILED.store(true, std::sync::atomic::Ordering::Relaxed);
    if let Ok(mut m) = STDOUT_ERROR.lock() {
        m.get_or_insert_with(|| e.to_string());
    }
}

/// Where a command writes its directory and whether an occupied one may be replaced: the
/// `--out` given is refused if it holds other outputs, unless `--force`; the default one is
/// replaced when it holds a complete output that `same` recognises (the same command, and
/// for a run the same configuration and seed).
fn write_out<'a>(
    given: Option<&PathBuf>,
    default: &str,
    force: bool,
    same: &dyn Fn(&serde_json::Value) -> bool,
    files: impl IntoIterator<Item = (&'a str, &'a [u8])>,
) -> Result<PathBuf> {
    let dir = given.cloned().unwrap_or_else(|| PathBuf::from(default));
    output::write_files(&dir, existing(force, given, same), files)?;
    Ok(dir)
}

/// What to do with an occupied output directory: replace it with `--force`, refuse a
/// directory the user named, and replace a default-named one only if it holds the same
/// work (`same` reads its manifest).
fn existing<'a>(
    force: bool,
    given: Option<&PathBuf>,
    same: &'a dyn Fn(&serde_json::Value) -> bool,
) -> output::Existing<'a> {
    match (force, given) {
        (true, _) => output::Existing::Replace,
        (false, Some(_)) => output::Existing::Refuse,
        (false, None) => output::Existing::ReplaceIf(same),
    }
}

mod help;
mod sweep_cmd;
mod view;

/// `--version`: the version, the commit it was built from, the target and the profile.
static LONG_VERSION: std::sync::LazyLock<String> = std::sync::LazyLock::new(preyswarm_sim::provenance::long_version);

#[derive(Parser)]
#[command(
    name = "preyswarm",
    version = LONG_VERSION.as_str(),
    about = "Simulate a colony of MindS-bots foraging for prey and adapting their leaving probability."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one experiment and write its outputs to a directory.
    Run(RunArgs),
    /// List the built-in presets.
    Presets,
    /// Print the fully resolved configuration of a preset or file as TOML, each key with a
    /// comment giving its meaning, unit, allowed values and provenance.
    Config(ConfigArgs),
    /// Measure simulation throughput in robot-seconds per wall-second, and memory per robot.
    Bench(BenchArgs),
    /// `bench`'s probe of one run's memory and set-up and end times (JSON on stdout).
    #[command(hide = true)]
    BenchFootprint(FootprintArgs),
    /// Measure the log uplink: logs delivered whole, upload time and altered logs against loss.
    Uplink(UplinkArgs),
    /// Run the study's whole campaign (E0, E1, E2) and write the report.
    Reproduce(ReproduceArgs),
    /// The E2 analyses of paired run directories from anywhere, and E0 from measured trials.
    Analyse(AnalyseArgs),
    /// The model of Section 1.2: the optimal number of foragers.
    #[command(after_long_help = help::model())]
    Model(ModelArgs),
    /// The macroscopic model: rate equations of the colony against its simulation, and X̂.
    Macro(MacroArgs),
    /// The experimenter's sheet of a run on real robots: when and where to put each prey.
    Schedule(ScheduleArgs),
    /// The base station: receive the robots' log uploads from a serial IR tower into a run
    /// directory.
    Base(BaseArgs),
    /// The record sheets of a day with robots: E0 trials timed by hand, prey counted.
    #[command(subcommand)]
    Sheet(SheetKind),
    /// Turn a filled record sheet into the files calibrate and analyse read.
    #[command(subcommand)]
    Import(ImportKind),
    /// Record one robot's control cycles to replay on its firmware, or check a replay.
    #[command(after_long_help = help::trace())]
    Trace(TraceArgs),
    /// Watch a colony in the browser, live or replayed from `run --record`.
    View(ViewArgs),
    /// Which model parameters matter: Morris screening, then Sobol' indices, over campaigns.
    #[command(after_long_help = help::sensitivity())]
    Sensitivity(SensitivityArgs),
    /// Fit the model's free parameters to measured data (E0 trials, colony runs).
    #[command(after_long_help = help::calibrate())]
    Calibrate(CalibrateArgs),
    /// Run a plan's points and replicates (resumable, in shards, on Slurm) into a table.
    #[command(after_long_help = help::sweep())]
    Sweep(sweep_cmd::SweepArgs),
    /// Merge the directories of a sweep's shards into one sweep directory.
    Merge(sweep_cmd::MergeArgs),
    /// Print a shell's completion script: `preyswarm completions bash > preyswarm.bash`.
    Completions(CompletionsArgs),
    /// Print a manual page (roff): `preyswarm man | man -l -`, `preyswarm man run`.
    Man(ManArgs),
}

#[derive(Args)]
struct CompletionsArgs {
    /// The shell.
    shell: clap_complete::Shell,
}

#[derive(Args)]
struct ManArgs {
    /// The subcommand whose page to print (default: the page of preyswarm itself).
    command: Option<String>,
}

/// `preyswarm completions SHELL`: the script on standard output.
fn completions_cmd(a: &CompletionsArgs) -> Result<()> {
    use clap::CommandFactory as _;
    let mut script = Vec::new();
    clap_complete::generate(a.shell, &mut Cli::command(), "preyswarm", &mut script);
    out!("{}", String::from_utf8_lossy(&script).trim_end());
    Ok(())
}

/// `preyswarm man [COMMAND]`: the manual page of preyswarm or of one subcommand.
fn man_cmd(a: &ManArgs) -> Result<()> {
    use clap::CommandFactory as _;
    let root = Cli::command();
    let page = match &a.command {
        None => root,
        Some(name) => {
            let Some(sub) = root.find_subcommand(name) else {
                let names: Vec<&str> = root.get_subcommands().map(|c| c.get_name()).collect();
                bail!("no subcommand `{name}`; the subcommands are: {}", names.join(", "));
            };
            let full = format!("preyswarm-{name}");
            sub.clone()
                .name(full.clone())
                .bin_name(format!("preyswarm {name}"))
                .display_name(full)
                .version(LONG_VERSION.as_str())
        }
    };
    let mut roff = Vec::new();
    clap_mangen::Man::new(page).render(&mut roff)?;
    out!("{}", String::from_utf8_lossy(&roff).trim_end());
    Ok(())
}

#[derive(Args)]
struct CalibrateArgs {
    /// The plan: a TOML file naming the targets (measured E0 trials or their mean, colony
    /// runs or their averages), the parameters with their bounds, and the optimiser's
    /// budget (every key: below, with --help). Paths in it are relative to it.
    #[arg(required_unless_present = "preset", conflicts_with = "preset")]
    plan: Option<PathBuf>,
    /// A built-in plan instead of a file: `thesis` fits the thesis's E0 and control colony.
    #[arg(long)]
    preset: Option<String>,
    /// Output directory: report, trace, figure, calibrated configurations, manifest
    /// (default: calibration).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the output directory whole if it already holds other outputs.
    #[arg(long)]
    force: bool,
    /// Only simulate the plan's starting values and print each target's distance term.
    #[arg(long)]
    evaluate: bool,
    /// Overrides applied before the plan's parameters (`key=value`, repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Refits for the uncertainty, instead of the plan's number.
    #[arg(long)]
    refits: Option<u32>,
    /// Threads (default: all cores, at most 1024); the results do not depend on it.
    #[arg(long, value_parser = threads)]
    threads: Option<usize>,
    /// Print nothing but errors: no progress, no results on the terminal.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Args)]
struct SensitivityArgs {
    /// The plan: a TOML file naming the outputs, the factors with their ranges, the
    /// campaign of each point and the designs (every key: below, with --help).
    #[arg(required_unless_present = "preset", conflicts_with = "preset")]
    plan: Option<PathBuf>,
    /// A built-in plan instead of a file: `thesis` screens the model's free parameters.
    #[arg(long)]
    preset: Option<String>,
    /// Report directory (default: sensitivity).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the output directory whole if it already holds other outputs.
    #[arg(long)]
    force: bool,
    /// Threads (default: all cores, at most 1024); the results do not depend on it.
    #[arg(long, value_parser = threads)]
    threads: Option<usize>,
    /// Print nothing but errors: no progress, no results on the terminal.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Args)]
struct ConfigArgs {
    #[command(flatten)]
    source: Source,
    /// Print every key with its value, unit, provenance (thesis, calibrated or our choice)
    /// and meaning, instead of the TOML.
    #[arg(long)]
    explain: bool,
    /// With --explain: as a Markdown table.
    #[arg(long, requires = "explain")]
    markdown: bool,
}

#[derive(Args)]
struct ViewArgs {
    #[command(flatten)]
    source: Source,
    /// The seed of the first run.
    #[arg(long, value_parser = seed)]
    seed: Option<u64>,
    /// Play back a run directory written by `preyswarm run --record`.
    #[arg(long, conflicts_with_all = ["preset", "file"])]
    replay: Option<PathBuf>,
    /// Port on 127.0.0.1 (0 picks a free one).
    #[arg(long, default_value_t = 7878)]
    port: u16,
    /// Threads the live run's step is spread over (as `run --threads`: by default every
    /// core from 10000 robots, 1 below).
    #[arg(long, value_parser = threads)]
    threads: Option<usize>,
}

#[derive(Args)]
struct ReproduceArgs {
    /// Pairs of base and control runs in E2.
    #[arg(long, default_value_t = 10)]
    pairs: u32,
    /// The master seed.
    #[arg(long, value_parser = seed, default_value_t = 1)]
    seed: u64,
    /// Report directory (default: report).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the output directory whole if it already holds other outputs.
    #[arg(long)]
    force: bool,
    /// Threads (default: all cores, at most 1024); the results do not depend on it.
    #[arg(long, value_parser = threads)]
    threads: Option<usize>,
    /// Override a key in every run of the campaign, e.g. `--set uplink.loss=0.2`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Print nothing but errors: no progress, no results on the terminal.
    #[arg(long, short)]
    quiet: bool,
    /// Run E0 first and give E1 and E2 the T_L it implies (its geometric median), as the
    /// thesis's protocol did; without it T_L stays 228 s.
    #[arg(long)]
    t_l_from_e0: bool,
    /// Also run the campaign under this many master seeds (the given one and those after
    /// it) and report each headline figure's 2.5–50–97.5 % range across them.
    #[arg(long)]
    campaigns: Option<u32>,
}

#[derive(Args)]
struct AnalyseArgs {
    /// Run directories of the base runs (each with an events.csv).
    #[arg(long, num_args = 1.., required_unless_present = "e0")]
    base: Vec<PathBuf>,
    /// Run directories of the control runs, paired with the base runs in order.
    #[arg(long, num_args = 1.., required_unless_present = "e0")]
    control: Vec<PathBuf>,
    /// E0 trials measured on robots: a CSV with columns time_s and found (and optionally
    /// robot); the report fits them as it fits simulated trials.
    #[arg(long, value_name = "TRIALS.csv")]
    e0: Option<PathBuf>,
    /// Report directory (default: analysis).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the output directory whole if it already holds other outputs.
    #[arg(long)]
    force: bool,
    /// Seed of the Monte Carlo permutation tests and the bootstrap intervals.
    #[arg(long, value_parser = seed, default_value_t = 1)]
    seed: u64,
    /// Print nothing but errors: no progress, no results on the terminal.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Args)]
struct ModelArgs {
    /// Set a parameter, e.g. `--set model.n=10` (every key: below, with --help).
    #[arg(long = "set", value_name = "model.KEY=VALUE")]
    sets: Vec<String>,
    /// Directory for the figure and table (default: runs/model).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the output directory whole if it already holds other outputs.
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
struct MacroArgs {
    /// A built-in preset (default: thesis-efficiency); its leaving rule must be vdr, fdr
    /// or constant.
    #[arg(long, conflicts_with = "file")]
    preset: Option<String>,
    /// A configuration file (TOML) instead of a preset.
    file: Option<PathBuf>,
    /// Override any key, e.g. `--set prey.rate=0.01` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Colony sizes to compare, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [4u32, 8, 16], value_parser = |s: &str| bounded(s, 1000))]
    sizes: Vec<u32>,
    /// Estimation runs, and as many comparison runs, per size (at most 100000).
    #[arg(long, default_value_t = 100, value_parser = |s: &str| bounded(s, 100_000))]
    runs: u32,
    /// E0 trials that measure α (at most 100000).
    #[arg(long, default_value_t = 100, value_parser = |s: &str| bounded(s, 100_000))]
    trials: u32,
    /// Master seed of the trials and runs.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[command(flatten)]
    dir: OutDir,
    /// Print nothing but errors.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Args)]
struct ScheduleArgs {
    #[command(flatten)]
    source: Source,
    /// The run's seed: the prey schedule is the simulator's for this seed, shared by the
    /// base run and its control.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[command(flatten)]
    dir: OutDir,
}

/// Where a command writes: `--out` and `--force`.
#[derive(Args)]
struct OutDir {
    /// Directory for the outputs (default: one named for the command, here).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the output directory whole if it already holds other outputs.
    #[arg(long)]
    force: bool,
}

#[derive(Subcommand)]
enum SheetKind {
    /// E0's sheet (e0.csv to fill, e0.html to print): a row per trial for the robot, its
    /// time to find a prey and whether it found it.
    E0 {
        /// Rows (trials) on the sheet.
        #[arg(long, default_value_t = 15, value_parser = |s: &str| bounded(s, 10_000))]
        trials: u32,
        #[command(flatten)]
        dir: OutDir,
    },
    /// A run's prey-count sheet (counts.csv to fill, counts.html to print): a row every
    /// `--every` seconds for the prey lying in the arena.
    Counts {
        #[command(flatten)]
        source: Source,
        /// Seconds between counts.
        #[arg(long, default_value_t = 60, value_parser = |s: &str| bounded(s, 86_400))]
        every: u32,
        #[command(flatten)]
        dir: OutDir,
    },
}

#[derive(Subcommand)]
enum ImportKind {
    /// A filled E0 sheet as trials.csv (time_s, found, robot), for `analyse --e0` and
    /// calibrate's `[e0] file`.
    E0 {
        /// The filled sheet.
        sheet: PathBuf,
        #[command(flatten)]
        dir: OutDir,
    },
    /// A filled prey-count sheet as the timeseries.csv (time_s, prey_in_arena) of a run
    /// directory, such as the one `preyswarm base` wrote.
    Counts {
        /// The filled sheet.
        sheet: PathBuf,
        /// The run directory (its summary.json gives the run's length).
        #[arg(long)]
        run: PathBuf,
        /// Replace the directory's timeseries.csv if it has one.
        #[arg(long)]
        force: bool,
    },
}

#[derive(Args)]
struct BaseArgs {
    /// The serial port of the IR tower (`/dev/ttyUSB0`, `COM3`).
    #[arg(long)]
    port: String,
    /// The line's speed in baud.
    #[arg(long, default_value_t = 2400)]
    baud: u32,
    /// Uploads to receive, whole or lost, before writing the run directory.
    #[arg(long, value_parser = |s: &str| bounded(s, 100_000))]
    robots: u32,
    /// The robots' acknowledgement timeout in seconds (uplink.timeout); an upload with
    /// nothing new for (tries + 1) timeouts is over.
    #[arg(long, default_value_t = 1.0, value_parser = |s: &str| seconds(s, 3600.0))]
    ack_timeout: f64,
    /// How many times a robot sends a packet at most (uplink.tries).
    #[arg(long, default_value_t = 10, value_parser = |s: &str| bounded(s, 1000))]
    tries: u32,
    /// Stop waiting when nothing has arrived for this many seconds, and write what did
    /// (fewer uploads than --robots, said so). Ctrl-C stops it the same way.
    #[arg(long, default_value_t = 900.0, value_parser = |s: &str| seconds(s, 86_400.0))]
    give_up: f64,
    #[command(flatten)]
    dir: OutDir,
    /// Print nothing but errors.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Args)]
struct TraceArgs {
    #[command(flatten)]
    source: Source,
    /// The run's seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The robot to record, from 1, in the colony's order.
    #[arg(long, default_value_t = 1)]
    robot: usize,
    #[command(flatten)]
    dir: OutDir,
    /// Instead of recording: compare DIR/firmware-out.bin, a firmware's replay, with
    /// DIR/trace.bin, cycle for cycle and packet for packet.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["preset", "file", "sets", "out", "force"])]
    check: Option<PathBuf>,
}

#[derive(Args)]
struct UplinkArgs {
    /// Uploads per loss rate (at most 1000000).
    #[arg(long, default_value_t = 2000, value_parser = |s: &str| bounded(s, 1_000_000))]
    trials: u32,
    /// Records per log (a 2400 s thesis run logs about 20 per robot; at most 100000).
    #[arg(long, default_value_t = 30, value_parser = |s: &str| bounded(s, 100_000))]
    records: u32,
    /// Seed of the logs and the channel.
    #[arg(long, value_parser = seed, default_value_t = 1)]
    seed: u64,
    /// Loss rates to measure, for data packets and acknowledgements alike.
    #[arg(long, value_delimiter = ',', default_values_t = vec![0.0, 0.1, 0.2, 0.3, 0.4, 0.5])]
    loss: Vec<f64>,
    /// Override the link's other keys, e.g. `--set uplink.corruption=0.1`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

#[derive(Args)]
struct Source {
    /// A built-in preset (see `preyswarm presets`).
    #[arg(long, conflicts_with = "file")]
    preset: Option<String>,
    /// A configuration file (TOML).
    file: Option<PathBuf>,
    /// Override any key, e.g. `--set colony.robots=40` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// N robots at the thesis's density: the arena, nest, light, prey annulus, prey rate
    /// and the distances the robots assume scaled as in `bench --robots`, added as `--set`
    /// overrides after the others (the manifest lists them).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    thesis_density: Option<u32>,
}

impl Source {
    fn load(&self) -> Result<Loaded> {
        let load = |sets: &[String]| -> Result<Loaded> {
            Ok(match (&self.preset, &self.file) {
                (Some(p), None) => Loaded::preset(p, sets)?,
                (None, Some(f)) => Loaded::file(f, sets)?,
                (None, None) => {
                    bail!(
                        "name a preset (--preset NAME) or a configuration file; `preyswarm presets` lists the presets"
                    )
                }
                (Some(_), Some(_)) => unreachable!("clap rejects both"),
            })
        };
        let loaded = load(&self.sets)?;
        let Some(n) = self.thesis_density else { return Ok(loaded) };
        let mut sets = self.sets.clone();
        sets.extend(bench::thesis_density_sets(&loaded.config, n));
        load(&sets).with_context(|| format!("--thesis-density {n}"))
    }
}

#[derive(Args)]
struct RunArgs {
    #[command(flatten)]
    source: Source,
    /// The seed (default: run.seed of the configuration).
    #[arg(long, value_parser = seed)]
    seed: Option<u64>,
    /// Output directory (default: runs/NAME-sSEED-HASH, HASH naming the resolved
    /// configuration).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace the output directory whole if it already holds other outputs.
    #[arg(long)]
    force: bool,
    /// Print nothing but errors: no progress, no results on the terminal.
    #[arg(long, short)]
    quiet: bool,
    /// Also write trajectory.bin, a compact recording for `preyswarm view --replay`.
    #[arg(long)]
    record: bool,
    /// Threads for this one run's step (default: every core from 10000 robots, 1 below);
    /// the outputs are the same bytes on any number.
    #[arg(long, value_parser = threads)]
    threads: Option<usize>,
    /// Write the per-robot time series (the pl_ columns of timeseries.csv, the rows of
    /// robot_timeseries.csv) above 10000 robots too, where they are off by default: at a
    /// million robots they are 10⁶ rows a second.
    #[arg(long)]
    robot_series: bool,
}

/// Robots above which a run writes no per-robot time series unless asked.
const ROBOT_SERIES_LIMIT: u32 = 10_000;
/// Robots from which one run's step is spread over every core unless `--threads` says
/// otherwise: below, a pool costs about what it saves.
const ALL_CORES_FROM: u32 = 10_000;

/// One run's threads: `asked`, or by default all `cores` from [`ALL_CORES_FROM`] robots
/// and one below. The outputs do not depend on it.
fn run_threads(asked: Option<usize>, robots: u32, cores: usize) -> usize {
    asked.unwrap_or(if robots >= ALL_CORES_FROM { cores } else { 1 })
}

/// This machine's cores, at most 1024 (what `--threads` takes).
fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().min(1024))
}

/// Robots above which `run` prints no line per robot.
const PRINT_ROBOTS_LIMIT: usize = 20;

#[derive(Args)]
struct BenchArgs {
    /// Robot counts to measure at the thesis's density, besides the thesis-efficiency preset.
    #[arg(long, num_args = 1.., value_delimiter = ',', default_values_t = vec![100u32, 1000, 10000],
          value_parser = clap::value_parser!(u32).range(1..))]
    robots: Vec<u32>,
    /// Simulated seconds per run of the scaled configurations (at most 100000).
    #[arg(long, default_value_t = 60.0, value_parser = |s: &str| seconds(s, 100_000.0))]
    seconds: f64,
    /// Least wall time per measurement, in seconds (at most 3600).
    #[arg(long, default_value_t = 2.0, value_parser = |s: &str| seconds(s, 3600.0))]
    min_wall: f64,
    /// Thread counts to measure each configuration on (one run's step over them).
    #[arg(long, num_args = 1.., value_delimiter = ',', value_parser = threads, default_values_t = vec![1usize])]
    threads: Vec<usize>,
    /// Start the scaled colonies spread over the whole arena instead of over the nest: the
    /// same area per robot, far less crowding. It tells what a colony's crowding costs from
    /// how the simulator's own cost grows with the number of robots.
    #[arg(long)]
    spread: bool,
    /// Also print, for each row, the time its run's steps spent in each part (control,
    /// grids, moves, sensing, the rest), in ns per robot-second, as ARGoS's profiler does;
    /// with `--interleave`, also the parts of the steps made in turn (rows `in turn`).
    #[arg(long)]
    phases: bool,
    /// Also step the fewest and the most robots of `--robots` in turn, 10 steps of the
    /// larger colony then as many robot-steps of the smaller, and print both costs per
    /// robot-second (of the steps) and their ratio: how the cost grows with the colony,
    /// with the machine's load falling on both alike.
    #[arg(long)]
    interleave: bool,
}

/// `bench`'s probe, run in a fresh process of its own so that its memory is the run's.
#[derive(Args)]
struct FootprintArgs {
    /// Robots at the thesis's density (0: the thesis-efficiency preset itself).
    #[arg(long)]
    robots: u32,
    /// Simulated seconds of the run.
    #[arg(long, value_parser = |s: &str| seconds(s, 100_000.0))]
    seconds: f64,
    /// Threads of the run's step.
    #[arg(long, value_parser = threads)]
    threads: usize,
    /// The robots start spread over the whole arena (`bench --spread`).
    #[arg(long)]
    spread: bool,
}

fn run_cmd(a: &RunArgs) -> Result<()> {
    let loaded = a.source.load()?;
    let seed = a.seed.unwrap_or(loaded.config.run.seed);
    let default = format!("runs/{}-s{seed}-{}", loaded.name(), output::config_hash(&loaded));
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from(&default));
    let robot_series = a.robot_series || loaded.config.colony.robots <= ROBOT_SERIES_LIMIT;
    let options = preyswarm_sim::RunOptions {
        trajectory_every: if a.record { 5 } else { 0 },
        threads: run_threads(a.threads, loaded.config.colony.robots, cores()),
        robot_series,
        ..Default::default()
    };
    let same = output::same_run(&loaded, seed);
    let result = output::run_into(&out, existing(a.force, a.out.as_ref(), &same), &loaded, seed, options, !a.quiet)?;
    if !a.quiet {
        out!(
            "{} (seed {seed}): {:.0} s simulated, stopped by {}",
            loaded.source,
            result.duration_s,
            result.stopped_because.name()
        );
        out!(
            "prey appeared {}, retrieved {}; {} exits, {} timeouts; duty time {:.0} robot-s; nu {}",
            result.prey_appeared,
            result.prey_retrieved,
            result.count(preyswarm_robot::EventKind::Exit),
            result.count(preyswarm_robot::EventKind::Timeout),
            result.duty_time_s,
            result
                .nu()
                .map(|v| format!("{:.5} prey/s ({:.2} prey/h)", v, v * 3600.0))
                .unwrap_or_else(|| "undefined".into())
        );
        if result.robots.len() > PRINT_ROBOTS_LIMIT {
            let json = if output::summary_holds_robots(&result) { " and summary.json" } else { "" };
            out!("{} robots: each one's figures are in robot_summary.csv{json}", result.robots.len());
        }
        if !robot_series {
            out!(
                "no per-robot time series above {ROBOT_SERIES_LIMIT} robots (--robot-series writes them): timeseries.csv has the colony's columns"
            );
        }
        for r in result.robots.iter().take_while(|_| result.robots.len() <= PRINT_ROBOTS_LIMIT) {
            let counts = match (r.retrievals, r.timeouts) {
                (Some(a), Some(b)) => format!("retrievals {a:>2}  timeouts {b:>2}"),
                _ => "log lost".to_string(),
            };
            let upload = match &r.upload {
                Some(u) if u.whole => {
                    format!("  log uploaded in {:.1} s ({} packets sent for {})", u.time_s, u.packets_sent, u.packets)
                }
                Some(u) => format!("  LOG LOST: {}", u.lost_reason.as_deref().unwrap_or("unknown")),
                None => String::new(),
            };
            out!("  {:<6} P_l {:.4}  {counts}  state {}{upload}", r.name, r.final_p_leave, r.final_state);
        }
        let lost = result.logs_lost();
        if !lost.is_empty() {
            out!("the outputs lack the logs of {}", lost.join(", "));
        }
        out!("outputs in {}/ ({})", out.display(), output::run_files(result.trajectory.is_some()).join(", "));
    }
    for r in result.robots.iter().filter(|r| r.log_dropped > 0) {
        eprintln!(
            "warning: {}'s event log filled up (controller.log_capacity = {}): it ends with an overflow record, and {} later events were not kept",
            r.name, loaded.config.controller.log_capacity, r.log_dropped
        );
    }
    Ok(())
}

/// The configuration `bench` measures for `robots` (0: the thesis-efficiency preset), its
/// robots starting spread over the arena if `spread` (not the preset's).
fn bench_config(robots: u32, seconds: f64, spread: bool) -> Result<Checked> {
    let preset = Loaded::preset("thesis-efficiency", &[])?;
    if robots == 0 {
        return Ok(preset.config);
    }
    let mut c = bench::at_thesis_density(&preset.config, robots);
    if spread {
        c = bench::spread_over_arena(c);
    }
    c.run.duration = seconds;
    let spread = if spread { " --spread" } else { "" };
    Ok(Checked::new(c, &format!("bench --robots {robots} --seconds {seconds}{spread}"))?)
}

/// A run's [`bench::Footprint`], measured by this program in a process of its own.
fn footprint_of(robots: u32, seconds: f64, threads: usize, spread: bool) -> Result<bench::Footprint> {
    let exe = std::env::current_exe()?;
    let out = std::process::Command::new(exe)
        .args(["bench-footprint", "--robots", &robots.to_string(), "--seconds", &seconds.to_string()])
        .args(["--threads", &threads.to_string()])
        .args(spread.then_some("--spread"))
        .stderr(std::process::Stdio::inherit())
        .output()?;
    if !out.status.success() {
        bail!("measuring the footprint of {robots} robots failed ({})", out.status);
    }
    Ok(serde_json::from_slice(&out.stdout)?)
}

fn footprint_cmd(a: &FootprintArgs) -> Result<()> {
    let c = bench_config(a.robots, a.seconds, a.spread)?;
    let f = bench::footprint(&c, a.threads)?;
    out!("{}", serde_json::to_string(&f)?);
    Ok(())
}

/// `bench --phases`: for each row, the wall time its steps spend in each part, per
/// robot-second, measured in runs of their own after the row's.
fn print_phases(rows: &[(String, u32, usize, bench::PhaseProfile)]) {
    out!(
        "{:<28} {:>7} {:>7} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "phases, ns/robot-s",
        "robots",
        "threads",
        "control",
        "grids",
        "moves",
        "sensing",
        "rest"
    );
    for (label, robots, threads, p) in rows {
        let [c, g, m, s, rest] = p.ns_per_robot_second();
        out!("{label:<28} {robots:>7} {threads:>7} {c:>10.0} {g:>10.0} {m:>10.0} {s:>10.0} {rest:>10.0}");
    }
}

fn bench_cmd(a: &BenchArgs) -> Result<()> {
    // Every configuration is checked before any is measured: a count out of range fails at
    // once, not after the rows before it.
    let configs = std::iter::once(0)
        .chain(a.robots.iter().copied())
        .map(|robots| {
            let spread = a.spread && robots > 0;
            Ok((robots, spread, bench_config(robots, a.seconds, spread)?))
        })
        .collect::<Result<Vec<_>>>()?;
    // The fewest and the most robots, for `--interleave`.
    let (fewest, most) = (
        configs.iter().skip(1).min_by_key(|c| c.0).map(|c| &c.2),
        configs.iter().skip(1).max_by_key(|c| c.0).map(|c| &c.2),
    );
    let pair = match (fewest, most) {
        (Some(s), Some(b)) if s.colony.robots < b.colony.robots => Some((s, b)),
        _ if a.interleave => bail!("--interleave: give --robots two different counts at least"),
        _ => None,
    };
    let header = [
        "configuration",
        "robots",
        "threads",
        "runs",
        "robot-s/s",
        "per core",
        "ns/robot-s",
        "minimal ns",
        "ratio",
        "B/robot",
        "set-up s",
        "end s",
        "crowding",
    ];
    let widths = [28, 7, 7, 4, 10, 10, 10, 10, 6, 7, 8, 6, 8];
    let cells: Vec<String> = header
        .iter()
        .zip(widths)
        .enumerate()
        .map(|(k, (h, w))| if k == 0 { format!("{h:<w$}") } else { format!("{h:>w$}") })
        .collect();
    out!("{}", cells.join(" "));
    // Each configuration on each thread count, then the minimal step on as many robots in
    // the same arena, so that the ratio to the limit is measured in the same stretch of a
    // noisy machine.
    let (mut per, mut phases) = (Vec::new(), Vec::new());
    for &(robots, spread, ref c) in &configs {
        let label = match (robots, spread) {
            (0, _) => "thesis-efficiency (2400 s)".to_string(),
            (_, false) => format!("density-matched ({} s)", a.seconds),
            (_, true) => format!("spread over arena ({} s)", a.seconds),
        };
        for &threads in &a.threads {
            let m = bench::measure(&label, c, threads, a.min_wall)?;
            let floor = bench::measure_minimal("minimal", c, a.min_wall);
            let f = footprint_of(robots, a.seconds, threads, spread)?;
            let bytes = f.bytes_per_robot.map_or("-".to_string(), |b| format!("{b:.0}"));
            let ns = m.ns_per_robot_second();
            out!(
                "{:<28} {:>7} {:>7} {:>4} {:>10.0} {:>10.0} {:>10.0} {:>10.0} {:>6.2} {:>7} {:>8.2} {:>6.2} {:>8.2}",
                m.label,
                m.robots,
                threads,
                m.runs,
                m.rate(),
                m.rate() / threads as f64,
                ns,
                floor.ns_per_robot_second(),
                ns / floor.ns_per_robot_second(),
                bytes,
                f.setup_s,
                f.teardown_s,
                f.crowding
            );
            if robots > 0 && threads == a.threads[0] {
                per.push(ns);
            }
            if a.phases {
                phases.push((m.label.clone(), m.robots, threads, bench::measure_phases(c, threads, a.min_wall)?));
            }
        }
    }
    if per.len() > 1 {
        let lo = per.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = per.iter().cloned().fold(0.0, f64::max);
        out!(
            "cost per robot-second on {} thread(s), largest over smallest across the scaled runs: {:.2}",
            a.threads[0],
            hi / lo
        );
    }
    if let Some((small, big)) = pair.filter(|_| a.interleave) {
        let m = bench::measure_interleaved(small, big, a.threads[0], a.min_wall)?;
        let [s, b] = m.ns_per_robot_second;
        out!(
            "in turn on {} thread(s), steps only: {} robots {s:.0} ns/robot-s, {} robots {b:.0} ns/robot-s, largest over smallest: {:.2}",
            a.threads[0],
            small.colony.robots,
            big.colony.robots,
            b / s
        );
        if a.phases {
            // The parts of the same steps, timed in turn: comparable as the rows' are not.
            for (k, c) in [small, big].into_iter().enumerate() {
                phases.push(("in turn".to_string(), c.colony.robots, a.threads[0], m.phases[k]));
            }
        }
    }
    if a.phases {
        print_phases(&phases);
    }
    out!(
        "robot-s/s: the whole process; per core: over its threads. minimal: the benchmark's own floor step \
         (integration, grid rebuild, 3x3 contacts, front cone) on one thread and as many robots; ratio: \
         preyswarm's cost over it; B/robot: peak resident memory of one run over its robots, set-up s and \
         end s: its set-up and its end (uploads, results, freeing), each measured in a process of its own; \
         crowding: in that run, the mean number of other robots within the front sensor's reach of a robot \
         (what a step's sensing and contacts meet)"
    );
    Ok(())
}

fn uplink_cmd(a: &UplinkArgs) -> Result<()> {
    let loaded = Loaded::preset("thesis-efficiency", &a.sets)?;
    for &l in &a.loss {
        if !(0.0..=1.0).contains(&l) {
            bail!("--loss {l}: a loss rate must be in [0, 1]");
        }
    }
    let u = loaded.config.uplink;
    let rows = preyswarm_sim::uplink::link_table(&u, &a.loss, a.trials, a.records, a.seed);
    out!(
        "{} uploads of {} records per loss rate; corruption {} (data) and {} (acks); {} s timeout, {} tries",
        a.trials,
        a.records,
        u.corruption,
        u.ack_corruption,
        u.timeout,
        u.tries
    );
    out!();
    out!("| loss | delivered whole | lost | altered | mean upload time (s) | mean packets sent |");
    out!("|---|---|---|---|---|---|");
    for r in rows {
        out!(
            "| {:.1} | {:.4} | {} | {} | {:.2} | {:.1} |",
            r.loss,
            r.whole as f64 / r.trials as f64,
            r.lost,
            r.altered,
            r.mean_time_s,
            r.mean_packets_sent
        );
    }
    Ok(())
}

/// Writes a command's report directory whole ([`write_out`]), its manifest naming the
/// command, then prints `lines` and where the report is (unless `quiet`).
fn write_report(
    command: &str,
    given: Option<&PathBuf>,
    force: bool,
    mut report: Report,
    extra: Vec<preyswarm_report::OutFile>,
    lines: &[String],
    quiet: bool,
) -> Result<()> {
    report.manifest["command"] = serde_json::json!(command);
    let mut files = report.files();
    files.extend(extra);
    let same = |m: &serde_json::Value| m["command"].as_str() == Some(command);
    let dir = write_out(
        given,
        command_dir(command),
        force,
        &same,
        files.iter().map(|f| (f.path.as_str(), f.bytes.as_slice())),
    )?;
    if !quiet {
        for l in lines {
            out!("{l}");
        }
        out!("report in {}/ (index.html, report.md, figures/, tables/, manifest.json)", dir.display());
    }
    Ok(())
}

/// A command's default output directory.
fn command_dir(command: &str) -> &'static str {
    match command {
        "reproduce" => "report",
        "analyse" => "analysis",
        "sensitivity" => "sensitivity",
        "calibrate" => "calibration",
        "macro" => "macro",
        "schedule" => "schedule",
        "trace" => "trace",
        "sheet-e0" => "sheet-e0",
        "sheet-counts" => "sheet-counts",
        "import-e0" => "e0-trials",
        "base" => "base",
        _ => "runs/model",
    }
}

/// What a report found, line by line: E0's fit, E2's headline results with their
/// intervals, and each hypothesis's outcome and evidence.
fn headline(report: &Report) -> Vec<String> {
    let mut lines = Vec::new();
    let table = |name: &str| report.sections.iter().flat_map(|s| &s.tables).find(|t| t.name == name);
    if let Some(fit) = table("e0_fit")
        && let (Some(mean), Some(t_l)) = (fit.cell(0, "mean_s"), fit.cell(0, "t_l_s"))
    {
        lines.push(format!("E0: mean time to find a prey {mean} s; the T_L it implies (geometric median) is {t_l} s"));
    }
    if let Some(h) = table("e2_headline") {
        for k in 0..h.rows.len() {
            let cell = |c| h.cell(k, c).unwrap_or("");
            lines.push(format!("{}: {}", cell("result"), cell("value")));
        }
    }
    if let Some(h) = table("hypotheses") {
        for k in 0..h.rows.len() {
            let cell = |c| h.cell(k, c).unwrap_or("");
            lines.push(format!(
                "{}: {} ({})",
                cell("hypothesis"),
                cell("outcome"),
                preyswarm_report::plain(cell("evidence"))
            ));
        }
    }
    lines
}

fn reproduce_cmd(a: &ReproduceArgs) -> Result<()> {
    let start = std::time::Instant::now();
    let o = preyswarm_study::campaign::ReproduceOptions {
        pairs: a.pairs,
        seed: a.seed,
        threads: a.threads,
        quiet: a.quiet,
        sets: a.sets.clone(),
        t_l_from_e0: a.t_l_from_e0,
        ..Default::default()
    };
    let (mut report, first) = reproduce::reproduce_and_measure(&o)?;
    let mut lines = Vec::new();
    if let Some(n) = a.campaigns {
        // The campaign just run is the first of the n.
        let (section, _) = preyswarm_study::ranges::ranges_with_first(&o, n, Some(first))?;
        let ranges = &section.tables[0];
        for k in 0..ranges.rows.len() {
            let cell = |c| ranges.cell(k, c).unwrap_or("");
            let thesis = match cell("thesis") {
                "" => String::new(),
                t => format!("; thesis {t} ({})", if cell("thesis_inside") == "true" { "inside" } else { "outside" }),
            };
            match cell("campaigns") {
                "0" => lines.push(format!("{}: no data in any campaign", cell("metric"))),
                n => lines.push(format!(
                    "{}: {} [{} – {}] over {n} campaigns{thesis}",
                    cell("metric"),
                    cell("median"),
                    cell("p2_5"),
                    cell("p97_5")
                )),
            }
        }
        let at = report.sections.iter().position(|s| s.id == "model").unwrap_or(report.sections.len());
        report.sections.insert(at, section);
    }
    lines.extend(headline(&report));
    write_report("reproduce", a.out.as_ref(), a.force, report, vec![], &lines, a.quiet)?;
    if !a.quiet {
        out!("done in {:.1} s", start.elapsed().as_secs_f64());
    }
    Ok(())
}

fn analyse_cmd(a: &AnalyseArgs) -> Result<()> {
    let e0 = a.e0.as_deref().map(reproduce::analyse_e0).transpose()?;
    let mut report = if a.base.is_empty() && a.control.is_empty() {
        Report {
            title: "preyswarm — analysis of measured E0 trials".into(),
            intro: vec![],
            sections: vec![],
            manifest: serde_json::json!({ "provenance": preyswarm_sim::provenance::block() }),
        }
    } else {
        reproduce::analyse_dirs(&a.base, &a.control, a.seed, a.quiet)?
    };
    if let Some(section) = e0 {
        report.manifest["e0_trials"] = serde_json::json!(a.e0.as_ref().map(|p| p.display().to_string()));
        report.sections.insert(0, section);
    }
    let lines = headline(&report);
    write_report("analyse", a.out.as_ref(), a.force, report, vec![], &lines, a.quiet)
}

fn model_cmd(a: &ModelArgs) -> Result<()> {
    let m = model::ModelParams::from_sets(&a.sets)?;
    let (x, whole) = m.optimum();
    out!("optimal number of foragers X̂ = {x:.4} of N = {} (best whole number {whole})", m.n);
    out!(
        "at X̂: P* = {:.4} prey, income {:.6}, cost {:.6}, net {:.6} per second",
        m.equilibrium(x),
        m.income(x),
        m.cost(x),
        m.net(x)
    );
    let s = m.section();
    let (f, t) = (&s.figures[0], &s.tables[0]);
    let figure = f.files();
    let csv = (format!("{}.csv", t.name), t.csv());
    let manifest = serde_json::to_vec_pretty(&serde_json::json!({
        "provenance": preyswarm_sim::provenance::block(), "command": "model", "sets": a.sets,
    }))?;
    let files = figure
        .iter()
        .map(|f| (f.path.as_str(), f.bytes.as_slice()))
        .chain([(csv.0.as_str(), csv.1.as_bytes()), ("manifest.json", manifest.as_slice())]);
    let same = |m: &serde_json::Value| m["command"].as_str() == Some("model");
    let dir = write_out(a.out.as_ref(), command_dir("model"), a.force, &same, files)?;
    out!("figure in {0}/{1}.svg and {1}.png, numbers in {2}.csv", dir.display(), f.name, t.name);
    Ok(())
}

/// `preyswarm schedule`: the prey schedule of a run as CSV, a printable page and a
/// diagram per prey.
fn schedule_cmd(a: &ScheduleArgs) -> Result<()> {
    let loaded = a.source.load()?;
    let source = loaded.source.to_string().replace('`', "");
    let mut files = preyswarm_study::sheets::files(&loaded.config, a.seed, &source);
    let prey = files.iter().filter(|f| f.path.starts_with("figures/")).count();
    let manifest = serde_json::json!({
        "provenance": preyswarm_sim::provenance::block(), "command": "schedule", "seed": a.seed,
        "source": source, "config": &*loaded.config,
    });
    files.push(preyswarm_report::OutFile::new("manifest.json".into(), serde_json::to_vec_pretty(&manifest)?));
    let same = |m: &serde_json::Value| m["command"].as_str() == Some("schedule");
    let dir = write_out(
        a.dir.out.as_ref(),
        command_dir("schedule"),
        a.dir.force,
        &same,
        files.iter().map(|f| (f.path.as_str(), f.bytes.as_slice())),
    )?;
    out!(
        "{prey} prey for seed {} ({source}): print {}/schedule.html; the table is schedule.csv",
        a.seed,
        dir.display()
    );
    Ok(())
}

/// `preyswarm sheet`: a record sheet's CSV template and printable page.
fn sheet_cmd(k: &SheetKind) -> Result<()> {
    use preyswarm_study::records;
    let (command, dir, files, what) = match k {
        SheetKind::E0 { trials, dir } => (
            "sheet-e0",
            dir,
            vec![("e0.csv", records::e0_csv(*trials)), ("e0.html", records::e0_html(*trials))],
            format!("{trials} E0 trials"),
        ),
        SheetKind::Counts { source, every, dir } => {
            let loaded = source.load()?;
            let duration = loaded.config.run.duration.ceil() as u32;
            let name = loaded.source.to_string().replace('`', "");
            (
                "sheet-counts",
                dir,
                vec![
                    ("counts.csv", records::counts_csv(duration, *every)),
                    ("counts.html", records::counts_html(duration, *every, &name)),
                ],
                format!("prey counts every {every} s of {name}'s {duration} s"),
            )
        }
    };
    let manifest = serde_json::to_vec_pretty(&serde_json::json!({
        "provenance": preyswarm_sim::provenance::block(), "command": command,
    }))?;
    let same = |m: &serde_json::Value| m["command"].as_str() == Some(command);
    let all = files.iter().map(|(n, t)| (*n, t.as_bytes())).chain([("manifest.json", manifest.as_slice())]);
    let dir = write_out(dir.out.as_ref(), command_dir(command), dir.force, &same, all)?;
    out!("the sheet of {what}: fill {}/{}, or print {}/{}", dir.display(), files[0].0, dir.display(), files[1].0);
    Ok(())
}

/// `preyswarm import`: a filled record sheet into the files the analyses read.
fn import_cmd(k: &ImportKind) -> Result<()> {
    use preyswarm_study::records;
    let read = |p: &PathBuf| std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()));
    match k {
        ImportKind::E0 { sheet, dir } => {
            let trials = records::import_e0(&read(sheet)?, &sheet.display().to_string())?;
            let manifest = serde_json::to_vec_pretty(&serde_json::json!({
                "provenance": preyswarm_sim::provenance::block(), "command": "import-e0",
                "sheet": sheet.display().to_string(),
            }))?;
            let same = |m: &serde_json::Value| m["command"].as_str() == Some("import-e0");
            let files = [("trials.csv", trials.as_bytes()), ("manifest.json", manifest.as_slice())];
            let dir = write_out(dir.out.as_ref(), command_dir("import-e0"), dir.force, &same, files)?;
            out!("{} trials: {}/trials.csv", trials.lines().count() - 1, dir.display());
        }
        ImportKind::Counts { sheet, run, force } => {
            let summary: serde_json::Value = serde_json::from_str(&read(&run.join("summary.json"))?)
                .with_context(|| format!("{} is not JSON", run.join("summary.json").display()))?;
            let duration = summary["duration_s"]
                .as_f64()
                .filter(|d| *d > 0.0 && *d <= preyswarm_sim::config::MAX_DURATION_S)
                .ok_or_else(|| anyhow!("{}: no run length (duration_s)", run.join("summary.json").display()))?;
            let ts = records::import_counts(&read(sheet)?, &sheet.display().to_string(), duration)?;
            let target = run.join("timeseries.csv");
            if target.exists() && !force {
                bail!("{} exists: give --force to replace it", target.display());
            }
            let tmp = run.join(".timeseries.csv.tmp");
            std::fs::write(&tmp, ts.as_bytes()).with_context(|| format!("cannot write {}", tmp.display()))?;
            std::fs::rename(&tmp, &target).with_context(|| format!("cannot write {}", target.display()))?;
            out!("prey counts of {} s: {}", duration, target.display());
        }
    }
    Ok(())
}

/// Prints a line for each upload the base has closed since `reported` (over the live line
/// on a terminal).
fn report_closed(base: &preyswarm_sim::base::Base, reported: &mut usize, quiet: bool, live: bool) {
    while *reported < base.closed() {
        if !quiet {
            out!("{}{}", if live { "\r\x1b[2K" } else { "" }, base.uploads()[*reported].status());
        }
        *reported += 1;
    }
}

/// Whether Ctrl-C (SIGINT) or SIGTERM has come since [`stop_on_signals`] was called.
static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// From now on, Ctrl-C and SIGTERM no longer kill the process: they set the flag returned,
/// for a loop to notice and stop cleanly. A blocking read they interrupt returns at once.
fn stop_on_signals() -> &'static std::sync::atomic::AtomicBool {
    #[cfg(unix)]
    {
        extern "C" fn note(_: libc::c_int) {
            INTERRUPTED.store(true, std::sync::atomic::Ordering::SeqCst);
        }
        // SAFETY: `sigaction` is given a zeroed struct with an empty mask and a handler
        // that only stores to an atomic, which is async-signal-safe.
        unsafe {
            let mut on: libc::sigaction = std::mem::zeroed();
            on.sa_sigaction = note as extern "C" fn(libc::c_int) as libc::sighandler_t;
            libc::sigemptyset(&mut on.sa_mask);
            for sig in [libc::SIGINT, libc::SIGTERM] {
                libc::sigaction(sig, &on, std::ptr::null_mut());
            }
        }
    }
    &INTERRUPTED
}

/// `preyswarm base`: the base station on a serial port, until `--robots` uploads are over,
/// nothing has arrived for `--give-up` seconds, or Ctrl-C stops it: it then writes what it
/// received.
fn base_cmd(a: &BaseArgs) -> Result<()> {
    use std::io::{IsTerminal, Read, Write};
    let mut port = serialport::new(&a.port, a.baud)
        .timeout(std::time::Duration::from_millis(20))
        .open()
        .with_context(|| format!("cannot open the serial port {}", a.port))?;
    let idle_ms = (a.ack_timeout * 1000.0 * (a.tries + 1) as f64).round() as u64;
    let mut base = preyswarm_sim::base::Base::new(idle_ms);
    let (start, live) = (std::time::Instant::now(), !a.quiet && std::io::stderr().is_terminal());
    let (mut buf, mut reply, mut reported, mut last_byte) = ([0u8; 256], Vec::new(), 0, 0u64);
    if !a.quiet {
        out!("listening on {} at {} baud for {} uploads", a.port, a.baud, a.robots);
    }
    // Stopped early (nothing arriving any more, or Ctrl-C), the base writes what it has
    // received: robots may have cleared the logs it acknowledged.
    let interrupted = stop_on_signals();
    let stop_early = |base: &mut preyswarm_sim::base::Base, why: &str| -> Result<()> {
        if base.uploads().is_empty() {
            bail!("{why} on {}: no run directory written", a.port);
        }
        base.finish();
        eprintln!("warning: {why}: writing the {} uploads received, of the {} expected", base.closed(), a.robots);
        Ok(())
    };
    while base.closed() < a.robots as usize {
        if interrupted.load(std::sync::atomic::Ordering::SeqCst) {
            stop_early(&mut base, "interrupted")?;
            break;
        }
        let n = match port.read(&mut buf) {
            Ok(n) => n,
            Err(e) if matches!(e.kind(), std::io::ErrorKind::TimedOut | std::io::ErrorKind::Interrupted) => 0,
            Err(e) => return Err(e).with_context(|| format!("reading {}", a.port)),
        };
        let now = start.elapsed().as_millis() as u64;
        if n > 0 {
            last_byte = now;
        } else if now.saturating_sub(last_byte) as f64 > a.give_up * 1000.0 {
            stop_early(&mut base, &format!("nothing arrived for {} s", a.give_up))?;
            break;
        }
        reply.clear();
        let changed = base.feed(&buf[..n], now, &mut reply) | base.tick(now);
        if !reply.is_empty() {
            port.write_all(&reply).and_then(|_| port.flush()).with_context(|| format!("writing {}", a.port))?;
        }
        // A line per upload once it is over; the open one live on a terminal.
        report_closed(&base, &mut reported, a.quiet, live);
        if let (true, true, Some(u)) = (changed, live, base.uploads().last().filter(|u| u.outcome.is_none())) {
            eprint!("\r\x1b[2K{}", u.status());
        }
    }
    report_closed(&base, &mut reported, a.quiet, live);
    let manifest = serde_json::json!({
        "command": "base", "port": a.port, "baud": a.baud, "ack_timeout_s": a.ack_timeout, "tries": a.tries,
        "uploads": base.uploads().len(),
    });
    let files = base.run_files(manifest);
    let same = |m: &serde_json::Value| m["command"].as_str() == Some("base");
    let dir = write_out(
        a.dir.out.as_ref(),
        command_dir("base"),
        a.dir.force,
        &same,
        files.iter().map(|(n, b)| (*n, b.as_slice())),
    )?;
    let whole = base
        .uploads()
        .iter()
        .filter(|u| matches!(u.outcome, Some(preyswarm_robot::uplink::Outcome::Whole { .. })))
        .count();
    if !a.quiet {
        out!(
            "{whole} of {} logs whole: {}/ (events.csv, summary.json, manifest.json)",
            base.uploads().len(),
            dir.display()
        );
    }
    Ok(())
}

/// `preyswarm trace`: record a robot's cycles to `trace.bin`, or check a firmware's replay.
fn trace_cmd(a: &TraceArgs) -> Result<()> {
    use preyswarm_robot::trace::{Output, Trace};
    if let Some(dir) = &a.check {
        let read = |name: &str| {
            std::fs::read(dir.join(name)).with_context(|| format!("cannot read {}", dir.join(name).display()))
        };
        let trace =
            Trace::from_bytes(&read("trace.bin")?).map_err(|e| anyhow!("{}: {e}", dir.join("trace.bin").display()))?;
        let output = Output::from_bytes(&read("firmware-out.bin")?, trace.cycles.len())
            .map_err(|e| anyhow!("{}: {e}", dir.join("firmware-out.bin").display()))?;
        let c = preyswarm_sim::trace::compare(&trace, &output);
        out!(
            "{} control cycles; worst step {} instructions (cycle {}), mean {:.0}; stack {} bytes at most",
            c.cycles,
            c.worst_instructions.0,
            c.worst_instructions.1,
            c.mean_instructions,
            c.stack_bytes
        );
        if let Some((k, sim, fw)) = c.first_difference {
            bail!("cycle {k}: the simulator commanded {sim:?}, the firmware {fw:?}");
        }
        if !c.packets_equal {
            bail!("the firmware's upload is not the host's {} packets", c.packets);
        }
        out!("every command identical to the simulator's, and the upload's {} packets too", c.packets);
        return Ok(());
    }
    let loaded = a.source.load()?;
    let rec = preyswarm_sim::trace::record(&loaded.config, a.seed, a.robot)?;
    let source = loaded.source.to_string().replace('`', "");
    let manifest = serde_json::json!({
        "provenance": preyswarm_sim::provenance::block(), "command": "trace", "seed": a.seed, "robot": a.robot,
        "source": source, "config": &*loaded.config,
    });
    let bytes = rec.trace.to_bytes();
    let json = serde_json::to_vec_pretty(&manifest)?;
    let same = |m: &serde_json::Value| m["command"].as_str() == Some("trace");
    let files = [("trace.bin", bytes.as_slice()), ("manifest.json", json.as_slice())];
    let dir = write_out(a.dir.out.as_ref(), command_dir("trace"), a.dir.force, &same, files)?;
    out!(
        "{} cycles of robot {} (seed {}, {source}), {} events logged: {}/trace.bin",
        rec.trace.cycles.len(),
        a.robot,
        a.seed,
        rec.log.len(),
        dir.display()
    );
    Ok(())
}

/// `preyswarm macro`: measure the rates, integrate the model, compare it with the
/// simulation at each size, and write the report.
fn macro_cmd(a: &MacroArgs) -> Result<()> {
    use preyswarm_study::macroscopic;
    let loaded = match &a.file {
        Some(f) => Loaded::file(f, &a.sets)?,
        None => Loaded::preset(a.preset.as_deref().unwrap_or("thesis-efficiency"), &a.sets)?,
    };
    macroscopic::Model::new(
        &loaded.config,
        macroscopic::Rates { alpha: 1.0, homing_s: 1.0, loss: 0.0, returning_s: 1.0 },
    )
    .map_err(anyhow::Error::msg)?;
    let started = std::time::Instant::now();
    let comparisons =
        macroscopic::compare(&loaded.config, &a.sizes, a.runs as usize, a.trials as usize, a.seed, a.quiet)
            .map_err(anyhow::Error::msg)?;
    let section = macroscopic::section(&comparisons, a.seed);
    let lines: Vec<String> = section.tables[0]
        .rows
        .iter()
        .map(|r| {
            format!(
                "{} robots: searching {} ({}), prey in arena {} ({}), within 15 %: {}, out of the nest {}, X̂ {}",
                r[0], r[6], r[7], r[8], r[9], r[10], r[11], r[12]
            )
        })
        .chain([format!("done in {:.1} s", started.elapsed().as_secs_f64())])
        .collect();
    let report = Report {
        title: "preyswarm — the macroscopic model".into(),
        intro: vec![format!(
            "Rate equations of the colony ({}), their rates measured on simulation runs, against other runs of the same colony at {} robots.",
            loaded.source,
            a.sizes.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", ")
        )],
        sections: vec![section],
        manifest: serde_json::json!({
            "provenance": preyswarm_sim::provenance::block(),
            "seed": a.seed, "sizes": a.sizes, "runs": a.runs, "trials": a.trials,
            "config": &*loaded.config,
        }),
    };
    write_report("macro", a.dir.out.as_ref(), a.dir.force, report, vec![], &lines, a.quiet)
}

/// A plan's text, its name for errors, and the directory its paths are relative to: the
/// file given, or the built-in plan named.
fn plan_text(
    file: Option<&PathBuf>,
    preset: Option<&String>,
    plans: &[(&str, &str)],
) -> Result<(String, String, PathBuf)> {
    match (file, preset) {
        (_, Some(name)) => {
            let text = plans.iter().find(|(n, _)| n == name).map(|(_, t)| t.to_string()).with_context(|| {
                format!(
                    "no built-in plan `{name}`; the plans are: {}",
                    plans.iter().map(|p| p.0).collect::<Vec<_>>().join(", ")
                )
            })?;
            Ok((text, format!("built-in plan `{name}`"), PathBuf::from(".")))
        }
        (Some(path), None) => {
            let text = std::fs::read_to_string(path).with_context(|| format!("{}: cannot read", path.display()))?;
            let dir = path.parent().map_or_else(|| PathBuf::from("."), |d| d.to_path_buf());
            Ok((text, path.display().to_string(), dir))
        }
        (None, None) => bail!("give a plan file or --preset NAME"),
    }
}

fn sensitivity_cmd(a: &SensitivityArgs) -> Result<()> {
    use preyswarm_study::sensitivity::plan::{PLANS, Plan};
    let (text, name, _) = plan_text(a.plan.as_ref(), a.preset.as_ref(), PLANS)?;
    let plan = Plan::from_text(&text, &name)?;
    let start = std::time::Instant::now();
    let run = || plan.run(a.quiet);
    let found = match a.threads {
        Some(n) => rayon::ThreadPoolBuilder::new().num_threads(n.clamp(1, 1024)).build()?.install(run)?,
        None => run()?,
    };
    let report = found.report(&plan, &text);
    let mut lines = Vec::new();
    for (k, out) in plan.outputs.iter().enumerate() {
        let mut ranked: Vec<(f64, &str)> =
            found.morris[k].iter().zip(&found.factors).map(|(m, f)| (m.mu_star, f.key.as_str())).collect();
        ranked.sort_by(|x, y| y.0.total_cmp(&x.0));
        let top: Vec<String> = ranked.iter().take(3).map(|(m, k)| format!("{k} ({m:.3})")).collect();
        lines.push(format!("{out}: largest mu* {}", top.join(", ")));
    }
    write_report("sensitivity", a.out.as_ref(), a.force, report, vec![], &lines, a.quiet)?;
    if !a.quiet {
        out!("done in {:.1} s", start.elapsed().as_secs_f64());
    }
    Ok(())
}

fn calibrate_cmd(a: &CalibrateArgs) -> Result<()> {
    use preyswarm_study::calibrate::{self, Progress, plan::PLANS, plan::Plan};
    let (text, name, dir) = plan_text(a.plan.as_ref(), a.preset.as_ref(), PLANS)?;
    let mut plan = Plan::from_text(&text, &name)?;
    plan.sets.extend(a.sets.iter().cloned());
    if let Some(n) = a.refits {
        plan.optimiser.refits = n.min(20);
    }
    let data = plan.data(&dir)?;
    let start = std::time::Instant::now();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(a.threads.unwrap_or(0).min(1024)).build()?;
    if a.evaluate {
        let targets = calibrate::objective::Targets::new(&plan, &data);
        let values: Vec<f64> = plan.parameter.iter().map(|p| p.start()).collect();
        let sim =
            pool.install(|| calibrate::observe::simulate(&plan, &calibrate::fit::sets(&plan, &values), plan.seed))?;
        let terms = targets.terms(&sim);
        for t in &terms {
            out!(
                "{:<20} measured {:>10.4}  simulated {:>10.4}  term {:>9.3}",
                t.name,
                t.measured,
                t.simulated,
                t.value
            );
        }
        out!("distance {:.3}", terms.iter().map(|t| t.value).sum::<f64>());
        let found: Vec<f64> = sim.e0.iter().flatten().copied().collect();
        if found.len() > 1 {
            let (m, sd) = (preyswarm_study::stats::mean(&found), preyswarm_study::stats::sd(&found));
            out!(
                "E0: {} of {} trials found their prey; over those, mean {m:.1} s, median {:.1} s, CV {:.3}",
                found.len(),
                sim.e0.len(),
                {
                    let mut s = found.clone();
                    s.sort_by(f64::total_cmp);
                    preyswarm_study::stats::quantile(&s, 0.5)
                },
                sd / m
            );
        }
        return Ok(());
    }
    let progress = Progress::new(a.quiet);
    let found = pool.install(|| calibrate::calibrate(&plan, &data, &|e| progress.tick(e)))?;
    progress.finish();
    let report = found.report(&plan, &text);
    let mut extra = Vec::new();
    for (name, toml) in found.configurations(&plan)? {
        extra.push(preyswarm_report::OutFile { path: name, bytes: toml.into_bytes() });
    }
    let (sd, half) = (found.uncertainty(), found.half_width_95());
    let mut lines = Vec::new();
    for (k, p) in plan.parameter.iter().enumerate() {
        let unc = match (sd[k], half[k]) {
            (Some(s), Some(h)) => {
                format!(" ± {s:.4} (95 %: {:.4} – {:.4})", found.fit.values[k] - h, found.fit.values[k] + h)
            }
            _ => String::new(),
        };
        lines.push(format!("{} = {:.4}{unc} (start {:.4})", p.key, found.fit.values[k], found.start[k]));
    }
    for t in &found.fit.terms {
        lines.push(format!(
            "{:<20} measured {:>10.4}  simulated {:>10.4}  term {:>9.3}",
            t.name, t.measured, t.simulated, t.value
        ));
    }
    let (fit_s, curvature_s, refit_s) = found.seconds();
    lines.push(format!(
        "fit: {} evaluations in {fit_s:.1} s; curvature in {curvature_s:.1} s; {} refits in {refit_s:.1} s",
        found.fit.evaluations,
        found.refits.len()
    ));
    lines.push("calibrated configurations: calibrated-*.toml".into());
    write_report("calibrate", a.out.as_ref(), a.force, report, extra, &lines, a.quiet)?;
    if !a.quiet {
        out!("done in {:.1} s", start.elapsed().as_secs_f64());
    }
    Ok(())
}

fn view_cmd(a: &ViewArgs) -> Result<()> {
    let what = match &a.replay {
        Some(dir) => view::Watch::Replay(dir.clone()),
        None if a.source.preset.is_none() && a.source.file.is_none() => {
            bail!("name a preset (--preset NAME), a configuration file, or --replay DIR")
        }
        None => {
            let loaded = a.source.load()?;
            let seed = a.seed.unwrap_or(loaded.config.run.seed);
            let threads = run_threads(a.threads, loaded.config.colony.robots, cores());
            view::Watch::Live(Box::new(loaded), seed, threads)
        }
    };
    view::serve(what, a.port)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Run(a) => run_cmd(a),
        Command::Presets => {
            for (name, about, _) in presets::PRESETS {
                out!("{name:<22} {about}");
            }
            Ok(())
        }
        Command::Config(a) => a.source.load().map(|l| match a.explain {
            true => out!("{}", l.config.explain(a.markdown).trim_end()),
            false => out!("{}", l.config.to_commented_toml().trim_end()),
        }),
        Command::Bench(a) => bench_cmd(a),
        Command::BenchFootprint(a) => footprint_cmd(a),
        Command::Uplink(a) => uplink_cmd(a),
        Command::Reproduce(a) => reproduce_cmd(a),
        Command::Analyse(a) => analyse_cmd(a),
        Command::Model(a) => model_cmd(a),
        Command::Macro(a) => macro_cmd(a),
        Command::Schedule(a) => schedule_cmd(a),
        Command::Trace(a) => trace_cmd(a),
        Command::Base(a) => base_cmd(a),
        Command::Sheet(k) => sheet_cmd(k),
        Command::Import(k) => import_cmd(k),
        Command::View(a) => view_cmd(a),
        Command::Sensitivity(a) => sensitivity_cmd(a),
        Command::Calibrate(a) => calibrate_cmd(a),
        Command::Sweep(a) => sweep_cmd::sweep_cmd(a),
        Command::Merge(a) => sweep_cmd::merge_cmd(a),
        Command::Completions(a) => completions_cmd(a),
        Command::Man(a) => man_cmd(a),
    };
    let flushed = std::io::Write::flush(&mut std::io::stdout());
    if let Err(e) = flushed {
        stdout_failed(e);
    }
    match result {
        Err(e) => {
            eprintln!("preyswarm: {e:#}");
            ExitCode::from(2)
        }
        Ok(()) if STDOUT_FAILED.load(std::sync::atomic::Ordering::Relaxed) => {
            let why = STDOUT_ERROR.lock().ok().and_then(|m| m.clone()).unwrap_or_default();
            eprintln!("preyswarm: cannot write to standard output: {why}");
            ExitCode::from(1)
        }
        Ok(()) => ExitCode::SUCCESS,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory as _;

    #[test]
    fn every_option_of_every_command_explains_itself_without_the_readme() {
        let root = Cli::command();
        for sub in root.get_subcommands() {
            let about = sub.get_about().map(|a| a.to_string()).unwrap_or_default();
            assert!(!about.is_empty(), "{} has no description", sub.get_name());
            for arg in sub.get_arguments() {
                let id = arg.get_id().as_str();
                if id == "help" {
                    continue;
                }
                let help = arg.get_help().map(|h| h.to_string()).unwrap_or_default();
                assert!(help.len() > 8, "{} {id}: no help", sub.get_name());
                assert!(!help.contains("README"), "{} {id}: sends the reader to the README: {help}", sub.get_name());
            }
            let long = sub.get_after_long_help().map(|h| h.to_string()).unwrap_or_default();
            assert!(!long.contains("README"), "{}: {long}", sub.get_name());
        }
    }

    #[test]
    fn a_run_uses_every_core_from_ten_thousand_robots_unless_told() {
        // Eight cores, so that "every core" and "one" differ on any machine running the test.
        assert_eq!(run_threads(None, ALL_CORES_FROM - 1, 8), 1);
        assert_eq!(run_threads(None, ALL_CORES_FROM, 8), 8);
        assert_eq!(run_threads(None, 1_000_000, 8), 8);
        // What the user says holds either way.
        assert_eq!(run_threads(Some(3), 4, 8), 3);
        assert_eq!(run_threads(Some(1), 1_000_000, 8), 1);
    }

    #[test]
    fn the_plan_commands_show_their_plan_in_their_long_help() {
        let root = Cli::command();
        for (name, key) in [("sweep", "[[factor]]"), ("sensitivity", "[[factors]]"), ("calibrate", "[[parameter]]")] {
            let sub = root.find_subcommand(name).unwrap();
            let long = sub.get_after_long_help().map(|h| h.to_string()).unwrap_or_default();
            assert!(long.contains(key), "{name} --help lacks its plan:\n{long}");
        }
    }
}
