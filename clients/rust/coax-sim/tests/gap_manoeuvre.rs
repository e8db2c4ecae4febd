//! Scenario 2's gap manoeuvre opens the gap its estimate sizes: two decisions with
//! different bounds, from one start, give the human different gaps to merge into,
//! safely. Against an embedded Coax server over HTTP.

use coax::server::EmbeddedServer;
use coax_client::Client;
use coax_sim::coax_robot::{Approach, CoaxRobot, Variant};
use coax_sim::controller::RobotController;
use coax_sim::paper::PaperConfig;
use coax_sim::road::Ahead;
use coax_sim::scenario::{HUMAN_ID, ROBOT_ID};
use coax_sim::world::World;

/// What one run showed at the human's merge and over the whole run.
#[derive(Debug)]
struct Merge {
    target: f64,
    /// The robot's gap to its leader in the step before the human merged, m.
    gap: f64,
    t: f64,
    /// The human's follower right after the merge is the robot.
    behind_robot: bool,
    /// Over every step: the least bumper-to-bumper gap and time-to-collision
    /// (gap / closing speed, closing pairs only) of the pairs with the robot or the
    /// human in them (lane ends excluded).
    min_gap: f64,
    min_ttc: f64,
}

/// The watched pairs' least gap and TTC in `world` now.
fn watched(world: &World) -> (f64, f64) {
    let (mut gap, mut ttc) = (f64::INFINITY, f64::INFINITY);
    for id in [ROBOT_ID, HUMAN_ID] {
        let me = world.vehicle(id).unwrap();
        if let Some(l) = world
            .leader_of(id)
            .filter(|l| matches!(l.ahead, Ahead::Vehicle(_)))
        {
            gap = gap.min(l.gap);
            if me.v > l.v {
                ttc = ttc.min(l.gap / (me.v - l.v));
            }
        }
        if let Some(f) = world.follower_of(id) {
            let g = me.x - me.length - f.x;
            gap = gap.min(g);
            if f.v > me.v {
                ttc = ttc.min(g / (f.v - me.v));
            }
        }
    }
    (gap, ttc)
}

/// The `headway` experiment's passive robot deciding at 30 s from `bound` (a time
/// gap, s), run until the human merges.
fn run(server: &EmbeddedServer, bound: f64) -> Merge {
    let config = PaperConfig::default();
    let e = config.experiment("headway").unwrap().clone();
    let mut world = e.world.build().unwrap();
    let variant = Variant {
        decide_at_s: Some(30.0),
        decide_from: Some(bound),
        ..Variant::default()
    };
    let mut robot = CoaxRobot::start_with(
        Client::new(server.url()),
        server.runtime().handle().clone(),
        &e.session,
        Approach::Passive,
        e.robot.clone(),
        e.world.human.idm.min_gap,
        variant,
    )
    .unwrap();
    let (mut min_gap, mut min_ttc) = (f64::INFINITY, f64::INFINITY);
    let mut merge = None;
    for _ in 0..e.world.steps() {
        let command = robot.act(world.t(), &world);
        let gap = world.leader_of(ROBOT_ID).map_or(f64::NAN, |l| l.gap);
        let report = world.step(&command).expect("no collision");
        let (g, ttc) = watched(&world);
        min_gap = min_gap.min(g);
        min_ttc = min_ttc.min(ttc);
        if let Some(c) = report.lane_changes.iter().find(|c| c.id == HUMAN_ID) {
            let behind_robot = world
                .follower_of(HUMAN_ID)
                .is_some_and(|f| f.id == ROBOT_ID);
            merge = Some((c.t, gap, behind_robot));
            break;
        }
    }
    // A few seconds on: the robot settles behind the human it let in.
    for _ in 0..50 {
        let command = robot.act(world.t(), &world);
        world.step(&command).expect("no collision");
        let (g, ttc) = watched(&world);
        min_gap = min_gap.min(g);
        min_ttc = min_ttc.min(ttc);
    }
    let target = robot.decision().unwrap().gap_target_m.unwrap();
    assert!(robot.errors.is_empty(), "{:?}", robot.errors);
    robot.finish().unwrap();
    let (t, gap, behind_robot) = merge.expect("the human merges");
    Merge {
        target,
        gap,
        t,
        behind_robot,
        min_gap,
        min_ttc,
    }
}

#[test]
fn two_bounds_from_one_start_open_two_gaps_each_its_target_and_safely() {
    let server = EmbeddedServer::start().unwrap();
    // Bounds T = 1.5 s and 2.0 s: targets 2 + 20·T + 15 = 47 m and 57 m.
    let small = run(&server, 1.5);
    let large = run(&server, 2.0);
    eprintln!("{small:?}\n{large:?}");
    for m in [&small, &large] {
        assert!(
            m.behind_robot,
            "the human merged into the robot's gap: {m:?}"
        );
        assert!(
            (m.gap - m.target).abs() <= 2.0,
            "gap at the merge {:.1} m, target {:.1} m",
            m.gap,
            m.target
        );
        // Before the human brakes for the lane end (in sight from ≈ 120 s).
        assert!(m.t < 110.0, "merged at {} s", m.t);
        // Measured: the least gap is ≈ 5 m (the robot changing in with the world's
        // 5 m minimum), the least time-to-collision ≈ 4.9 s (the robot's new
        // follower closing on it just after it changed in at its opening speed).
        assert!(m.min_gap >= 4.0, "{m:?}");
        assert!(m.min_ttc >= 3.0, "{m:?}");
    }
    assert!(
        large.gap - small.gap >= 8.0,
        "a 10 m larger target opened {:.1} m more",
        large.gap - small.gap
    );
}
