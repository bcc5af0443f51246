//! The `uav-erg` command line (SPEC section 10): one clap-derive enum of subcommands,
//! each with its own argument struct and `run` function. Add a subcommand by adding a
//! variant to [`Command`] and an arm to [`Command::run`].

use crate::error::HarnessError;
use crate::flight::{fly_scenario, FlyOptions};
use crate::plant::PlantKind;
use crate::{figures, record, report};
use clap::{Args, Parser, Subcommand};
use std::path::{Path, PathBuf};
use uav_erg::scenario::Scenario;

#[derive(Debug, Parser)]
#[command(
    name = "uav-erg",
    version,
    about = "Cascade multirotor control with an Explicit Reference Governor: offline design and flights"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the offline design of a scenario and print it with the theory report.
    Design(DesignArgs),
    /// Fly a scenario; write trajectory.csv, summary.json, design.json/.txt and PNG figures.
    Fly(FlyArgs),
    /// Time the ERG step against the MPC reference governor's step on the same states,
    /// the plants' real-time factors and the offline design; write report.json.
    Bench(BenchArgs),
    /// Monte-Carlo safety campaign: random scenarios meeting Theorem 2, flown in
    /// parallel; writes cases.jsonl and aggregate.json.
    Campaign(CampaignArgs),
    /// Fly scenarios with the ERG, the MPC reference governor and/or the CBF-QP safety
    /// filter (ideal plant): a markdown table, compare.json, a PNG top view of the paths
    /// and a Pareto figure.
    Compare(CompareArgs),
    /// Adversarial search for a counterexample to the guarantee table: CMA-ES over the
    /// scenario's parameters, maximizing the deepest constraint violation; writes
    /// falsify.json and falsify.png. Exit 1 if a flight violates a proved or sampled
    /// constraint (printed as a scenario TOML), 0 otherwise, 2 on bad input.
    Falsify(FalsifyArgs),
    /// The paper flight through the step probe of `bench`'s footprint (run by it
    /// under valgrind; see harness/src/footprint.rs).
    #[command(hide = true)]
    FootprintProbe,
}

impl Command {
    pub fn run(self) -> Result<(), HarnessError> {
        match self {
            Command::Design(a) => design(&a),
            Command::Fly(a) => fly(&a),
            Command::Bench(a) => bench(&a),
            Command::Campaign(a) => campaign(&a),
            Command::Compare(a) => compare(&a),
            Command::Falsify(a) => falsify(&a).map(|_| ()),
            Command::FootprintProbe => {
                let (steps, _) = crate::footprint::probe(false)?;
                println!("steps {steps}");
                Ok(())
            }
        }
    }
}

impl Command {
    /// [`Command::run`] with the process's exit code on success: 1 when `falsify`
    /// found a counterexample, else 0 (errors exit 2 in `main`).
    pub fn run_code(self) -> Result<u8, HarnessError> {
        match self {
            Command::Falsify(a) => falsify(&a).map(u8::from),
            other => other.run().map(|()| 0),
        }
    }
}

#[derive(Debug, Args)]
pub struct FalsifyArgs {
    /// Scenario file (TOML), e.g. scenarios/paper.toml.
    pub scenario: PathBuf,
    /// Trials (designs; the accepted ones are flown).
    #[arg(long, value_parser = clap::value_parser!(u64).range(2..))]
    pub budget: u64,
    /// A space file: `[[param]] name = "...", lo = .., hi = ..` (knob names: see
    /// `uav_erg_harness::experiments::falsify`) [default: around the scenario].
    #[arg(long)]
    pub space: Option<PathBuf>,
    /// Search seed (same seed, same falsify.json but for wall-clock fields).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The plant to fly on (the plant flown is the plant certified). Default: the one the
    /// scenario declares, `quadrotor` when it has `[rotors]`, else `ideal`.
    #[arg(long, value_enum)]
    pub plant: Option<PlantKind>,
    /// Output directory for falsify.json and falsify.png.
    #[arg(long)]
    pub out: PathBuf,
    /// No progress bar.
    #[arg(long)]
    pub no_progress: bool,
    /// Independent searches the budget is split into (run one after the other here;
    /// `python -m uav_erg.distributed falsify` runs them on Ray, same falsify.json).
    #[arg(long, default_value_t = 1)]
    pub shards: usize,
}

