//! The paper's case studies end to end, against an embedded Coax server over HTTP:
//! the runs complete, and the active robot shows the paper's effects.

use std::sync::OnceLock;

use coax::server::EmbeddedServer;
use coax_client::Client;
use coax_sim::paper::{PaperConfig, RunEntry};
use coax_sim::paper_run::{run_paper, Summary};

/// One run of all three experiments, shared by the tests below.
fn summary() -> &'static Summary {
    static SUMMARY: OnceLock<Summary> = OnceLock::new();
    SUMMARY.get_or_init(|| {
        let server = EmbeddedServer::start().expect("the embedded server starts");
        let client = Client::new(server.url());
        let out = std::env::temp_dir().join(format!("coax-sim-paper-{}", std::process::id()));
        let config = PaperConfig::load(None, &[]).expect("the default experiments load");
        let summary = run_paper(&client, server.runtime().handle(), &config, &[], &out)
            .expect("the experiments run");
        for file in [
            "summary.json",
            "summary.md",
            "velocity/belief_heatmap.svg",
            "velocity/belief_heatmap.png",
            "velocity/estimate.png",
            "headway_equal_start/active/trajectory.csv",
            "headway_paper_equal_start/passive/beliefs.csv",
            "headway_equal_start/belief_heatmap.svg",
        ] {
            assert!(out.join(file).is_file(), "{file} was not written");
        }
        let _ = std::fs::remove_dir_all(&out);
        summary
    })
}

fn entry(experiment: &str, approach: &str) -> &'static RunEntry {
    &summary().experiments[experiment][approach]
}

#[test]
fn no_run_collides_or_sees_a_server_error() {
    for (name, runs) in &summary().experiments {
        for (approach, r) in runs {
            assert_eq!(r.collisions, 0, "{name} {approach}");
            assert!(r.errors.is_empty(), "{name} {approach}: {:?}", r.errors);
        }
    }
}

#[test]
fn scenario_1_probing_finds_the_fast_human_and_the_block_makes_it_change_lanes() {
    let (active, passive) = (entry("velocity", "active"), entry("velocity", "passive"));
    assert!(
        (active.estimate - 25.0).abs() <= 1.5,
        "active estimate {}",
        active.estimate
    );
    assert!(
        passive.estimate <= 25.0 - 3.0,
        "passive estimate {}",
        passive.estimate
    );
    assert!(active.merged, "the blocked human did not change lanes");
    let gain = active.velocity_gain_pct.expect("a velocity gain");
    assert!(gain >= 15.0, "velocity gain {gain} %");
}

#[test]
fn scenario_2_probing_makes_the_belief_certain_sooner_and_the_manoeuvre_cheaper() {
    let (active, passive) = (entry("headway", "active"), entry("headway", "passive"));
    assert!(
        (active.estimate - 1.5).abs() <= 0.2,
        "time_gap {}",
        active.estimate
    );
    let (ha, hp) = (
        active.entropy_at_manoeuvre.unwrap(),
        passive.entropy_at_manoeuvre.unwrap(),
    );
    assert!(
        ha < hp,
        "entropy at the manoeuvre: active {ha}, passive {hp}"
    );
    let (ga, gp) = (active.gap_opened_m.unwrap(), passive.gap_opened_m.unwrap());
    assert!(ga < gp, "gap opened: active {ga} m, passive {gp} m");
    let (ca, cp) = (
        active.cumulative_control_manoeuvre.unwrap(),
        passive.cumulative_control_manoeuvre.unwrap(),
    );
    assert!(
        ca.robot < cp.robot,
        "robot control after the decision: {ca:?} vs {cp:?}"
    );
    assert!(
        ca.background < cp.background,
        "background control after the decision: {ca:?} vs {cp:?}"
    );
    assert!(active.merged && passive.merged, "the human did not merge");
}

