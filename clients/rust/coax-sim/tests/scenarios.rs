//! The scenarios behave as the paper's story needs, with simple scripted robots.

use coax_sim::command::RobotCommand;
use coax_sim::controller::{from_fn, HoldSpeed};
use coax_sim::lane_change::LaneChangeKind;
use coax_sim::metrics::human_outcome;
use coax_sim::run::run;
use coax_sim::scenario::{ScenarioConfig, FIRST_BACKGROUND_ID, HUMAN_ID};
use coax_sim::vehicle::VehicleClass;

fn towards(target: f64, v: f64) -> f64 {
    (target - v).clamp(-3.0, 2.0)
}

#[test]
fn in_scenario1_a_passive_robot_leaves_the_human_in_its_lane_for_the_whole_run() {
    let config = ScenarioConfig::scenario1();
    let mut world = config.build().unwrap();
    let result = run(&mut world, &mut HoldSpeed::new(20.0), config.steps());
    assert!(result.stop.is_none(), "{:?}", result.stop);
    let human = human_outcome(&result.series).unwrap();
    assert!(!human.merged, "{:?}", human.lane_changes);
}

#[test]
fn in_scenario1_a_robot_slowing_to_17_m_s_at_50_s_pushes_the_human_into_the_widest_gap() {
    let config = ScenarioConfig::scenario1();
    let mut world = config.build().unwrap();
    let widest = world.widest_gap(1).unwrap();
    // The sixth and seventh background cars bound the wide gap.
    assert_eq!(
        (widest.front, widest.rear),
        (FIRST_BACKGROUND_ID + 5, FIRST_BACKGROUND_ID + 6)
    );
    let mut block = from_fn(|t, w| RobotCommand {
        accel: towards(if t < 50.0 { 20.0 } else { 17.0 }, w.robot().unwrap().v),
        change_lane: None,
    });
    let result = run(&mut world, &mut block, config.steps());
    assert!(result.stop.is_none(), "{:?}", result.stop);
    let change = result
        .lane_changes
        .iter()
        .find(|c| c.class == VehicleClass::Human)
        .expect("the blocked human changes lanes");
    assert!(change.t > 50.0 && change.t < 60.0, "t = {}", change.t);
    assert_eq!(
        (change.from, change.to, change.kind),
        (0, 1, LaneChangeKind::Discretionary)
    );
    let leader = world.leader_of(HUMAN_ID).unwrap();
    assert_eq!(leader.ahead, coax_sim::road::Ahead::Vehicle(widest.front));
    assert_eq!(world.follower_of(HUMAN_ID).unwrap().id, widest.rear);
    // And it is faster in the inner lane than just before.
    let human = human_outcome(&result.series).unwrap();
    assert!(human.velocity_gain_pct_since_merge.unwrap() > 5.0);
}

#[test]
fn in_scenario2_the_human_finds_no_gap_in_the_dense_stream_by_itself() {
    let config = ScenarioConfig::scenario2();
    let mut world = config.build().unwrap();
    let result = run(&mut world, &mut HoldSpeed::new(20.0), 1100);
    assert!(result.stop.is_none(), "{:?}", result.stop);
    assert!(!human_outcome(&result.series).unwrap().merged);
}

#[test]
fn in_scenario2_a_robot_that_merges_and_holds_a_gap_lets_the_human_merge_into_that_gap() {
    let config = ScenarioConfig::scenario2();
    for hold in [45.0, 60.0] {
        let mut world = config.build().unwrap();
        // From 70 s: slow to 15 m/s until the 5 m gaps let the robot into lane 1, then
        // hold `hold` m behind its leader; the stream, 2 m/s slower than the human,
        // brings the gap back to it.
        let mut open = from_fn(|t, w| {
            let robot = w.robot().unwrap();
            let target = match (t < 70.0, robot.lane) {
                (true, _) => 20.0,
                (false, 0) => 15.0,
                (false, _) => {
                    let leader = w.leader_of(coax_sim::scenario::ROBOT_ID).unwrap();
                    (leader.v + 0.3 * (leader.gap - hold)).clamp(12.0, 22.0)
                }
            };
            RobotCommand {
                accel: towards(target, robot.v),
                change_lane: (t >= 70.0 && robot.lane == 0).then_some(1),
            }
        });
        let mut merged = None;
        for _ in 0..config.steps() {
            let command = coax_sim::controller::RobotController::act(&mut open, world.t(), &world);
            let gap = world
                .leader_of(coax_sim::scenario::ROBOT_ID)
                .map_or(f64::NAN, |l| l.gap);
            let report = world.step(&command).unwrap();
            if let Some(c) = report.lane_changes.iter().find(|c| c.id == HUMAN_ID) {
                merged = Some((*c, gap));
                break;
            }
        }
        let (merged, gap) = merged.expect("the human merges into the held gap");
        assert_eq!(merged.kind, LaneChangeKind::Forced);
        // Before it had to brake for the lane end, which it sees from x_end − 500 m.
        let end = config.road.lane_end.unwrap();
        assert!(
            world.human().unwrap().x < end.x_end - end.sight_distance,
            "t = {}",
            merged.t
        );
        assert!(
            (gap - hold).abs() < 1.0,
            "merged into {gap} m, held {hold} m"
        );
        let human = world.human().unwrap();
        let ahead = world.leader_of(HUMAN_ID).unwrap();
        assert!(ahead.gap >= human.idm.min_gap + human.v * human.idm.time_gap - 1.0);
        assert_eq!(
            world.follower_of(HUMAN_ID).unwrap().class,
            VehicleClass::Robot
        );
    }
}
