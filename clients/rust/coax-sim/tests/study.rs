//! The study harness: the pairing (every policy meets the same human with the same
//! noise), determinism (same seed, same bytes) and the oracle's ceiling.

use std::sync::OnceLock;

use coax::server::EmbeddedServer;
use coax_client::Client;
use coax_sim::command::RobotCommand;
use coax_sim::controller::{from_fn, HoldSpeed, RobotController};
use coax_sim::scenario::HUMAN_ID;
use coax_sim::study::policy::Policy;
use coax_sim::study::population::Kind;
use coax_sim::study::report;
use coax_sim::study::session::Model;
use coax_sim::study::{run_all, Scenario, StudyConfig, StudyPlan};

fn server() -> &'static EmbeddedServer {
    static SERVER: OnceLock<EmbeddedServer> = OnceLock::new();
    SERVER.get_or_init(|| EmbeddedServer::start().expect("the embedded server starts"))
}

fn config(scenario: Scenario, humans: usize, policies: &[Policy]) -> StudyConfig {
    StudyConfig {
        scenario,
        humans,
        seed: 11,
        noise: 0.1,
        policies: policies.to_vec(),
        decisions: vec![scenario.paper_rule()],
        models: scenario.default_models(),
        population: Kind::Drawn,
        estimate: Vec::new(),
        session_sets: Vec::new(),
        jobs: 2,
    }
}

#[test]
fn every_policy_meets_the_same_human_with_the_same_noise() {
    let plan = StudyPlan::new(config(Scenario::Velocity, 3, &Policy::ALL)).unwrap();
    for human in &plan.population {
        let (e0, w0) = plan.prepare(human).unwrap();
        for _ in Policy::ALL {
            let (e, w) = plan.prepare(human).unwrap();
            assert_eq!(e, e0);
            assert_eq!(w.vehicles(), w0.vehicles());
            assert_eq!(w.human_noise(), human.noise.as_slice());
        }
        assert_eq!(e0.world.human.idm.v0, human.v0);
        assert_eq!(e0.world.human.idm.time_gap, human.time_gap);
        assert_eq!(e0.truth(), human.v0);
    }
    // The noise reaches the human whatever the robot does: for two different robots,
    // step k's human acceleration is its IDM's from the state before plus ε_k.
    let human = &plan.population[1];
    let robots: Vec<Box<dyn RobotController>> = vec![
        Box::new(HoldSpeed::new(20.0)),
        Box::new(from_fn(|t, _| RobotCommand {
            accel: if (t / 4.0) as i64 % 2 == 0 { 1.5 } else { -1.5 },
            change_lane: None,
        })),
    ];
    for mut robot in robots {
        let (_, mut world) = plan.prepare(human).unwrap();
        for k in 0..300 {
            let h = world.human().unwrap().clone();
            let lead = world.leader_of(HUMAN_ID).map(|l| l.lead());
            let idm = h.idm.acceleration(h.v, lead);
            let command = robot.act(world.t(), &world);
            world.step(&command).unwrap();
            let applied = world.human().unwrap().a;
            let expected = (idm + human.noise[k]).max(-h.idm.b_max);
            assert!(
                (applied - expected).abs() < 1e-12,
                "step {k}: {applied} vs {expected}"
            );
        }
    }
}

