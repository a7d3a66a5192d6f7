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
