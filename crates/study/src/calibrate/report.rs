//! A calibration's outputs: the fitted values with their uncertainty, the targets against
//! the simulation before and after, the measured and simulated E0 distributions, the
//! optimiser's trace, the calibrated configurations and the manifest.

use super::Calibration;
use super::objective::Reference;
use super::observe::Simulated;
use super::plan::Plan;
use preyswarm_report::{Figure, PALETTE, Plot, Report, Section, Table, dashed, line};
use preyswarm_sim::config::{ConfigError, Loaded};
use serde_json::json;

fn cdf_points(sim: &Simulated) -> Vec<(f64, f64)> {
    let mut x: Vec<f64> = sim.e0.iter().flatten().copied().collect();
    x.sort_by(f64::total_cmp);
    let n = sim.e0.len().max(1) as f64;
    let mut pts = vec![(0.0, 0.0)];
    pts.extend(x.iter().enumerate().map(|(i, &t)| (t, (i + 1) as f64 / n)));
    pts
}

impl Calibration {
    /// The calibrated configurations: file name and TOML text, one per preset of the plan.
    pub fn configurations(&self, plan: &Plan) -> Result<Vec<(String, String)>, ConfigError> {
        let mut sets = plan.sets.clone();
        sets.extend(super::fit::sets(plan, &self.fit.values));
        let mut out = Vec::new();
        let presets = plan.colony.iter().map(|c| c.preset.clone()).chain(plan.e0.iter().map(|e| e.preset.clone()));
        for name in presets {
            let config = Loaded::preset(&name, &sets)?.config;
            let head = format!(
                "# {name}, calibrated by `preyswarm calibrate` (preyswarm {}): {}\n",
                preyswarm_sim::provenance::long_version(),
                sets.join(", ")
            );
            out.push((format!("calibrated-{name}.toml"), head + &config.to_toml()));
        }
        Ok(out)
    }

    fn fit_table(&self, plan: &Plan) -> Table {
        let mut t = Table::new(
            "calibration_fit",
            "Each parameter: its bounds, the start, the fitted value and its uncertainty sd, the larger of sd_curvature (from the distance's curvature at the fit, 2·H⁻¹; `undetermined`: near the fit the distance is too flat or too noisy to show one) and sd_refits (the standard deviation over the fit and the refits, each refit on new random numbers with the targets redrawn within their sampling errors), the 95 % interval (the larger of 1.96 curvature sds and Student's t for the number of refits times the refits' sd), and each refit's value.",
            &[
                "key",
                "min",
                "max",
                "start",
                "fitted",
                "sd",
                "ci95_low",
                "ci95_high",
                "sd_curvature",
                "sd_refits",
                "refits",
            ],
            true,
        );
        let sd = self.uncertainty();
        let half = self.half_width_95();
        let by_refits = self.refit_sd();
        for (k, p) in plan.parameter.iter().enumerate() {
            let refits: Vec<String> = self.refits.iter().map(|r| format!("{:.4}", r.values[k])).collect();
            t.push(vec![
                p.key.clone(),
                format!("{}", p.min),
                format!("{}", p.max),
                format!("{:.4}", self.start[k]),
                format!("{:.4}", self.fit.values[k]),
                sd[k].map_or("—".into(), |s| format!("{s:.4}")),
                half[k].map_or("—".into(), |h| format!("{:.4}", self.fit.values[k] - h)),
                half[k].map_or("—".into(), |h| format!("{:.4}", self.fit.values[k] + h)),
                match self.curvature.as_ref().map(|c| c[k]) {
                    Some(super::curvature::Spread::Sd(s)) => format!("{s:.4}"),
                    Some(super::curvature::Spread::Undetermined) => "undetermined".into(),
                    None => "—".into(),
                },
                by_refits[k].map_or("—".into(), |s| format!("{s:.4}")),
                refits.join(" "),
            ]);
        }
        t
    }

    fn targets_table(&self) -> Table {
        let mut t = Table::new(
            "calibration_targets",
            "Each target: measured, simulated at the start and at the fit, and its term of the distance there (z², or the constraint's penalty; e0_ks: the Kolmogorov–Smirnov distance to the measured distribution).",
            &["target", "measured", "start", "start_term", "fitted", "fitted_term"],
            true,
        );
        for (a, b) in self.start_terms.iter().zip(&self.fit.terms) {
            t.push(vec![
                a.name.clone(),
                if a.name == "e0_ks" { "0".into() } else { format!("{:.4}", a.measured) },
                format!("{:.4}", a.simulated),
                format!("{:.3}", a.value),
                format!("{:.4}", b.simulated),
                format!("{:.3}", b.value),
            ]);
        }
        t
    }