/// Run the search and write its outputs; true if a counterexample was found (the
/// first is printed as a scenario TOML on stdout).
fn falsify(a: &FalsifyArgs) -> Result<bool, HarnessError> {
    use crate::experiments::falsify as f;
    let scenario = load(&a.scenario)?;
    let space = a.space.as_deref().map(f::read_space).transpose()?;
    let opts = f::FalsifyOptions {
        budget: usize::try_from(a.budget).unwrap_or(usize::MAX),
        seed: a.seed,
        plant: a.plant.unwrap_or_else(|| f::default_plant(&scenario)),
        space,
        progress: !a.no_progress,
        shards: a.shards,
    };
    let report = f::falsify(&scenario, &opts, &|_| {})?;
    f::write(&a.out, &report)?;
    eprintln!("{} -> {}", report.line(), a.out.display());
    match report.first_counterexample() {
        Some(t) => {
            print!("{}", f::counterexample_toml(t)?);
            Ok(true)
        }
        None => Ok(false),
    }
}

#[derive(Debug, Args)]
pub struct DesignArgs {
    /// Scenario file (TOML), e.g. scenarios/paper.toml.
    pub scenario: PathBuf,
    /// Print JSON instead of the readable report.
    #[arg(long)]
    pub json: bool,
    /// Write the design as data for a target instead of the report: a Rust const, a C
    /// header with a struct initializer, or the versioned little-endian blob with its
    /// CRC-32 (`uav_erg::design::data`). Needs --out.
    #[arg(long, value_enum, requires = "out")]
    pub emit: Option<Emit>,
    /// The file --emit writes.
    #[arg(long, requires = "emit")]
    pub out: Option<PathBuf>,
    /// Refuse (exit 2) a design whose guarantee table has a row not covered.
    #[arg(long)]
    pub strict: bool,
    /// The plant the design is for (the plant flown is the plant certified): `quadrotor`
    /// declares the rotors (the certificate flies the rotor model, T_max is capped at
    /// what they produce), `ideal` and `rapier` the rigid body. Default: `quadrotor` when
    /// the scenario has `[rotors]`, else `ideal`.
    #[arg(long, value_enum)]
    pub plant: Option<PlantKind>,
}

/// The carriers of `design --emit`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Emit {
    /// `pub const DESIGN: DesignData` for `include!`.
    Rust,
    /// `static const UavErgDesignData UAV_ERG_DESIGN` for the C API's `uav_erg.h`.
    C,
    /// The binary blob (`DesignData::from_bytes`, `uav_erg_governor_new_from_blob`).
    Bin,
}

#[derive(Debug, Args)]
pub struct FlyArgs {
    /// Scenario file (TOML), e.g. scenarios/paper.toml.
    pub scenario: PathBuf,
    /// The plant to fly on.
    #[arg(long, value_enum, default_value_t = PlantKind::Ideal)]
    pub plant: PlantKind,
    /// Output directory (default: `out/<scenario>-<plant>`, with `-no-erg` for --no-erg;
    /// the scenario's name with every character but `A-Za-z0-9._-` as `_` and no
    /// leading `.`, so that the directory stays under `out/`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Turn the ERG off (w = r, theta = phi) to see what it prevents.
    #[arg(long)]
    pub no_erg: bool,
    /// Do not draw the PNG figures.
    #[arg(long)]
    pub no_figures: bool,
    /// Refuse (exit 2) to fly a scenario whose guarantee table has a row not covered
    /// (without it such a flight runs with a WARNING on the summary line).
    #[arg(long)]
    pub strict: bool,
    /// Also write a Rerun recording (.rrd; README "Seeing a flight in 3-D") to FILE
    /// [default: DIR/flight.rrd]. Needs the `rerun` cargo feature.
    #[arg(long, value_name = "FILE.rrd", num_args = 0..=1)]
    #[allow(clippy::option_option)]
    pub rerun: Option<Option<PathBuf>>,
}

/// How to get a binary with the `rerun` feature (the one line `--rerun` prints
/// without it).
pub const RERUN_HOW: &str =
    "cargo run --release -p uav-erg-harness --features rerun --bin uav-erg -- ...";

/// Fail early (before flying) when a recording is asked for without the feature.
pub fn rerun_available(flag: &'static str) -> Result<(), HarnessError> {
    if cfg!(feature = "rerun") {
        Ok(())
    } else {
        Err(HarnessError::FeatureMissing {
            flag,
            feature: "rerun",
            how: RERUN_HOW,
        })
    }
}

