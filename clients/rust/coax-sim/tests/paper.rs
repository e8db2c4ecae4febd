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
            "velocity/belief_snapshots.svg",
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
    for (name, e) in config.experiments() {
        let band = e.session.robot.speed;
        let max = band.max.expect("every paper session has a top speed");
        for (approach, r) in &summary().experiments[name] {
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
