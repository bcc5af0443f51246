//! The verified jump (`erg-fast`, `uav_erg::erg::fast`) in `compare`: on the three
//! comparison scenarios it reaches the goal with zero violations of every kind, the
//! paper's in <= 12 s and each no later than the MPC reference governor (flown in the
//! same test), and a 200-case campaign (`campaign --dsm fast`) has no violation.

use std::path::Path;
use uav_erg::params::StepRule;
use uav_erg::scenario::Scenario;
use uav_erg_harness::campaign::{self, CampaignOptions};
use uav_erg_harness::mpc::compare::{row, CompareConfig, GovernorKind, Governors};
use uav_erg_harness::plant::PlantKind;

fn scenario(name: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenarios")
        .join(format!("{name}.toml"));
    Scenario::from_file(&path).expect("scenario file parses")
}

#[test]
fn erg_fast_reaches_the_three_goals_no_later_than_the_mpc_with_zero_violations() {
    let cfg = CompareConfig::default();
    for name in ["paper", "goal_behind_wall", "walls_and_spheres"] {
        let s = scenario(name);
        let fast = row(&s, GovernorKind::ErgFast, &cfg).expect("erg-fast flies");
        let mpc = row(&s, GovernorKind::Mpc, &cfg).expect("the MPC flies");
        let v = &fast.summary.violations;
        assert_eq!(
            (v.thrust, v.torque, v.wall, v.obstacle, v.attitude),
            (0, 0, 0, 0, 0),
            "{name}: {:#?}",
            fast.summary
        );
        let t = fast
            .summary
            .time_to_goal_s
            .expect("erg-fast reaches the goal");
        let t_mpc = mpc
            .summary
            .time_to_goal_s
            .expect("the MPC reaches the goal");
        assert!(t <= t_mpc, "{name}: erg-fast {t} s, MPC {t_mpc} s");
        if name == "paper" {
            assert!(t <= 12.0, "paper: {t} s");
        }
        // the cost of an update: far below one MPC solve
        let solve = mpc.cost.solve_us_median.expect("the MPC solves");
        assert!(
            100.0 * fast.cost.step_us_median < solve,
            "{name}: step {} us, MPC solve {solve} us",
            fast.cost.step_us_median
        );
    }
}

#[test]
fn erg_fast_is_a_governor_name() {
    assert_eq!(
        Governors::parse("erg-fast").unwrap().0,
        vec![GovernorKind::ErgFast]
    );
}

/// The campaign's first `cases` cases with the verified jump (the tuning `campaign --dsm
/// fast` flies) on `plant`: zero violations of every kind, no contact, at least
/// `min_reached` reached.
fn verified_jump_campaign(plant: PlantKind, cases: u64, min_reached: u64) {
    let opts = CampaignOptions {
        cases,
        plant,
        seed: 1,
        threads: 0,
        out: std::env::temp_dir().join(format!("uav-erg-fast-campaign-test-{}", plant.name())),
        progress: false,
    };
    let mut erg = Scenario::paper_trajectory().erg;
    erg.step_rule = StepRule::VerifiedJump;
    let (lines, agg) = campaign::run_range_tuned(&opts, 0, Some(&erg)).expect("campaign runs");
    assert_eq!(lines.len() as u64, cases);
    let v = agg.violations;
    assert_eq!(
        (v.thrust, v.torque, v.wall, v.obstacle, v.attitude),
        (0, 0, 0, 0, 0),
        "{agg:#?}"
    );
    assert!(lines.iter().all(|l| l.first_contact_s.is_none()));
    assert!(agg.reached >= min_reached, "{agg:#?}");
}

/// Sampled: 200 random cases of the campaign's generator with the verified jump on the
/// ideal plant: zero violations of every kind.
#[test]
fn two_hundred_campaign_cases_with_the_verified_jump_have_no_violation() {
    verified_jump_campaign(PlantKind::Ideal, 200, 190);
}

/// The same on the vehicle (issue 32): 100 campaign cases on the quadrotor plant, the
/// design declaring its rotors (the certificate measured on the rotor model, the
/// predictions with its drag, T_max capped): zero violations of every kind. (Before,
/// 15 of 200 such cases entered a sphere by up to 0.234 m.)
#[test]
fn a_hundred_campaign_cases_with_the_verified_jump_on_the_quadrotor_have_no_violation() {
    verified_jump_campaign(PlantKind::Quadrotor, 100, 95);
}
