use std::sync::Arc;
use std::time::Instant;

use coax::limits::Limits;
use coax::model::{transition, IdmParams, Observation, Role, Session, State, Vehicle};
use coax::planner::{Information, Mode, PlanInput, PlanSpec, Planner, PlannerConfig, Solver};
use coax::wire;

fn car(role: Role, lane: i64, x: f64, v: f64) -> Vehicle {
    Vehicle {
        role,
        lane,
        x,
        v,
        length: 5.0,
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let w: Vec<f64> = args
        .get(1)
        .map(|s| s.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or(vec![1.0, 1.0, 0.0, 1.0, 1.0]);
    let joint = args.get(2).map(|s| s == "joint").unwrap_or(false);
    let threads: usize = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(2);
    let mut cfg = wire::SessionConfig {
        dt: 0.1,
        parameters: vec![wire::ParameterGrid {
            name: wire::ParameterName::DesiredVelocity,
            min: 0.0,
            max: 36.0,
            count: 30,
        }],
        human: Default::default(),
        robot: Default::default(),
        background: Default::default(),
        belief: Default::default(),
    };
    if joint {
        cfg.parameters.push(wire::ParameterGrid {
            name: wire::ParameterName::TimeGap,
            min: 0.5,
            max: 3.4,
            count: 30,
        });
    }
    cfg.human.weights = wire::FeatureWeights {
        speed: w[0],
        accel: w[1],
        headway: w[2],
        safety: w[3],
        following: w[4],
    };
    let config = cfg.validate(&Limits::default()).unwrap();
    let mut s = State::new(vec![
        car(Role::Robot, 0, 150.0, 20.0),
        car(Role::Human, 0, 100.0, 20.0),
        car(Role::Background, 1, 60.0, 22.0),
        car(Role::Background, 1, 130.0, 22.0),
        car(Role::Background, 1, 180.0, 22.0),
    ])
    .unwrap();
    let truth = IdmParams {
        v0: 25.0,
        ..IdmParams::default()
    };
    let mut session = Session::new(Arc::clone(&config));
    let uniform_state = s.clone();
    for step in 0..50u64 {
        let h = s.human_index();
        let a = coax::model::dynamics::idm_acceleration_in(&s, h, &truth);
        session
            .observe(&[Observation {
                step,
                state: s.clone(),
                robot_action: 0.0,
                human_action: a,
            }])
            .unwrap();
        s = transition(&s, 0.0, a, &config.background, 0.1);
    }
    let b = session.belief();
    println!(
        "belief after passive: map {:?} H {:.3}",
        b.map_estimate(&config.space),
        b.entropy()
    );
    let top: Vec<(usize, f64)> = {
        let mut v: Vec<_> = b.probs().iter().cloned().enumerate().collect();
        v.sort_by(|a, b| b.1.total_cmp(&a.1));
        v.truncate(6);
        v
    };
    println!(
        "top {:?} n>=1e-6: {} n>=1e-3: {}",
        top,
        b.probs().iter().filter(|&&p| p >= 1e-6).count(),
        b.probs().iter().filter(|&&p| p >= 1e-3).count()
    );
    println!("gap {:?} vh {:.2}", s.gap(s.human_index()), s.human().v);
    let planner = Planner::new(PlannerConfig::from_limits(&Limits::default(), threads)).unwrap();
    let hyps = config.hypotheses();
    let spec = PlanSpec {
        mode: Mode::Probe {
            information: Information::Jsd,
        },
        horizon: 5,
        hold: 10,
        solver: Solver::Dp,
        safety_weight: 1.0,
    };
    for (name, belief, state) in [
        ("passive", b.clone(), s.clone()),
        ("uniform", config.prior.clone(), uniform_state.clone()),
    ] {
        let input = PlanInput {
            config: &config,
            hypotheses: &hyps,
            belief: &belief,
            state: &state,
            spec: &spec,
        };
        for _ in 0..(if std::env::var("NOPLAN").is_ok() {
            0
        } else {
            2
        }) {
            let t = Instant::now();
            let plan = planner.plan(&input).unwrap();
            println!(
                "{name}: {:?} value {:.5} info {:.5} safety {:.3} nodes {} {:?} search {}us rows {} + {}",
                plan.actions,
                plan.value,
                plan.info_gain.unwrap(),
                plan.safety_cost,
                plan.nodes,
                t.elapsed(),
                plan.search_micros,
                plan.search_rows,
                plan.exact_rows
            );
        }
        for (label, a) in [
            ("brake", 0usize),
            ("mild brake", 3),
            ("hold", 4),
            ("mild accel", 6),
            ("accel", 8),
        ] {
            let e = planner.evaluate(&input, &[a; 5]);
            println!(
                "  {label}: info {:.5} safety {:.3}",
                e.info_gain.unwrap(),
                e.safety_cost
            );
        }
    }
}
#[allow(dead_code)]
fn unused() {}
