//! The model of the thesis's Section 1.2: how many foragers a colony should have
//! (docs/model.md §7.13).
//!
//! Prey dynamics dP/dt = φ − αXP − βP with X foragers give the equilibrium
//! P* = φ/(αX + β) and the income i(X) = g·αXP* = g·αXφ/(αX + β) (prey retrieved per second,
//! times the value g of a prey); the cost is c(X) = δN + εX + γX² (upkeep of the N robots,
//! the cost of each forager, and interference growing with the square of their number).
//! The optimal number of foragers is X̂ = argmax over X in [0, N] of i(X) − c(X).

use preyswarm_params::{Check, Param, Params, Provenance, RangeError};
use preyswarm_report::{Figure, Item, PALETTE, Plot, Section, Table, dashed, line};
use preyswarm_sim::config::{ConfigError, apply_set, from_table};
use serde::{Deserialize, Serialize};

/// The model's parameters (`[model]` keys for `--set model.KEY=VALUE`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelParams {
    /// N, robots in the colony.
    pub n: f64,
    /// φ, prey appearing per second.
    pub phi: f64,
    /// α, rate at which one forager finds a given prey, per second.
    pub alpha: f64,
    /// β, rate at which a prey disappears by itself, per second.
    pub beta: f64,
    /// g, the value of a retrieved prey, in cost units.
    pub gain: f64,
    /// δ, the upkeep of each robot, per second.
    pub delta: f64,
    /// ε, the cost of each forager, per second.
    pub epsilon: f64,
    /// γ, the interference cost, per forager squared per second.
    pub gamma: f64,
}

impl Default for ModelParams {
    fn default() -> Self {
        ModelParams {
            n: 4.0,
            phi: 0.006,
            alpha: 0.001,
            beta: 0.0005,
            gain: 1.0,
            delta: 0.0,
            epsilon: 0.0005,
            gamma: 0.0001,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    #[serde(default)]
    model: ModelParams,
}

impl Params for ModelParams {
    const PARAMS: &'static [Param] = &[
        Param::new("n", "robots", "N, robots in the colony", Provenance::Thesis).range(0.0, 1e6),
        Param::new("phi", "1/s", "φ, prey appearing per second", Provenance::Thesis).range(0.0, 1e6),
        Param::new("alpha", "1/s", "α, rate at which one forager finds a given prey", Provenance::Choice)
            .range(0.0, 1e6),
        Param::new("beta", "1/s", "β, rate at which a prey disappears by itself", Provenance::Choice).range(0.0, 1e6),
        Param::new("gain", "cost", "g, the value of a retrieved prey", Provenance::Choice).range(0.0, 1e12),
        Param::new("delta", "cost/s", "δ, the upkeep of each robot", Provenance::Choice).range(0.0, 1e12),
        Param::new("epsilon", "cost/s", "ε, the cost of each forager", Provenance::Choice).range(0.0, 1e12),
        Param::new("gamma", "cost/s", "γ, the interference cost per forager squared", Provenance::Choice)
            .range(0.0, 1e12),
    ];

    fn check(&self, c: &Check) -> Result<(), RangeError> {
        if self.alpha == 0.0 && self.beta == 0.0 {
            return Err(c.fail("beta", 0, "α and β cannot both be 0 (P* would be infinite)"));
        }
        Ok(())
    }
}

impl ModelParams {
    /// Parameters from `model.KEY=VALUE` overrides, validated.
    pub fn from_sets(sets: &[String]) -> Result<ModelParams, ConfigError> {
        let mut t = toml::Table::new();
        for s in sets {
            apply_set(&mut t, s)?;
        }
        let m: ModelFile = from_table(t, "--set")?;
        preyswarm_sim::config::check_section(&m.model, &Check::new("model"))
            .map_err(|e| ConfigError::range("--set", e))?;
        Ok(m.model)
    }

    /// P*, the equilibrium number of prey with X foragers.
    pub fn equilibrium(&self, x: f64) -> f64 {
        self.phi / (self.alpha * x + self.beta)
    }
    /// i(X).
    pub fn income(&self, x: f64) -> f64 {
        self.gain * self.alpha * x * self.equilibrium(x)
    }
    /// c(X).
    pub fn cost(&self, x: f64) -> f64 {
        self.delta * self.n + self.epsilon * x + self.gamma * x * x
    }
    /// i(X) − c(X).
    pub fn net(&self, x: f64) -> f64 {
        self.income(x) - self.cost(x)
    }

