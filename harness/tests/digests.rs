//! Digests of what users get (issue 19, point 3): every scenario's `trajectory.csv` and
//! `summary.json` on all three plants, and the campaign's `cases.jsonl` (seed 1, both
//! margin kinds), byte for byte, against `harness/tests/data/digests.txt`. A refactor
//! that moves code must leave them equal; a change that means to alter a flight re-blesses
//! them (`UAV_ERG_BLESS=1 cargo test --release -p uav-erg-harness --test digests`) and
//! says why in its commit.
//!
//! Left out of the digest, because they are measured, not computed: `wall_clock_s` and
//! `real_time_factor` of summary.json.

use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

const PLANTS: [&str; 3] = ["ideal", "rapier", "quadrotor"];
/// The campaign's size: the 1 000 cases of the issue with the Lyapunov margins, and
/// the first 200 of the same seed with the trajectory ones (their step costs ~200x).
const CAMPAIGNS: [(&str, usize); 2] = [("lyapunov", 1000), ("trajectory", 200)];
const MEASURED: [&str; 2] = ["wall_clock_s", "real_time_factor"];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn golden_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/digests.txt")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("uav-erg-digests-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Run the CLI; its stderr when it refuses (a plant that cannot fly a scenario's
/// sections: that refusal is an output too).
fn run(args: &[&str], out: &Path) -> Result<(), String> {
    let o = Command::new(env!("CARGO_BIN_EXE_uav-erg"))
        .current_dir(root())
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    match o.status.code() {
        Some(0) => Ok(()),
        Some(2) => Err(String::from_utf8_lossy(&o.stderr).into_owned()),
        c => panic!(
            "uav-erg {args:?}: exit {c:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        ),
    }
}

/// summary.json without the measured fields, re-serialized with sorted keys.
fn summary_digest(path: &Path) -> String {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let obj = v.as_object_mut().unwrap();
    for k in MEASURED {
        obj.remove(k);
    }
    let sorted: BTreeMap<_, _> = obj.iter().collect();
    hex(serde_json::to_string(&sorted).unwrap().as_bytes())
}

fn scenarios() -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(root().join("scenarios"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .filter(|s| s != "robustness")
        .collect();
    v.sort();
    v
}

/// Every digest, keyed "kind name plant file".
fn measure() -> BTreeMap<String, String> {
    let dir = tmp("out");
    let mut jobs: Vec<(String, String)> = Vec::new();
    for s in scenarios() {
        for p in PLANTS {
            jobs.push((s.clone(), p.to_string()));
        }
    }
    let results = std::sync::Mutex::new(BTreeMap::new());
    let next = std::sync::atomic::AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..2 {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some((s, p)) = jobs.get(i) else { break };
                let out = dir.join(format!("{s}-{p}"));
                let toml = format!("scenarios/{s}.toml");
                let flown = run(&["fly", &toml, "--plant", p, "--no-figures"], &out);
                let mut r = results.lock().unwrap();
                match flown {
                    Ok(()) => {
                        let traj = hex(&std::fs::read(out.join("trajectory.csv")).unwrap());
                        let summary = summary_digest(&out.join("summary.json"));
                        r.insert(format!("fly {s} {p} trajectory.csv"), traj);
                        r.insert(format!("fly {s} {p} summary.json"), summary);
                    }
                    Err(e) => {
                        r.insert(format!("fly {s} {p} refused"), hex(e.as_bytes()));
                    }
                }
            });
        }
    });
    let mut results = results.into_inner().unwrap();
    for (dsm, cases) in CAMPAIGNS {
        let out = dir.join(format!("campaign-{dsm}"));
        let n = cases.to_string();
        run(
            &[
                "campaign",
                "--cases",
                &n,
                "--seed",
                "1",
                "--dsm",
                dsm,
                "--no-progress",
            ],
            &out,
        )
        .unwrap();
        let cases = hex(&std::fs::read(out.join("cases.jsonl")).unwrap());
        results.insert(format!("campaign {dsm} {n} cases.jsonl"), cases);
    }
    let _ = std::fs::remove_dir_all(&dir);
    results
}

fn parse(text: &str) -> BTreeMap<String, String> {
    text.lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|l| {
            let (key, digest) = l.rsplit_once(' ').unwrap();
            (key.to_string(), digest.to_string())
        })
        .collect()
}

#[test]
fn every_flight_and_campaign_is_byte_equal_to_the_recorded_one() {
    let now = measure();
    if std::env::var_os("UAV_ERG_BLESS").is_some() {
        let mut text = String::from(
            "# sha256 of the outputs (harness/tests/digests.rs); bless with UAV_ERG_BLESS=1\n",
        );
        for (k, v) in &now {
            text += &format!("{k} {v}\n");
        }
        std::fs::write(golden_path(), text).unwrap();
        return;
    }
    let golden = parse(&std::fs::read_to_string(golden_path()).unwrap());
    let mut differ: Vec<String> = Vec::new();
    for k in golden.keys().chain(now.keys()) {
        if golden.get(k) != now.get(k) && !differ.contains(k) {
            differ.push(k.clone());
        }
    }
    assert!(
        differ.is_empty(),
        "{} of {} outputs differ from harness/tests/data/digests.txt: {differ:?}",
        differ.len(),
        golden.len().max(now.len())
    );
}