#[test]
fn the_same_seed_writes_the_same_study_byte_for_byte_and_the_oracle_is_right() {
    let server = server();
    let client = Client::new(server.url());
    let policies = [
        Policy::Active,
        Policy::Passive,
        Policy::Excite,
        Policy::Oracle,
    ];
    let mut texts = Vec::new();
    for attempt in 0..2 {
        let plan = StudyPlan::new(config(Scenario::Velocity, 2, &policies)).unwrap();
        let runs = run_all(&client, server.runtime().handle(), &plan, false).unwrap();
        let study = report::study(std::slice::from_ref(&plan), runs);
        let dir =
            std::env::temp_dir().join(format!("coax-sim-study-{}-{attempt}", std::process::id()));
        report::write(&dir, &study, "coax-sim study (test)").unwrap();
        for file in [
            "study.json",
            "study.md",
            "error_over_time.svg",
            "accuracy_by_bin.svg",
        ] {
            assert!(dir.join(file).is_file(), "{file} was not written");
        }
        texts.push((
            std::fs::read(dir.join("study.json")).unwrap(),
            std::fs::read(dir.join("study.md")).unwrap(),
        ));
        let _ = std::fs::remove_dir_all(&dir);
        // Pairing in the runs themselves: every policy saw the same truth per human.
        for h in 0..2 {
            let truths: Vec<f64> = study
                .runs
                .iter()
                .filter(|r| r.human == h)
                .map(|r| r.truth)
                .collect();
            assert_eq!(truths.len(), policies.len());
            assert!(truths.iter().all(|&t| t == truths[0]));
        }
        for r in &study.runs {
            assert!(!r.collision && r.errors.is_empty(), "{:?}", r);
            if r.policy == Policy::Oracle {
                assert!(r.decision.as_ref().unwrap().correct, "oracle wrong: {r:?}");
                assert_eq!(r.regret, Some(0.0));
            }
            if r.policy != Policy::Active {
                assert!(
                    r.in_band,
                    "{} left the band: {:?}",
                    r.policy.name(),
                    r.robot_speed_gathering
                );
            }
        }
        let json: serde_json::Value = serde_json::from_slice(&texts[attempt].0).unwrap();
        for key in [
            "scenario", "seeds", "humans", "policies", "times", "runs", "summary", "paired",
        ] {
            assert!(json.get(key).is_some(), "study.json lacks {key}");
        }
        let run = &json["runs"][0];
        for key in [
            "human",
            "policy",
            "truth",
            "collision",
            "robot_speed",
            "decision",
            "at",
            "outcome",
        ] {
            assert!(run.get(key).is_some(), "a run lacks {key}");
        }
        assert!(run["at"]["10"]["abs_error"]["desired_velocity"].is_number());
        assert!(json["paired"]["active-vs-passive"]["decision_correct"]["n"].is_number());
    }
    assert!(
        texts[0].0 == texts[1].0,
        "study.json differs between two runs of one seed"
    );
    assert!(
        texts[0].1 == texts[1].1,
        "study.md differs between two runs of one seed"
    );
}

#[test]
fn the_oracle_decides_right_in_both_scenarios() {
    let server = server();
    let client = Client::new(server.url());
    for (scenario, humans) in [(Scenario::Velocity, 6), (Scenario::Headway, 3)] {
        let plan = StudyPlan::new(StudyConfig {
            models: vec![Model::Idm],
            ..config(scenario, humans, &[Policy::Oracle])
        })
        .unwrap();
        let runs = run_all(&client, server.runtime().handle(), &plan, false).unwrap();
        assert_eq!(runs.len(), humans);
        for r in runs {
            let d = r.decision.expect("the oracle decides");
            assert!(
                d.correct,
                "{}: human {} truth {} decided {:?}",
                scenario.name(),
                r.human,
                r.truth,
                d
            );
            assert!((d.time - 30.0).abs() < 1e-9);
        }
    }
}

/// Scenario 2, seed 1, human 17 under `random`: random gathering leaves the robot at
/// 27.5 m/s when it decides, and the world's commanded-change test (gaps only) let it
/// change lanes behind a 20 m/s car and run into it. The robot now changes only when
/// it need not brake harder than `safe_braking` behind its new leader.
#[test]
fn a_robot_left_fast_by_its_gathering_does_not_change_lanes_into_a_slower_car() {
    let server = server();
    let client = Client::new(server.url());
    let plan = StudyPlan::new(StudyConfig {
        seed: 1,
        models: vec![Model::Features],
        ..config(Scenario::Headway, 18, &[Policy::Random])
    })
    .unwrap();
    let run = coax_sim::study::run_one(
        &client,
        server.runtime().handle(),
        &plan,
        &plan.population[17],
        coax_sim::study::Arm {
            policy: Policy::Random,
            rule: Scenario::Headway.paper_rule(),
        },
    )
    .unwrap();
    assert!(
        !run.collision,
        "collided: {:?}, errors {:?}",
        run.collision_detail, run.errors
    );
}