    fn trace_table(&self, plan: &Plan) -> Table {
        let mut cols: Vec<&str> = vec!["evaluation", "fit"];
        cols.extend(plan.parameter.iter().map(|p| p.key.as_str()));
        cols.push("distance");
        let names: Vec<String> =
            self.trace.first().map_or(vec![], |e| e.terms.iter().map(|t| t.name.clone()).collect());
        cols.extend(names.iter().map(|s| s.as_str()));
        let mut t = Table::new(
            "calibration_trace",
            "Every evaluation of the optimiser, in order: which fit (0 the main one), the values, the distance and its terms.",
            &cols,
            false,
        );
        for (i, e) in self.trace.iter().enumerate() {
            let mut row = vec![(i + 1).to_string(), e.fit.to_string()];
            row.extend(e.values.iter().map(|v| format!("{v:.6}")));
            row.push(format!("{:.4}", e.cost));
            row.extend(e.terms.iter().map(|t| format!("{:.4}", t.value)));
            t.push(row);
        }
        t
    }

    fn cdf_figure(&self) -> Option<Figure> {
        let e = self.targets.e0.as_ref()?;
        let (start, fitted) = &self.simulated;
        let xmax = cdf_points(fitted).iter().map(|p| p.0).fold(4.0 * e.mean, f64::max).min(fitted.e0_cap_s.max(1.0));
        let reference: Vec<(f64, f64)> =
            (0..=200).map(|i| xmax * i as f64 / 200.0).map(|t| (t, e.reference.cdf(t))).collect();
        let label = match e.reference {
            Reference::Geometric(m) => format!("measured: geometric, mean {m:.0} s"),
            Reference::Trials(_) => "measured trials (Kaplan–Meier)".into(),
        };
        let plot = Plot::new("Time to find a prey (E0)", "time to find (s)", "P(found by t)", (0.0, xmax), (0.0, 1.0))
            .with(line(&label, reference, "#000000"))
            .with(dashed("simulated at the start", cdf_points(start), PALETTE[1]))
            .with(line("simulated at the fit", cdf_points(fitted), PALETTE[0]));
        Some(Figure {
            name: "calibration_e0_cdf".into(),
            caption: format!(
                "The measured distribution of E0's times to find against the simulated one ({} trials) at the start and at the fit.",
                fitted.e0.len()
            ),
            panels: vec![plot],
            columns: 1,
        })
    }

    /// The report: fit, targets, E0's distributions, trace, manifest.
    pub fn report(&self, plan: &Plan, plan_text: &str) -> Report {
        let sd = self.uncertainty();
        let summary: Vec<String> = plan
            .parameter
            .iter()
            .enumerate()
            .map(|(k, p)| match sd[k] {
                Some(s) => format!("`{}` = {:.4} ± {s:.4}", p.key, self.fit.values[k]),
                None => format!("`{}` = {:.4}", p.key, self.fit.values[k]),
            })
            .collect();
        let section = Section {
            id: "calibration".into(),
            title: "Calibration".into(),
            paragraphs: vec![format!(
                "Fitted {} by Nelder–Mead on common random numbers (master seed {}): {} evaluations, distance {:.3} (at the start {:.3}); the uncertainty from the distance's curvature at the fit and {} refits. Every trial and run draws a fresh robot pool from the master seed, so the fit is to the robot population, not to particular robots.",
                summary.join(", "),
                plan.seed,
                self.fit.evaluations,
                self.fit.cost,
                self.start_terms.iter().map(|t| t.value).sum::<f64>(),
                self.refits.len(),
            )],
            tables: vec![self.fit_table(plan), self.targets_table(), self.trace_table(plan)],
            figures: self.cdf_figure().into_iter().collect(),
        };
        let hash = crate::sensitivity::plan::fnv1a(plan_text.as_bytes());
        let (by_curvature, by_refits, half) = (self.curvature_sd(), self.refit_sd(), self.half_width_95());
        Report {
            title: "preyswarm — calibration".into(),
            intro: vec![format!("preyswarm {}.", preyswarm_sim::provenance::long_version())],
            sections: vec![section],
            manifest: json!({
                "provenance": preyswarm_sim::provenance::block(),
                "plan": plan_text,
                "plan_hash": format!("{hash:016x}"),
                "seed": plan.seed,
                "parameters": plan.parameter.iter().enumerate().map(|(k, p)| json!({
                    "key": p.key, "fitted": self.fit.values[k], "sd": sd[k], "start": self.start[k],
                    "sd_curvature": by_curvature[k], "sd_refits": by_refits[k], "ci95_half_width": half[k],
                })).collect::<Vec<_>>(),
                "distance": self.fit.cost,
                "evaluations": self.fit.evaluations,
                "refits": self.refits.len(),
            }),
        }
    }
}