/// The recording's path: `--rerun FILE`, or `DIR/flight.rrd` for a bare `--rerun`.
fn rerun_path(arg: Option<&Path>, out: &Path) -> PathBuf {
    arg.map_or_else(|| out.join("flight.rrd"), Path::to_path_buf)
}

/// Write `flight`'s recording to `path` (`rerun` feature).
#[cfg(feature = "rerun")]
pub fn write_rerun(
    path: &Path,
    scenario: &Scenario,
    flight: &crate::flight::Flight,
) -> Result<(), HarnessError> {
    let info = crate::output::rerun::write(path, scenario, flight, Default::default())?;
    println!(
        "rerun: {} ({} samples, {} predictions, {:.1} MB)",
        info.path.display(),
        info.samples,
        info.predictions,
        info.bytes as f64 / 1e6
    );
    Ok(())
}

/// Without the `rerun` feature: the error [`rerun_available`] gives.
#[cfg(not(feature = "rerun"))]
pub fn write_rerun(
    _path: &Path,
    _scenario: &Scenario,
    _flight: &crate::flight::Flight,
) -> Result<(), HarnessError> {
    rerun_available("--rerun")
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Report path [default: $CARGO_TARGET_DIR/bench/report.json, else target/bench/report.json].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// A short smoke run: fewer states, one run per real-time factor.
    #[arg(long)]
    pub quick: bool,
}

fn bench(a: &BenchArgs) -> Result<(), HarnessError> {
    let out = a.out.clone().unwrap_or_else(crate::bench::default_out);
    let rep = crate::bench::run(&out, crate::bench::BenchOptions { quick: a.quick })?;
    print!("{}", rep.lines());
    println!("-> {}", out.display());
    Ok(())
}

#[derive(Debug, Args)]
pub struct CampaignArgs {
    /// Number of random cases.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub cases: u64,
    /// The plant to fly on.
    #[arg(long, value_enum, default_value_t = PlantKind::Ideal)]
    pub plant: PlantKind,
    /// Campaign seed (each case derives its own).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Worker threads [default: all cores].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub threads: Option<u64>,
    /// Output directory for cases.jsonl and aggregate.json.
    #[arg(long)]
    pub out: PathBuf,
    /// No progress bar.
    #[arg(long)]
    pub no_progress: bool,
    /// A robustness file (e.g. scenarios/robustness.toml): fly every disturbance class
    /// on the same random geometries, with and without the robust margin; writes
    /// robustness.json, robustness.md and robustness.png.
    #[arg(long)]
    pub robustness: Option<PathBuf>,
    /// With `--robustness`: fly only the class of this name (repeatable). Each class keeps
    /// its index in the file, so its rows equal those of the whole file's campaign.
    #[arg(long, requires = "robustness")]
    pub class: Vec<String>,
    /// The dynamic safety margins: the paper's Lyapunov ones or the trajectory ones
    /// (with `scenarios/paper_trajectory.toml`'s tuning), or `fast`: the trajectory ones
    /// with the verified jump (`erg.step_rule = "verified_jump"`).
    #[arg(long, value_enum, default_value_t = DsmArg::Lyapunov)]
    pub dsm: DsmArg,
    /// Fly every case with this governor (one of `compare --governors`' names:
    /// erg-lyapunov, erg-trajectory, erg-fast, mpc, cbf) through `compare`'s timed
    /// flight, ideal plant only; aggregate.json gets its cost per step. The ERG kinds
    /// draw their cases as `--dsm`, the MPC and the CBF the Lyapunov ERG's cases.
    #[arg(long, conflicts_with_all = ["robustness", "rerun_worst", "dsm"])]
    pub governor: Option<String>,
    /// After the campaign, fly again with recording on the K cases of smallest
    /// clearance and every violating case, and write DIR/rerun/case-N.rrd. Needs the
    /// `rerun` cargo feature.
    #[arg(long, value_name = "K", conflicts_with = "robustness")]
    pub rerun_worst: Option<usize>,
}

/// `--dsm`: the kind of dynamic safety margin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DsmArg {
    Lyapunov,
    Trajectory,
    /// The trajectory margins with the verified jump (`uav_erg::erg::fast`).
    Fast,
}

impl From<DsmArg> for uav_erg::params::Dsm {
    fn from(a: DsmArg) -> Self {
        match a {
            DsmArg::Lyapunov => uav_erg::params::Dsm::Lyapunov,
            DsmArg::Trajectory | DsmArg::Fast => uav_erg::params::Dsm::Trajectory,
        }
    }
}