/// A `wrong-family` human drives by its delayed law, not its IDM: step k's
/// acceleration is a `DelayedDriver`'s, fed the same states, plus ε_k.
#[test]
fn a_wrong_family_human_drives_by_its_delayed_law() {
    let plan = StudyPlan::new(StudyConfig {
        population: Kind::WrongFamily,
        ..config(Scenario::Velocity, 2, &[Policy::Passive])
    })
    .unwrap();
    let human = &plan.population[1];
    let delay = human.reaction_delay_s.expect("a delayed driver");
    let (e, mut world) = plan.prepare(human).unwrap();
    let idm = e.world.human.idm;
    let mut law = human
        .delayed_driver(&idm, world.dt())
        .expect("a delayed driver");
    assert!(law.delay_steps >= 3, "τ = {delay} s");
    let mut robot = HoldSpeed::new(20.0);
    let mut differs_from_idm = false;
    for k in 0..600 {
        let h = world.human().unwrap().clone();
        let lead = world.leader_of(HUMAN_ID).map(|l| l.lead());
        let expected = (law.acceleration(h.v, lead) + human.noise[k]).max(-idm.b_max);
        differs_from_idm |=
            (h.idm.acceleration(h.v, lead) + human.noise[k] - expected).abs() > 0.05;
        let command = robot.act(world.t(), &world);
        world.step(&command).unwrap();
        let applied = world.human().unwrap().a;
        assert!(
            (applied - expected).abs() < 1e-12,
            "step {k}: {applied} vs {expected}"
        );
    }
    assert!(differs_from_idm, "the delayed law never differed from IDM");
}

