//! The robustness campaign (`campaign --robustness`), small: the shipped class file on a
//! couple of geometries (the full run is `--cases 200`, README "Robustness"), its
//! report's shape and determinism; and bad disturbance input exits 2 with one line
//! naming field, value and rule.

use std::path::{Path, PathBuf};
use std::process::Command;
use uav_erg_harness::plant::PlantKind;
use uav_erg_harness::robustness::{
    class_indices, class_refusal, generate_case, merge, merge_classes, run, run_case, run_classes,
    run_range, CaseResult, RobustnessFile,
};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[test]
fn the_shipped_classes_fly_and_report_one_entry_each_deterministically() {
    let f = RobustnessFile::from_file(&root().join("scenarios/robustness.toml")).unwrap();
    assert!(f.classes.len() >= 10, "{} classes", f.classes.len());
    let a = run(&f, 2, 3, PlantKind::Quadrotor, 2, false).unwrap();
    assert_eq!(a.classes.len(), f.classes.len());
    for c in &a.classes {
        assert_eq!(c.without_margin.cases, 2, "{}", c.name);
        assert_eq!(c.with_margin.cases + c.margin_inadmissible, 2, "{}", c.name);
        assert!((0.0..=1.0).contains(&c.without_margin.reached_fraction));
    }
    // the nominal class is the campaign's own: safe, and the margin keeps more clearance
    let nominal = &a.classes[0];
    assert_eq!(nominal.name, "nominal");
    let v = &nominal.without_margin.violating_cases;
    assert_eq!(v.thrust + v.attitude + v.wall + v.sphere, 0);
    assert!(a.robust_margin_m > 0.0);
    let by = |n: &str| {
        &a.classes
            .iter()
            .find(|c| c.name == n)
            .unwrap()
            .without_margin
    };
    // a class's gains reach the controller: the sensing gains ride out the noise that the
    // paper's (crossover ~420 rad/s) amplify past tau_max
    assert_eq!(by("sensor noise").violating_cases.torque, 0);
    assert!(by("sensor noise, paper gains").violating_cases.torque > 0);
    // the quadrotor receives the torque a rotor fault needs (~0.47 N m, over tau_max: no
    // clamp at the design limit, `Plant::models_actuators`) and keeps its attitude
    let fault = by("rotor 1 at 70 %");
    assert_eq!(fault.violating_cases.torque, 2);
    assert_eq!(
        fault.violating_cases.attitude + fault.violating_cases.wall,
        0
    );
    // the wider tolerances reach the "reached" test: 8 m/s gusts and the wind's yaw
    // offset are inside 0.5 m and 3 deg, not inside the campaign's 0.1 m and 1 deg
    assert!(by("wind 8 m/s + Dryden").reached_fraction > 0.0);
    // deterministic for a seed (two classes, again)
    let mut g = f.clone();
    g.classes.truncate(2);
    let b = run(&g, 2, 3, PlantKind::Quadrotor, 1, false).unwrap();
    for (x, y) in a.classes.iter().zip(&b.classes) {
        assert_eq!(x.without_margin, y.without_margin);
        assert_eq!(x.with_margin, y.with_margin);
    }
    // `campaign --class`: a subset keeps each class's index, so its rows are the whole
    // file's
    let last = f.classes.len() - 1;
    let names = [f.classes[last].name.clone(), f.classes[1].name.clone()];
    let only = class_indices(&f, &names).unwrap();
    assert_eq!(only, vec![1, last]);
    let sub = run_classes(&f, &only, 2, 3, PlantKind::Quadrotor, 2, false).unwrap();
    assert_eq!(sub.classes.len(), 2);
    for (x, &i) in sub.classes.iter().zip(&only) {
        assert_eq!(x.name, a.classes[i].name);
        assert_eq!(x.without_margin, a.classes[i].without_margin);
        assert_eq!(x.with_margin, a.classes[i].with_margin);
    }
    assert!(class_indices(&f, &["no such class".to_string()]).is_err());
    // the figure and the files
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("robustness-small");
    uav_erg_harness::robustness::write(&dir, &b).unwrap();
    for f in ["robustness.json", "robustness.md", "robustness.png"] {
        assert!(dir.join(f).metadata().unwrap().len() > 100, "{f}");
    }
}

#[test]
fn shards_in_any_order_merge_into_the_runs_report_through_json() {
    let mut f = RobustnessFile::from_file(&root().join("scenarios/robustness.toml")).unwrap();
    f.classes.truncate(2);
    let whole = run(&f, 3, 5, PlantKind::Quadrotor, 2, false).unwrap();
    // shards: class 1 first, class 0 split at case 2, each through a JSON line and back
    let hidden = indicatif::ProgressBar::hidden();
    let mut lines = Vec::new();
    for (class, first, n) in [(1, 0, 3), (0, 2, 1), (0, 0, 2)] {
        for r in run_range(&f, class, first, n, 5, PlantKind::Quadrotor, 1, &hidden).unwrap() {
            lines.push(serde_json::to_string(&r).unwrap());
        }
    }
    let back: Vec<CaseResult> = lines
        .iter()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let merged = merge(
        &f,
        3,
        5,
        PlantKind::Quadrotor,
        back.clone(),
        whole.wall_clock_s,
    )
    .unwrap();
    assert_eq!(merged, whole);
    // a missing or repeated case is an error, not a smaller report
    let mut short = back.clone();
    short.pop();
    assert!(merge(&f, 3, 5, PlantKind::Quadrotor, short, 0.0).is_err());
    let mut twice = back;
    let last = *twice.last().unwrap();
    twice.pop();
    twice.push(twice[0]);
    assert!(merge(&f, 3, 5, PlantKind::Quadrotor, twice.clone(), 0.0).is_err());
    twice.pop();
    twice.push(last);
    assert!(merge(&f, 3, 5, PlantKind::Quadrotor, twice, 0.0).is_ok());
}