fn campaign(a: &CampaignArgs) -> Result<(), HarnessError> {
    if a.rerun_worst.is_some() {
        rerun_available("--rerun-worst")?;
    }
    if let Some(file) = &a.robustness {
        let f = crate::robustness::RobustnessFile::from_file(file)?;
        let threads = a.threads.map_or(0, |t| t as usize);
        let r = if a.class.is_empty() {
            crate::robustness::run(&f, a.cases, a.seed, a.plant, threads, !a.no_progress)?
        } else {
            let only = crate::robustness::class_indices(&f, &a.class)?;
            crate::robustness::run_classes(
                &f,
                &only,
                a.cases,
                a.seed,
                a.plant,
                threads,
                !a.no_progress,
            )?
        };
        crate::robustness::write(&a.out, &r)?;
        print!("{}", crate::robustness::table(&r));
        println!("-> {}", a.out.join("robustness.json").display());
        return Ok(());
    }
    let opts = crate::campaign::CampaignOptions {
        cases: a.cases,
        plant: a.plant,
        seed: a.seed,
        threads: a.threads.map_or(0, |t| t as usize),
        out: a.out.clone(),
        progress: !a.no_progress,
    };
    if let Some(name) = &a.governor {
        let kind = crate::mpc::compare::GovernorKind::from_name(name)?;
        let cfg = crate::mpc::compare::CompareConfig::default();
        let (lines, agg) = crate::campaign::run_governor(&opts, kind, &cfg)?;
        crate::campaign::write(&a.out, &lines, &agg)?;
        println!("{}", serde_json::to_string_pretty(&agg)?);
        println!("-> {}", a.out.display());
        return Ok(());
    }
    let tuning = crate::campaign::tuning_for(match a.dsm {
        DsmArg::Lyapunov => crate::mpc::compare::GovernorKind::ErgLyapunov,
        DsmArg::Trajectory => crate::mpc::compare::GovernorKind::ErgTrajectory,
        DsmArg::Fast => crate::mpc::compare::GovernorKind::ErgFast,
    });
    let (lines, agg) = crate::campaign::run_range_tuned(&opts, 0, tuning.as_ref())?;
    crate::campaign::write(&a.out, &lines, &agg)?;
    println!("{}", serde_json::to_string_pretty(&agg)?);
    if let Some(k) = a.rerun_worst {
        let cases = crate::campaign::worst_cases(&lines, k);
        record_cases(a, &cases, tuning.as_ref())?;
    }
    println!("-> {}", a.out.display());
    Ok(())
}

/// `--rerun-worst`: fly `cases` again (same seed, recording on; parry geometry as
/// `fly`) and write `DIR/rerun/case-N.rrd`.
fn record_cases(
    a: &CampaignArgs,
    cases: &[u64],
    tuning: Option<&uav_erg::params::ErgTuning>,
) -> Result<(), HarnessError> {
    let dir = a.out.join("rerun");
    std::fs::create_dir_all(&dir).map_err(HarnessError::io(&dir))?;
    let opts = FlyOptions {
        plant: a.plant,
        erg: true,
        record: true,
        progress: false,
    };
    for &case in cases {
        let (scenario, _, _) = crate::campaign::generate_tuned(a.seed, case, tuning)?;
        let flight = fly_scenario(&scenario, &opts)?;
        write_rerun(&dir.join(format!("case-{case}.rrd")), &scenario, &flight)?;
    }
    Ok(())
}

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Scenario files (TOML), e.g. scenarios/paper.toml scenarios/goal_behind_wall.toml.
    #[arg(required = true)]
    pub scenarios: Vec<PathBuf>,
    /// Output directory for compare.md, compare.json, erg_vs_mpc.png and pareto.png.
    #[arg(long, default_value = "out/compare")]
    pub out: PathBuf,
    /// Governors to fly, comma separated: erg-lyapunov, erg-trajectory, erg-fast, mpc, cbf.
    #[arg(long, default_value = "erg-lyapunov,erg-trajectory,mpc")]
    pub governors: String,
    /// The CBF filter's weight of the vertical deviation from the nominal acceleration
    /// (1: the plain |a - a_nom|^2; larger keeps the altitude, see the README).
    #[arg(long, default_value_t = 1.0)]
    pub cbf_vertical_weight: f64,
    /// The plant every governor flies: `ideal` (the comparison of the README) or
    /// `quadrotor` (the ERG designs declare the rotors; the MPC and the CBF filter keep
    /// their own models).
    #[arg(long, value_enum, default_value = "ideal")]
    pub plant: PlantKind,
}

