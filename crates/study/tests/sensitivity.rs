//! Morris and Sobol' estimates against SALib's on fixed samples, and against the analytic
//! indices of the Ishigami function with preyswarm's own designs.

use preyswarm_study::sensitivity::{morris_indices, morris_sample, saltelli, sobol_indices};
use serde_json::Value;

fn fixture() -> Value {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/salib.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn vec(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(vec).collect()
}

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

#[test]
fn sobol_indices_match_salib_on_the_same_sample() {
    for (name, d) in [("ishigami", 3), ("sobol_g", 8)] {
        let f = &fixture()[name]["sobol"];
        let y = vec(&f["y"]);
        let s = sobol_indices(&y, d, 0, 1);
        assert!(close(&s.s1, &vec(&f["s1"]), 1e-10), "{name} S1: {:?} vs {:?}", s.s1, vec(&f["s1"]));
        assert!(close(&s.st, &vec(&f["st"]), 1e-10), "{name} ST: {:?} vs {:?}", s.st, vec(&f["st"]));
    }
}

#[test]
fn morris_measures_match_salib_on_the_same_trajectories() {
    for (name, d) in [("ishigami", 3), ("sobol_g", 8)] {
        let f = &fixture()[name]["morris"];
        let m = morris_indices(&matrix(&f["x"]), &vec(&f["y"]), d, 4);
        let get = |k: fn(&preyswarm_study::sensitivity::Morris) -> f64| m.iter().map(k).collect::<Vec<_>>();
        assert!(close(&get(|x| x.mu), &vec(&f["mu"]), 1e-10), "{name} mu");
        assert!(close(&get(|x| x.mu_star), &vec(&f["mu_star"]), 1e-10), "{name} mu_star");
        assert!(close(&get(|x| x.sigma), &vec(&f["sigma"]), 1e-10), "{name} sigma");
    }
}

fn ishigami(x: &[f64]) -> f64 {
    let p = |u: f64| -std::f64::consts::PI + 2.0 * std::f64::consts::PI * u;
    let (a, b, c) = (p(x[0]), p(x[1]), p(x[2]));
    a.sin() + 7.0 * b.sin().powi(2) + 0.1 * c.powi(4) * a.sin()
}

#[test]
fn our_designs_recover_the_analytic_indices_of_the_ishigami_function() {
    // S1 = (0.3139, 0.4424, 0), ST = (0.5576, 0.4424, 0.2437) for a = 7, b = 0.1.
    let x = saltelli(4096, 3, 3);
    assert_eq!(x.len(), 4096 * 5);
    let y: Vec<f64> = x.iter().map(|p| ishigami(p)).collect();
    let s = sobol_indices(&y, 3, 100, 3);
    assert!(close(&s.s1, &[0.3139, 0.4424, 0.0], 0.03), "S1 {:?}", s.s1);
    assert!(close(&s.st, &[0.5576, 0.4424, 0.2437], 0.03), "ST {:?}", s.st);
    // The bootstrap intervals are of the size of the estimates' error.
    assert!(s.s1_conf.iter().chain(&s.st_conf).all(|&c| c > 0.0 && c < 0.1), "{:?}", s);
    assert_eq!(s, sobol_indices(&y, 3, 100, 3), "the same seed, the same intervals");
    // Morris ranks x1 and x2 above x3 in importance and flags x1's interaction with x3.
    let xm = morris_sample(200, 3, 4, 5);
    assert_eq!(xm.len(), 200 * 4);
    for t in xm.chunks(4) {
        for w in t.windows(2) {
            let moved = (0..3).filter(|&j| w[0][j] != w[1][j]).count();
            assert_eq!(moved, 1, "one factor moves per step");
        }
    }
    let ym: Vec<f64> = xm.iter().map(|p| ishigami(p)).collect();
    let m = morris_indices(&xm, &ym, 3, 4);
    assert!(m[0].mu_star > m[2].mu_star && m[1].mu_star > m[2].mu_star, "{m:?}");
    assert!(m[0].sigma > 0.5 * m[0].mu_star, "x1 interacts with x3: {m:?}");
}

use preyswarm_study::campaign::{ReproduceOptions, run_campaign};
use preyswarm_study::metrics::Metrics;
use preyswarm_study::sensitivity::plan::{Plan, dummy_seed};

const SMALL: &str = r#"
seed = 4
outputs = ["e0_mean_s", "nu_base", "retrieved_control"]
[campaign]
pairs = 2
e0_trials = 3
[morris]
trajectories = 2
[sobol]
n = 4
top = 1
resamples = 10
[[factors]]
key = "front_sensor.half_distance"
min = 0.06
max = 0.20
[[factors]]
key = "controller.wedged_turn"
type = "bool"
"#;

#[test]
fn a_plan_gives_the_same_indices_on_one_thread_or_two_and_its_points_are_the_campaigns() {
    let plan = Plan::from_text(SMALL, "small.toml").unwrap();
    let on = |n| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap().install(|| plan.run(true).unwrap());
    let (a, b) = (on(1), on(2));
    assert_eq!(a, b);
    // Three factors with the dummy; two trajectories of four points; the Sobol' design over
    // the screen's top factor and the dummy: 4 × (2 + 2) points.
    assert_eq!(a.factors.len(), 3);
    assert_eq!(a.points.iter().filter(|p| p.design == "morris").count(), 8);
    assert_eq!(a.points.iter().filter(|p| p.design == "sobol").count(), 16);
    assert_eq!(a.sobol_factors.len(), 2);
    // The dummy changes only the campaigns' seed: E0's mean moves with it (new prey and
    // robots), and a point's seed is the plan's exactly when the dummy is not in play.
    assert!(a.morris[0][2].mu_star > 0.0, "a new draw moves E0's mean");
    assert_ne!(dummy_seed(4, 0.0), dummy_seed(4, 2.0 / 3.0));
    // A point's outputs are its campaign's metrics.
    let (u, y) = (&a.points[0].unit, &a.points[0].outputs);
    let u: Vec<f64> = u.iter().map(|x| x.unwrap()).collect();
    let sets = vec![plan.factors[0].set(u[0]), plan.factors[1].set(u[1])];
    let seed = dummy_seed(4, u[2]);
    let o = ReproduceOptions { pairs: 2, e0_trials: 3, seed, quiet: true, sets, ..ReproduceOptions::default() };
    let m = Metrics::of(&run_campaign(&o, false).unwrap(), seed);
    assert_eq!(y, &vec![m.get("e0_mean_s"), m.get("nu_base"), m.get("retrieved_control")]);
    // The report has its tables, and the manifest the plan and its hash.
    let r = a.report(&plan, SMALL);
    let names: Vec<&str> = r.sections.iter().flat_map(|s| &s.tables).map(|t| t.name.as_str()).collect();
    assert_eq!(names, ["morris", "sobol", "points"]);
    assert_eq!(r.manifest["plan"], SMALL);
}

#[test]
fn a_campaign_s_metrics_are_the_report_s_figures() {
    let o = ReproduceOptions { pairs: 3, e0_trials: 4, seed: 2, quiet: true, ..ReproduceOptions::default() };
    let c = run_campaign(&o, false).unwrap();
    let m = Metrics::of(&c, 2);
    let pairs = c.pairs();
    let (sections, _) = preyswarm_study::analysis::e2(&pairs, 2);
    let table = |name: &str| sections.iter().flat_map(|s| &s.tables).find(|t| t.name == name).unwrap().clone();
    let nu = table("e2_nu_final");
    let last = nu.rows.len() - 1;
    assert_eq!(format!("{:.3}", m.get("nu_base").unwrap()), nu.cell(last, "base_nu").unwrap());
    let act = table("e2_activity_average");
    assert_eq!(format!("{:.3}", m.get("prey_in_arena_control").unwrap()), act.cell(1, "control").unwrap());
    let perf = table("e2_performance");
    let retrieved: f64 = (0..3).map(|k| perf.cell(k, "retrieved_control").unwrap().parse::<f64>().unwrap()).sum();
    let appeared: f64 = (0..3).map(|k| perf.cell(k, "appeared").unwrap().parse::<f64>().unwrap()).sum();
    assert!((m.get("retrieved_fraction_control").unwrap() - retrieved / appeared).abs() < 1e-12);
    assert!((m.get("retrieved_control").unwrap() - retrieved / 3.0).abs() < 1e-12);
}

#[test]
fn a_plan_that_cannot_run_is_refused_with_its_key() {
    let bad = |from: &str, to: &str| Plan::from_text(&SMALL.replace(from, to), "p.toml").unwrap_err().to_string();
    let e = bad("\"nu_base\"", "\"nu_bass\"");
    assert!(e.contains("p.toml") && e.contains("outputs") && e.contains("nu_bass"), "{e}");
    let e = bad("max = 0.20", "max = 0.01");
    assert!(e.contains("factors[0].min"), "{e}");
    let e = bad("min = 0.06", "min = -1.0");
    assert!(e.contains("front_sensor.half_distance"), "the simulator's own check names the key: {e}");
    let e = bad("trajectories = 2", "trajectories = 0");
    assert!(e.contains("morris"), "{e}");
    let e = bad("key = \"controller.wedged_turn\"", "key = \"dummy\"");
    assert!(e.contains("dummy"), "{e}");
    assert!(Plan::from_text("outputs = [\"e0_mean_s\"]\nfactors = []\n", "p.toml").is_err());
    assert!(Plan::builtin("thesis").is_some());
}
