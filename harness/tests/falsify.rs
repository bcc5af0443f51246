//! `uav-erg falsify` (SPEC section 15): the paper's design survives a short search, the
//! same search finds a counterexample once a certificate is weakened after the design,
//! and a bad space is a typed error (library and binary, exit code 2).

use std::path::PathBuf;
use std::process::Command;
use uav_erg::design::Design;
use uav_erg::scenario::Scenario;
use uav_erg_harness::experiments::falsify::{
    check_space, falsify, parse_space, write, FalsifyOptions, FalsifyReport,
};
use uav_erg_harness::plant::PlantKind;
use uav_erg_harness::HarnessError;

const BUDGET: usize = 24;

/// The paper's scenario, shortened (the approach to the wall and the sphere is within
/// the first 20 s).
fn paper() -> Scenario {
    let mut s = Scenario::paper();
    s.duration_s = 20.0;
    s
}

fn options() -> FalsifyOptions {
    FalsifyOptions {
        budget: BUDGET,
        seed: 1,
        plant: PlantKind::Ideal,
        space: None,
        progress: false,
        shards: 1,
    }
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("uav-erg-falsify-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn check_report(r: &FalsifyReport) {
    assert_eq!(r.trials.len(), BUDGET);
    assert_eq!(
        r.refused_count,
        r.trials.iter().filter(|t| t.refused).count()
    );
    for (i, t) in r.trials.iter().enumerate() {
        assert_eq!(t.index, i);
        assert_eq!(t.refused, t.refusal.is_some());
        assert_eq!(t.refused, t.score.is_none());
        assert!(t.refused || !t.verdict.is_empty());
    }
}

#[test]
/// A short search at seed 1 (20 s flights) finds none; seed 3 at budget 200 does (README
/// "The falsifier"): this pins the search and the scoring, not the certificate.
fn the_paper_design_has_no_counterexample_in_a_short_seed_1_search() {
    let r = falsify(&paper(), &options(), &|_| {}).unwrap();
    check_report(&r);
    let dir = out_dir("paper");
    write(&dir, &r).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("falsify.json")).unwrap()).unwrap();
    assert_eq!(json["trials"].as_array().unwrap().len(), BUDGET);
    assert_eq!(json["budget"], BUDGET);
    assert_eq!(json["refused_count"], r.refused_count);
    assert!(dir.join("falsify.png").metadata().unwrap().len() > 1000);
    let flown = r.trials.iter().filter(|t| !t.refused).count();
    eprintln!("{}; flown {flown}, best score {:?}", r.line(), r.best_score);
    assert!(flown > 0, "every trial refused");
    let ce: Vec<_> = r.trials.iter().filter(|t| t.counterexample).collect();
    assert!(
        ce.is_empty(),
        "counterexample(s) on the paper design: {:?}",
        ce.iter()
            .map(|t| (
                &t.parameters,
                &t.counterexample_constraints,
                &t.deepest_violation
            ))
            .collect::<Vec<_>>()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_weakened_sphere_certificate_is_falsified() {
    // The constraints the ERG enforces are the scenario's, inflated by the vehicle's
    // radius and tightened by the certificate. Hand it a sphere 2 m smaller than that
    // (more than the static margin delta = 1 m and the sampled tightening) and
    // Gamma_obs = dist^2 / cw_pinv_cw 20x larger, while the table still says `sampled`:
    // the path around the sphere on the way to (0, 80, 0) cuts into it.
    let weaken = |d: &mut Design| {
        d.cw_pinv_cw *= 0.05;
        for s in &mut d.params.spheres {
            s.radius -= 2.0;
        }
    };
    let r = falsify(&paper(), &options(), &weaken).unwrap();
    check_report(&r);
    eprintln!("{}", r.line());
    assert!(r.counterexamples_count > 0, "{}", r.line());
    let t = r.first_counterexample().unwrap();
    assert!(!t.counterexample_constraints.is_empty());
    let toml = uav_erg_harness::experiments::falsify::counterexample_toml(t).unwrap();
    assert!(toml.starts_with("# counterexample"));
    // the printed scenario reads back (the flight can be replayed with `uav-erg fly`)
    Scenario::from_toml(&toml).unwrap();
}

#[test]
fn a_bad_space_is_a_typed_error_naming_the_field() {
    let s = paper();
    let unknown = parse_space("[[param]]\nname = \"wall2_d\"\nlo = 0.0\nhi = 1.0\n").unwrap();
    let e = check_space(&s, &unknown).unwrap_err();
    assert!(matches!(e, HarnessError::Param(_)));
    assert!(
        e.to_string().contains("param[0].name") && e.to_string().contains("wall2_d"),
        "{e}"
    );
    let inverted = parse_space("[[param]]\nname = \"kp\"\nlo = 2.0\nhi = 1.0\n").unwrap();
    let e = falsify(
        &s,
        &FalsifyOptions {
            space: Some(inverted),
            ..options()
        },
        &|_| {},
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("param[0] (kp)") && e.to_string().contains("lo must be <= hi"),
        "{e}"
    );
    assert!(parse_space("[[param]]\nname = \"kp\"\nlow = 1.0\nhi = 2.0\n").is_err());

    // the binary: exit code 2, one line naming the field
    let dir = out_dir("bad-space");
    std::fs::create_dir_all(&dir).unwrap();
    let space = dir.join("space.toml");
    std::fs::write(
        &space,
        "[[param]]\nname = \"no_such_knob\"\nlo = 0.0\nhi = 1.0\n",
    )
    .unwrap();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = Command::new(env!("CARGO_BIN_EXE_uav-erg"))
        .arg("falsify")
        .arg(root.join("scenarios/paper.toml"))
        .args(["--budget", "4", "--no-progress", "--space"])
        .arg(&space)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("param[0].name") && err.contains("no_such_knob"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Sharded: the searches run anywhere (here one by one, as Ray tasks would, through
/// falsify.json's text) and merged give the same report as `falsify` with `shards`,
/// but for wall-clock time; each search is the one-shard search of its own seed.
#[test]
fn sharded_searches_merge_to_the_same_report() {
    use uav_erg_harness::experiments::falsify::{falsify_shard, merge, shard_options};
    let s = Scenario::paper();
    let opts = FalsifyOptions {
        budget: 13,
        shards: 2,
        ..options()
    };
    let whole = falsify(&s, &opts, &|_| {}).unwrap();
    let parts: Vec<FalsifyReport> = [1, 0]
        .iter()
        .map(|&k| {
            let r = falsify_shard(&s, &opts, k, &|_| {}).unwrap();
            // as a Ray task returns it: falsify.json's text
            serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap()
        })
        .collect();
    let mut merged = merge(parts, &opts).unwrap();
    merged.wall_clock_s = whole.wall_clock_s;
    assert_eq!(merged, whole);
    assert_eq!((whole.trials.len(), whole.shards), (13, 2));
    assert_eq!(
        whole.trials.iter().filter(|t| t.shard == 0).count(),
        shard_options(&opts, 0).budget
    );
    assert!(whole.trials.iter().enumerate().all(|(i, t)| t.index == i));
    // a shard missing, or too many shards for the budget: refused with the rule
    let lone = falsify_shard(&s, &opts, 0, &|_| {}).unwrap();
    assert!(merge(vec![lone], &opts)
        .unwrap_err()
        .to_string()
        .contains("exactly once"));
    let e = falsify(&s, &FalsifyOptions { shards: 7, ..opts }, &|_| {}).unwrap_err();
    assert!(e.to_string().contains("--shards"), "{e}");
}