#[test]
fn a_bad_class_value_is_an_error_naming_class_field_value_and_rule() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("robustness-bad");
    std::fs::create_dir_all(&dir).unwrap();
    for (extra, needles) in [
        (
            "tolerance_m = -0.5",
            &["class[0] (x).tolerance_m", "-0.5", "> 0"][..],
        ),
        ("tau_m = 0.0", &["class[0] (x).tau_m", "0", "> 0 [s]"][..]),
        (
            "gains = { kp = 1.0, kd = 1.4, hp = -1.0, hd = 0.1 }",
            &["class[0] (x).", "-1"][..],
        ),
        ("speed = 3.0", &["speed"][..]),
    ] {
        let p = dir.join("bad.toml");
        std::fs::write(
            &p,
            format!("robust_margin = 1.0\n[[class]]\nname = \"x\"\n{extra}\n"),
        )
        .unwrap();
        let e = RobustnessFile::from_file(&p).unwrap_err().to_string();
        assert_eq!(e.lines().count(), 1, "one line: {e}");
        for n in needles {
            assert!(e.contains(n), "{extra}: names {n:?}: {e}");
        }
    }
}

fn bad(name: &str, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join("scenarios/paper.toml")).unwrap();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("disturbance-bad");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, format!("{text}\n{extra}\n")).unwrap();
    p
}

fn fails_with(path: &Path, needles: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_uav-erg"))
        .args(["design", path.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(e.trim().lines().count(), 1, "one line: {e}");
    for n in needles {
        assert!(e.contains(n), "names {n:?}: {e}");
    }
}

#[test]
fn bad_disturbance_input_exits_2_naming_field_value_and_rule() {
    fails_with(
        &bad(
            "rotor5.toml",
            "[[faults]]\nrotor = 5\nefficiency = 0.7\nt = 1.0",
        ),
        &["faults[0].rotor", "5", "numbered 1 to 4"],
    );
    fails_with(
        &bad("sigma.toml", "[sensing]\nsigma_v = -0.1"),
        &["sensing.sigma_v", "-0.1", ">= 0"],
    );
    fails_with(
        &bad("unknown.toml", "[wind]\nmean = [1.0, 0.0, 0.0]\ngust = 3.0"),
        &["gust"],
    );
    fails_with(
        &bad(
            "length.toml",
            "[wind]\nturbulence = { sigma = [1.0, 1.0, 1.0], length = [10.0, -1.0, 5.0] }",
        ),
        &["wind.turbulence.length[1]", "-1", "> 0"],
    );
}

/// `campaign --robustness scenarios/robustness.toml --class "all together, fault-tolerant"
/// --cases 40 --seed 3` aborted at case 17: the campaign's geometry there (its third
/// draw) has sphere 1 and wall 2 apart for the paper's gains, not for the class's gains
/// and their larger tightening (Theorem 2). The case is drawn again from its own stream,
/// the same for every run, and every other case stays the campaign's.
#[test]
fn a_geometry_a_class_refuses_is_drawn_again_deterministically() {
    let f = RobustnessFile::from_file(&root().join("scenarios/robustness.toml")).unwrap();
    let class = class_indices(&f, &["all together, fault-tolerant".to_string()]).unwrap()[0];
    let (seed, case) = (3, 17);
    let (drawn, design, _) = uav_erg_harness::campaign::generate(seed, case).unwrap();
    let refusal = class_refusal(&f, class, seed, case, &drawn, &design)
        .unwrap()
        .expect("the class refuses the campaign's draw");
    assert!(
        refusal.field().starts_with("Theorem 2:"),
        "the refusal names Theorem 2: {refusal}"
    );
    let (s, d, redrawn) = generate_case(&f, seed, case).unwrap();
    assert!(redrawn >= 1, "redrawn {redrawn}");
    assert_ne!(s, drawn, "another geometry");
    for i in 0..f.classes.len() {
        let r = class_refusal(&f, i, seed, case, &s, &d).unwrap();
        assert!(r.is_none(), "class {i} accepts the redrawn geometry: {r:?}");
    }
    // deterministic: the same draw again
    let (again, _, redrawn_again) = generate_case(&f, seed, case).unwrap();
    assert_eq!(again, s);
    assert_eq!(redrawn_again, redrawn);
    // a case no class refuses is the campaign's own, with nothing redrawn
    let (plain, _, _) = uav_erg_harness::campaign::generate(seed, 16).unwrap();
    let (s16, _, r16) = generate_case(&f, seed, 16).unwrap();
    assert_eq!((s16, r16), (plain, 0));
    // and the case flies instead of aborting the campaign, its redraws reported
    let c = &f.classes[class];
    let r = run_case(&f, c, class, seed, case, PlantKind::Quadrotor).unwrap();
    assert_eq!(r.redrawn, redrawn);
    let back: CaseResult = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
    assert_eq!(back, r);
    // the report counts the redraws once per case (here one case, as case 0)
    let one = CaseResult { case: 0, ..r };
    let rep = merge_classes(&f, &[class], 1, seed, PlantKind::Quadrotor, vec![one], 0.0).unwrap();
    assert_eq!(rep.redrawn_geometries, u64::from(redrawn));
}