fn compare(a: &CompareArgs) -> Result<(), HarnessError> {
    use crate::mpc::compare;
    let governors = compare::Governors::parse(&a.governors)?;
    let cfg = compare::CompareConfig {
        cbf_vertical_weight: a.cbf_vertical_weight,
        ..compare::CompareConfig::default()
    };
    cfg.validate()?;
    let scenarios = a
        .scenarios
        .iter()
        .map(|p| load(p))
        .collect::<Result<Vec<_>, _>>()?;
    let mut rows = Vec::new();
    for s in &scenarios {
        rows.extend(compare::compare_on(s, &governors, &cfg, a.plant)?);
    }
    std::fs::create_dir_all(&a.out).map_err(HarnessError::io(&a.out))?;
    let table = compare::table(&rows);
    let md = a.out.join("compare.md");
    std::fs::write(&md, &table).map_err(HarnessError::io(&md))?;
    let json = a.out.join("compare.json");
    std::fs::write(&json, serde_json::to_string_pretty(&rows)? + "\n")
        .map_err(HarnessError::io(&json))?;
    let png = a.out.join("erg_vs_mpc.png");
    compare::figure(&png, &scenarios, &rows)?;
    let pareto = a.out.join("pareto.png");
    compare::pareto(&pareto, &rows)?;
    print!("{table}");
    println!(
        "-> {}, {}, {}, {}",
        md.display(),
        json.display(),
        png.display(),
        pareto.display()
    );
    Ok(())
}

fn load(path: &Path) -> Result<Scenario, HarnessError> {
    Ok(Scenario::from_file(path)?)
}

/// `--strict`: an error naming the rows that are not covered.
fn strict_check(rep: &report::DesignReport) -> Result<(), HarnessError> {
    let line = crate::coverage::not_covered_line(&rep.guarantees());
    if line.is_empty() {
        return Ok(());
    }
    Err(uav_erg::ParamError::Invalid {
        field: "--strict".into(),
        value: format!("not covered: {line}"),
        rule: "every guarantee row must be proved or sampled (see `uav-erg design`)",
    }
    .into())
}

fn design(a: &DesignArgs) -> Result<(), HarnessError> {
    let scenario = load(&a.scenario)?;
    let plant = a.plant.unwrap_or(if scenario.rotors.is_some() {
        PlantKind::Quadrotor
    } else {
        PlantKind::Ideal
    });
    let rep = report::DesignReport::for_plant(scenario, plant)?;
    if a.strict {
        strict_check(&rep)?;
    }
    if let (Some(emit), Some(out)) = (a.emit, &a.out) {
        let data = rep.design.data()?;
        let title = format!(
            "uav-erg design of scenario `{}` ({})",
            rep.scenario.name,
            a.scenario.display()
        );
        let bytes = match emit {
            Emit::Rust => data.to_rust(&title).into_bytes(),
            Emit::C => data.to_c(&title).into_bytes(),
            Emit::Bin => data.to_bytes().to_vec(),
        };
        std::fs::write(out, &bytes).map_err(HarnessError::io(out))?;
        println!(
            "-> {} ({} bytes, design format {})",
            out.display(),
            bytes.len(),
            uav_erg::design::data::FORMAT_VERSION
        );
        return Ok(());
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rep.json())?);
    } else {
        print!("{}", rep.text());
    }
    Ok(())
}

fn fly(a: &FlyArgs) -> Result<(), HarnessError> {
    if a.rerun.is_some() {
        rerun_available("--rerun")?;
    }
    let scenario = crate::plant::as_flown(&load(&a.scenario)?, a.plant).into_owned();
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| default_fly_out(&scenario.name, a));
    let opts = FlyOptions {
        plant: a.plant,
        erg: !a.no_erg,
        record: true,
        progress: true,
    };
    if a.strict {
        strict_check(&report::DesignReport::for_plant(scenario.clone(), a.plant)?)?;
    }
    let flight = fly_scenario(&scenario, &opts)?;
    std::fs::create_dir_all(&out).map_err(HarnessError::io(&out))?;
    record::write_csv(&out.join("trajectory.csv"), &flight.samples)?;
    if let Some(r) = &flight.rotors {
        record::write_rotor_csv(&out.join("rotors.csv"), &r.samples)?;
    }
    let summary = record::summary_json(&flight, &scenario)?;
    let uncovered = summary["not_covered"]
        .as_str()
        .unwrap_or_default()
        .to_string();
    record::write_summary(&out.join("summary.json"), &summary)?;
    // the design the flight used, as `uav-erg design` prints it (the flight ran, so the
    // initial condition held)
    let rep = report::DesignReport {
        scenario: scenario.clone(),
        design: flight.design.clone(),
        initial: Ok(()),
    };
    let design_json = out.join("design.json");
    std::fs::write(&design_json, serde_json::to_string_pretty(&rep.json())?)
        .map_err(HarnessError::io(&design_json))?;
    let design_txt = out.join("design.txt");
    std::fs::write(&design_txt, rep.text()).map_err(HarnessError::io(&design_txt))?;
    if !a.no_figures {
        figures::draw_all(&out, &scenario, &flight)?;
    }
    if let Some(arg) = &a.rerun {
        write_rerun(&rerun_path(arg.as_deref(), &out), &scenario, &flight)?;
    }
    println!("{} -> {}", one_line(&flight), out.display());
    if !uncovered.is_empty() {
        println!("WARNING: not covered by the margins in force: {uncovered} (`uav-erg design` says why; --strict refuses)");
    }
    Ok(())
}

