//! The long `--help` of the commands that read a plan or keys of their own: each names
//! every key, so that `--help` is enough to write one.

use preyswarm_params::Params as _;

/// A table of `(name, meaning)` rows, one per line.
fn rows(title: &str, rows: &[(&str, &str)]) -> String {
    let width = rows.iter().map(|r| r.0.len()).max().unwrap_or(0);
    let mut s = format!("{title}\n");
    for (name, meaning) in rows {
        s.push_str(&format!("  {name:<width$}  {meaning}\n"));
    }
    s
}

/// An annotated example of `preyswarm sweep`'s plan: every key.
pub const SWEEP_PLAN: &str = include_str!("help/sweep-plan.toml");
/// An annotated example of `preyswarm sensitivity`'s plan: every key.
pub const SENSITIVITY_PLAN: &str = include_str!("help/sensitivity-plan.toml");
/// An annotated example of `preyswarm calibrate`'s plan: every key.
pub const CALIBRATE_PLAN: &str = include_str!("help/calibrate-plan.toml");

/// After `sweep --help`: the plan and the metrics.
pub fn sweep() -> String {
    use preyswarm_sim::sweep::{PAIR_METRICS, RUN_METRICS};
    format!(
        "A plan (TOML), with every key:\n\n{SWEEP_PLAN}\n\
         grid takes every combination of the factors' values (the last varies fastest), zip \
         matches them (point k takes every factor's k-th value); random, sobol and lhs draw \
         `samples` points over each factor's [min, max]. Run i is replicate i mod replicates \
         of point i div replicates; its seed depends on the plan's seed, the point and the \
         replicate only.\n\n{}\n{}",
        rows("Metrics of a run (in a paired sweep, NAME_base and NAME_control):", RUN_METRICS),
        rows("Metrics of a pair:", PAIR_METRICS)
    )
}

/// After `sensitivity --help`: the plan and the outputs it may name.
pub fn sensitivity() -> String {
    format!(
        "A plan (TOML), with every key:\n\n{SENSITIVITY_PLAN}\n\
         Every factor is screened with Morris's elementary effects (mu*, sigma); the `top` \
         factors then get Sobol' first-order and total indices (S1, ST) with bootstrap \
         intervals. A dummy factor, which changes only the campaign's seed, gives the noise \
         floor.\n\n{}",
        rows("Outputs (campaign metrics):", preyswarm_study::metrics::METRICS)
    )
}

/// After `calibrate --help`: the plan.
pub fn calibrate() -> String {
    format!(
        "A plan (TOML), with every key; paths are relative to the plan:\n\n{CALIBRATE_PLAN}\n\
         The fit minimises one distance: E0's mean as a constraint (or a term), and the \
         colony's averages as one Mahalanobis distance whose covariance comes from the \
         simulated runs and the measurements. The output directory holds \
         calibrated-PRESET.toml for each preset of the plan, the report, the tables \
         (calibration_fit, calibration_targets, calibration_trace), the E0 figure and the \
         manifest.\n"
    )
}

/// After `model --help`: every key with its unit, meaning and default.
pub fn model() -> String {
    use preyswarm_study::model::ModelParams;
    let defaults = serde_json::to_value(ModelParams::default()).unwrap_or_default();
    let keys: Vec<(String, String)> = ModelParams::PARAMS
        .iter()
        .map(|p| (format!("model.{}", p.key), format!("{} [{}], default {}", p.meaning, p.unit, defaults[p.key])))
        .collect();
    let borrowed: Vec<(&str, &str)> = keys.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
    format!(
        "dP/dt = phi - alpha X P - beta P with X foragers gives P* = phi / (alpha X + beta), the \
         income i(X) = g alpha X P* and the cost c(X) = delta N + epsilon X + gamma X^2; the \
         optimum is the X in [0, N] that maximises i(X) - c(X).\n\n{}",
        rows("Keys (--set model.KEY=VALUE):", &borrowed)
    )
}

/// After `trace --help`: the files and the firmware's side.
pub fn trace() -> String {
    format!(
        "A trace holds what it takes to build the robot's controller (its parameters, rule, \
         thresholds and seed) and, for each 100 ms control cycle, the readings it stepped on, \
         the nest-mates' broadcasts it heard and the command it gave ({} bytes a cycle). The \
         example firmware (firmware/, for thumbv7em-none-eabihf) replays DIR/trace.bin under \
         QEMU's mps2-an386 and writes DIR/firmware-out.bin; `preyswarm trace --check DIR` then \
         compares its commands with the simulator's, cycle for cycle, and its log upload with \
         the host's, packet for packet, and prints the instructions a control step took.\n",
        preyswarm_robot::trace::RECORD
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_example_plans_in_the_help_are_plans_the_commands_accept() {
        preyswarm_sim::sweep::Plan::from_text(SWEEP_PLAN, "sweep help").unwrap();
        preyswarm_study::sensitivity::plan::Plan::from_text(SENSITIVITY_PLAN, "sensitivity help").unwrap();
        preyswarm_study::calibrate::plan::Plan::from_text(CALIBRATE_PLAN, "calibrate help").unwrap();
    }

    #[test]
    fn the_model_help_names_every_key_and_its_default() {
        let h = model();
        for p in preyswarm_study::model::ModelParams::PARAMS {
            assert!(h.contains(&format!("model.{} ", p.key)), "{} missing:\n{h}", p.key);
        }
        assert!(h.contains("default 0.006") && !h.contains("README"), "{h}");
    }
}