    /// X̂ over the real interval [0, N] (a fine grid, then golden-section refinement around
    /// its best point) and the best whole number of foragers.
    pub fn optimum(&self) -> (f64, u64) {
        let steps = 10_000;
        let best = (0..=steps)
            .map(|k| self.n * k as f64 / steps as f64)
            .max_by(|a, b| self.net(*a).total_cmp(&self.net(*b)))
            .unwrap_or(0.0);
        let h = self.n / steps as f64;
        let (mut a, mut b) = ((best - h).max(0.0), (best + h).min(self.n));
        let g = (5f64.sqrt() - 1.0) / 2.0;
        for _ in 0..100 {
            let (c, d) = (b - g * (b - a), a + g * (b - a));
            if self.net(c) >= self.net(d) { b = d } else { a = c }
        }
        let x = (a + b) / 2.0;
        let whole =
            (0..=self.n.floor() as u64).max_by(|a, b| self.net(*a as f64).total_cmp(&self.net(*b as f64))).unwrap_or(0);
        (x, whole)
    }

    /// The model as a report section with its figure and table.
    pub fn section(&self) -> Section {
        let (x, whole) = self.optimum();
        let pts = |f: &dyn Fn(f64) -> f64| {
            (0..=400).map(|k| self.n * k as f64 / 400.0).map(|v| (v, f(v))).collect::<Vec<_>>()
        };
        let inc = pts(&|v| self.income(v));
        let cost = pts(&|v| self.cost(v));
        let net = pts(&|v| self.net(v));
        let ys = inc.iter().chain(&cost).chain(&net).map(|p| p.1);
        let (lo, hi) = ys.fold((0f64, 0f64), |(l, h), y| (l.min(y), h.max(y)));
        let plot = Plot::new(
            "Income and cost against the number of foragers",
            "foragers X",
            "value per second",
            (0.0, self.n.max(1e-9)),
            (lo * 1.1, hi * 1.15 + 1e-12),
        )
        .with(line("income i(X)", inc, PALETTE[0]))
        .with(dashed("cost c(X)", cost, PALETTE[1]))
        .with(line("net i(X) − c(X)", net, PALETTE[2]))
        .with(Item::VLine { label: Some(format!("X̂ = {x:.3}")), x, color: PALETTE[7].into() });
        let mut t = Table::new(
            "model",
            "The model's parameters and optimum.",
            &[
                "N",
                "phi",
                "alpha",
                "beta",
                "gain",
                "delta",
                "epsilon",
                "gamma",
                "x_hat",
                "x_hat_whole",
                "p_star_at_x_hat",
                "net_at_x_hat",
            ],
            true,
        );
        t.push(
            [
                self.n,
                self.phi,
                self.alpha,
                self.beta,
                self.gain,
                self.delta,
                self.epsilon,
                self.gamma,
                x,
                whole as f64,
                self.equilibrium(x),
                self.net(x),
            ]
            .iter()
            .map(|v| format!("{v}"))
            .collect(),
        );
        Section {
            id: "model".into(),
            title: "The model of Section 1.2".into(),
            paragraphs: vec![format!(
                "With N = {}, φ = {}, α = {}, β = {}, g = {}, δ = {}, ε = {}, γ = {}: the net gain i(X) − c(X) is largest at X̂ = {x:.3} foragers (best whole number: {whole}), where P\\* = {:.2} prey lie in the arena. Change any parameter with `preyswarm model --set model.KEY=VALUE`.",
                self.n, self.phi, self.alpha, self.beta, self.gain, self.delta, self.epsilon, self.gamma, self.equilibrium(x)
            )],
            tables: vec![t],
            figures: vec![Figure {
                name: "model".into(),
                caption: "Income i(X) = gαXφ/(αX + β), cost c(X) = δN + εX + γX² and their difference against the number of foragers X; the dashed line marks the optimum X̂.".into(),
                panels: vec![plot],
                columns: 1,
            }],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_optimum_solves_the_first_order_condition() {
        let m = ModelParams::default();
        let (x, whole) = m.optimum();
        // d/dX [gαφX/(αX+β)] = gαφβ/(αX+β)² = ε + 2γX at an interior optimum.
        let lhs = m.gain * m.alpha * m.phi * m.beta / (m.alpha * x + m.beta).powi(2);
        let rhs = m.epsilon + 2.0 * m.gamma * x;
        assert!((lhs - rhs).abs() < 1e-9, "{lhs} vs {rhs} at {x}");
        assert!(x > 0.0 && x < m.n);
        assert!(
            m.net(whole as f64) >= m.net(whole as f64 + 1.0)
                && (whole == 0 || m.net(whole as f64) >= m.net(whole as f64 - 1.0))
        );
        // Without costs every robot should forage.
        let free = ModelParams { epsilon: 0.0, gamma: 0.0, ..m };
        assert!((free.optimum().0 - free.n).abs() < 1e-6);
    }

    #[test]
    fn bad_parameters_are_refused_with_their_key() {
        let e = ModelParams::from_sets(&["model.alpha=-1".into()]).unwrap_err().to_string();
        assert!(e.contains("model.alpha"), "{e}");
        let e = ModelParams::from_sets(&["model.alfa=1".into()]).unwrap_err().to_string();
        assert!(e.contains("unknown field"), "{e}");
        assert_eq!(ModelParams::from_sets(&["model.n=10".into()]).unwrap().n, 10.0);
    }
}