/// `fly`'s output directory without `--out`: `out/<name>-<plant>[-no-erg]`, the name
/// made a safe directory name ([`safe_file_name`]), so that it stays under `out/`.
fn default_fly_out(name: &str, a: &FlyArgs) -> PathBuf {
    PathBuf::from("out").join(format!(
        "{}-{}{}",
        safe_file_name(name),
        a.plant.name(),
        if a.no_erg { "-no-erg" } else { "" }
    ))
}

/// Longest [`safe_file_name`] \[bytes\] (a file name is at most 255 on common systems).
pub const SAFE_NAME_MAX: usize = 100;

/// A user string (a scenario's `name`) as one file-name component that stays where it
/// is joined: every character but `A-Z a-z 0-9 . _ -` becomes `_` (path separators,
/// spaces, non-ASCII), a leading `.` becomes `_` (no `.`, `..` or hidden entry), the
/// empty name is `scenario`, and the result is cut at [`SAFE_NAME_MAX`] bytes. The
/// scenario keeps its own name everywhere else (summary.json, the figures).
///
/// ```
/// use uav_erg_harness::cli::safe_file_name;
/// assert_eq!(safe_file_name("paper"), "paper");
/// assert_eq!(safe_file_name("../../etc/x"), "_._.._etc_x");
/// assert_eq!(safe_file_name(".."), "_.");
/// assert_eq!(safe_file_name(""), "scenario");
/// assert_eq!(safe_file_name("vent côtier 3"), "vent_c_tier_3");
/// ```
pub fn safe_file_name(name: &str) -> String {
    let mut out: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                c
            } else {
                '_'
            }
        })
        .take(SAFE_NAME_MAX)
        .collect();
    if out.starts_with('.') {
        out.replace_range(..1, "_");
    }
    if out.is_empty() {
        out.push_str("scenario");
    }
    out
}

/// The final one-line summary of a flight.
pub fn one_line(f: &crate::flight::Flight) -> String {
    let s = &f.summary;
    let lim = &f.design.params.limits;
    let v = &s.violations;
    let dist = |x: f64| {
        if x.is_finite() {
            format!("{x:.3} m")
        } else {
            "none".into()
        }
    };
    format!(
        "{}/{}{}: {} | r* ({:.2}, {:.2}, {:.2}) | min wall {} obstacle {} | T {:.2}/{} N |tau| {:.4}/{} N m alpha {:.2}/{:.1} deg | violations T {} tau {} wall {} obs {} att {} | contact {} | {:.3} s wall clock ({:.0}x real time)",
        s.scenario,
        s.plant,
        if f.erg { "" } else { " (ERG off)" },
        match s.time_to_goal_s {
            Some(t) => format!("reached in {t:.3} s"),
            None => "NOT reached".into(),
        },
        s.r_star[0],
        s.r_star[1],
        s.r_star[2],
        dist(s.min_wall_distance_m),
        dist(s.min_obstacle_distance_m),
        s.max_thrust_n,
        lim.t_max,
        s.max_torque_nm,
        lim.tau_max,
        s.max_attitude_error_deg,
        lim.dalpha.to_degrees(),
        v.thrust,
        v.torque,
        v.wall,
        v.obstacle,
        v.attitude,
        s.first_contact_s
            .map_or("none".into(), |t| format!("at {t:.4} s")),
        s.wall_clock_s,
        f.real_time_factor()
    )
}