/// The honesty fields of a small pooled study: a `wrong-family` population over two
/// seeds, the time gap estimated jointly with v0.
#[test]
fn a_pooled_study_reports_coverage_pit_and_width_per_seed_and_pooled() {
    let server = server();
    let client = Client::new(server.url());
    let policies = [Policy::Active, Policy::Passive];
    let plans: Vec<StudyPlan> = [3, 4]
        .into_iter()
        .map(|seed| {
            StudyPlan::new(StudyConfig {
                seed,
                models: vec![Model::Idm],
                population: Kind::WrongFamily,
                estimate: vec!["time_gap".into()],
                ..config(Scenario::Velocity, 2, &policies)
            })
            .unwrap()
        })
        .collect();
    let mut runs = Vec::new();
    for plan in &plans {
        runs.extend(run_all(&client, server.runtime().handle(), plan, false).unwrap());
    }
    let study = report::study(&plans, runs);
    let dir = std::env::temp_dir().join(format!("coax-sim-pooled-{}", std::process::id()));
    report::write(&dir, &study, "coax-sim study (test)").unwrap();
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("study.json")).unwrap()).unwrap();
    let md = std::fs::read_to_string(dir.join("study.md")).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(json["seeds"], serde_json::json!([3, 4]));
    assert_eq!(json["level"], 0.9);
    assert_eq!(json["drivers"]["kind"], "wrong-family");
    assert_eq!(
        json["drivers"]["estimated"],
        serde_json::json!(["desired_velocity", "time_gap"])
    );
    assert_eq!(
        json["drivers"]["assumed"],
        serde_json::json!({"a_max": 0.73, "b": 1.67})
    );
    assert_eq!(json["runs"].as_array().unwrap().len(), 8);
    for run in json["runs"].as_array().unwrap() {
        assert!(run["errors"].as_array().unwrap().is_empty(), "{run}");
        assert_eq!(run["collision"], false, "{run}");
        for key in ["10", "decision"] {
            let at = &run["at"][key];
            for name in ["desired_velocity", "time_gap"] {
                let [lo, hi] = [
                    at["interval"][name][0].as_f64().unwrap(),
                    at["interval"][name][1].as_f64().unwrap(),
                ];
                assert!(lo < hi, "{name} at {key}: [{lo}, {hi}]");
                assert!((at["width"][name].as_f64().unwrap() - (hi - lo)).abs() < 1e-12);
                let pit = at["pit"][name].as_f64().unwrap();
                assert!((0.0..=1.0).contains(&pit));
                let truth = if name == "time_gap" {
                    json["population"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .find(|h| h["seed"] == run["seed"] && h["index"] == run["human"])
                        .unwrap()["time_gap"]
                        .as_f64()
                        .unwrap()
                } else {
                    run["truth"].as_f64().unwrap()
                };
                assert_eq!(at["covers"][name], lo - 1e-9 <= truth && truth <= hi + 1e-9);
            }
            assert_eq!(at["covers_truth"], at["covers"]["desired_velocity"]);
        }
        // An alarm at a sampled time up to the decision is an alarm by the decision.
        let by_decision = run["fit_alarm_by_decision"].as_bool().expect("decided");
        let decided_at = run["decision"]["time"].as_f64().unwrap();
        let sampled_alarm = run["at"]
            .as_object()
            .unwrap()
            .values()
            .any(|a| a["t"].as_f64().unwrap() <= decided_at && a["fit"]["flagged"] == true);
        assert!(by_decision || !sampled_alarm, "{run}");
    }
    for policy in ["active", "passive"] {
        let m = &json["summary"][policy];
        let (covered, alarm, either) = (
            m["covers_truth_at_decision"]["mean"].as_f64().unwrap(),
            m["fit_alarm_by_decision"]["mean"].as_f64().unwrap(),
            m["covered_or_flagged_at_decision"]["mean"]
                .as_f64()
                .unwrap(),
        );
        assert!(
            either >= covered.max(alarm) && either <= covered + alarm,
            "{policy}: covered {covered}, alarm {alarm}, either {either}"
        );
    }
    let pooled = &json["summary"]["active"]["covers_truth_at_decision"];
    assert_eq!(pooled["n"], 4);
    assert!(pooled["ci95"].is_array(), "Wilson interval: {pooled}");
    assert_eq!(
        json["per_seed"]["3"]["summary"]["active"]["covers_truth_at_decision"]["n"],
        2
    );
    assert_eq!(
        json["paired"]["active-vs-passive"]["covers_truth_at_decision"]["n"],
        4
    );
    assert!(json["summary"]["passive"]["interval_width_at_decision"]["mean"].is_number());
    assert!(json["summary"]["passive"]["covers_truth_time_gap_at_decision"]["n"] == 4);
    let counts: u64 = json["pit_histogram"]["active"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_u64().unwrap())
        .sum();
    assert_eq!(counts, 4);
    for text in [
        "Honesty: the 90 % credible interval covers the truth",
        "Per seed",
        "interval covers truth at decision, or fit alarm by then",
        "population `wrong-family`",
        "T drawn from U(1, 2) s, estimated",
        "a drawn from U(0.6, 1.2) m/s², assumed 0.73 by the model",
    ] {
        assert!(md.contains(text), "study.md lacks {text:?}");
    }
}

/// The study's own cell-aware interval (`interval.rs`) is the server's
/// `estimate.intervals`, on a linear and a log grid, and every answer carries the
/// server's fit test.
#[test]
fn the_studys_credible_interval_is_the_servers() {
    let server = server();
    let client = Client::new(server.url());
    let plan = StudyPlan::new(StudyConfig {
        models: vec![Model::Features, Model::Idm],
        estimate: vec!["time_gap".into(), "rationality".into()],
        ..config(Scenario::Velocity, 2, &[Policy::Passive])
    })
    .unwrap();
    let runs = run_all(&client, server.runtime().handle(), &plan, false).unwrap();
    let mut compared = 0;
    for r in &runs {
        for (key, a) in &r.at {
            assert!(a.fit.is_some(), "human {} at {key}: no fit", r.human);
            for (name, mine) in &a.interval {
                let theirs = a.server_interval.get(name).unwrap_or_else(|| {
                    panic!("human {} at {key}: no server interval of {name}", r.human)
                });
                for (m, t) in mine.iter().zip(theirs) {
                    assert!(
                        (m - t).abs() <= 1e-9 * t.abs().max(1.0),
                        "human {} at {key}, {name}: study {mine:?}, server {theirs:?}",
                        r.human
                    );
                }
                compared += 1;
            }
        }
    }
    // 2 humans × (5 times + the decision) × 3 parameters.
    assert_eq!(compared, 2 * 6 * 3);
}