#[test]
fn scenario_2_paper_variant_runs_and_reports_its_estimates() {
    for approach in ["active", "passive"] {
        let r = entry("headway_paper", approach);
        assert!(r.estimate.is_finite() && (0.0..=350.0).contains(&r.estimate));
        assert!(r.entropy_at_manoeuvre.is_some());
    }
}

#[test]
fn no_run_takes_the_robot_out_of_its_speed_band() {
    let config = coax_sim::paper::PaperConfig::default();
    // Every run in the summary, the equal-start ones included (with their parent's
    // band).
    let names: Vec<&String> = summary().experiments.keys().collect();
    for expected in ["headway_equal_start", "headway_paper_equal_start"] {
        assert!(
            names.iter().any(|n| *n == expected),
            "{expected} missing: {names:?}"
        );
    }
    for (name, runs) in &summary().experiments {
        let e = config.experiment(name).expect("a known experiment");
        let band = e.session.robot.speed;
        let max = band.max.expect("every paper session has a top speed");
        for (approach, r) in runs {
            let speed = r.robot_speed;
            assert!(
                speed.min >= band.min - 1e-6 && speed.max <= max + 1e-6,
                "{name} {approach}: {speed:?} outside {band:?}"
            );
        }
    }
}

#[test]
fn probing_tells_the_idm_human_from_the_features_model_sooner_than_watching() {
    let (active, passive) = (
        entry("velocity_models", "active"),
        entry("velocity_models", "passive"),
    );
    let at_decision = active.models_at_decision.as_ref().expect("a decision");
    assert!(at_decision["idm"] >= 0.9, "{at_decision:?}");
    let a = active
        .model_confident
        .as_ref()
        .expect("active tells them apart");
    assert_eq!(a.model, "idm");
    let p_time = passive
        .model_confident
        .as_ref()
        .map_or(f64::INFINITY, |p| p.t);
    assert!(a.t < p_time, "active at {} s, passive at {p_time} s", a.t);
}

#[test]
fn equal_start_runs_start_from_one_world_state_and_keep_each_approachs_target() {
    let config = PaperConfig::default();
    for parent in ["headway", "headway_paper"] {
        let name = format!("{parent}_equal_start");
        let at = config
            .experiment(parent)
            .and_then(|e| e.equal_start)
            .expect("scenario 2 has an equal-start variant")
            .decide_at_s;
        let runs = &summary().experiments[&name];
        assert_eq!(runs.len(), 2, "{name}: {:?}", runs.keys());
        let (active, passive) = (&runs["active"], &runs["passive"]);
        let (da, dp) = (
            active.decision.as_ref().expect("a decision"),
            passive.decision.as_ref().expect("a decision"),
        );
        // One common start: the same time, the same robot and human.
        assert_eq!(da.t, at, "{name} active decided at {}", da.t);
        assert_eq!(dp.t, at, "{name} passive decided at {}", dp.t);
        let (sa, sp) = (
            active.at_decision.expect("a state at the decision"),
            passive.at_decision.expect("a state at the decision"),
        );
        assert_eq!(sa, sp, "{name}: different starts");
        assert_eq!(sa.human.lane, 0, "{name}: the human has not merged yet");
        // Each run's target is the one its approach computed in its own run.
        for (approach, r) in [("active", active), ("passive", passive)] {
            let own = entry(parent, approach);
            let own_d = own.decision.as_ref().expect("the original run decided");
            let d = r.decision.as_ref().unwrap();
            assert_eq!(d.bound, own_d.bound, "{name} {approach}: bound");
            assert!(d.gap_target_m.is_some(), "{name} {approach}: no target");
            assert_eq!(
                d.gap_target_m, own_d.gap_target_m,
                "{name} {approach}: target"
            );
            assert_eq!(r.sized_at_s, Some(own_d.t), "{name} {approach}: sized at");
            assert!(r.gap_opened_m.is_some(), "{name} {approach}: no gap opened");
        }
    }
}
