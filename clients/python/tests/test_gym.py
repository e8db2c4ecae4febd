"""coax_client.gym against the installed highway-env and a real Coax server.

Skipped without the `[gym]` extra; .ci/gym.sh installs it and sets
COAX_REQUIRE_GYM=1, which turns the skip into a failure.
"""

import math
import os

import pytest

if os.environ.get("COAX_REQUIRE_GYM", "0") == "1":
    import gymnasium
    import highway_env  # noqa: F401
else:
    gymnasium = pytest.importorskip("gymnasium")
    pytest.importorskip("highway_env")

from highway_env.vehicle.behavior import IDMVehicle  # noqa: E402

from coax_client import ParameterGrid, RobotConfig, SessionConfig, SpeedBand  # noqa: E402
from coax_client.gym import CoaxEnv, Schedule, add_follower, coax_state, highway_idm, idm_mass  # noqa: E402
from coax_client.gym import internals  # noqa: E402
from coax_client.gym.state import leader_id  # noqa: E402

GRID = ParameterGrid("desired_velocity", 15.0, 35.0, 21)


def make_env(duration=20.0, lanes=2, accel_range=None, freq=10):
    action = {"type": "ContinuousAction", "longitudinal": True, "lateral": False}
    if accel_range is not None:
        action["acceleration_range"] = accel_range
    return gymnasium.make("highway-v0", config={
        "lanes_count": lanes, "vehicles_count": 0, "duration": duration, "action": action,
        "simulation_frequency": freq, "policy_frequency": freq})


def follower_at(speed, target, gap=30.0, ego_speed=20.0, lane_changes=False):
    def watch(env):
        env.unwrapped.vehicle.speed = ego_speed
        return add_follower(env, gap=gap, speed=speed, target_speed=target, enable_lane_change=lane_changes)
    return watch


def gap(state, follower_id, leader_id):
    by_id = {v.id: v for v in state.vehicles}
    f, j = by_id[follower_id], by_id[leader_id]
    return j.x - f.x - j.length


def test_centre_gaps_are_highway_envs_idm_gap_and_bumper_gaps_are_physical():
    env = make_env()
    env.reset(seed=3)
    ego = internals.ego(env)
    human = add_follower(env, gap=17.0, speed=20.0, target_speed=25.0)
    human.LENGTH = 4.0  # unequal lengths: a front-bumper x with length 0 would be off by 0.5 m
    d = human.lane_distance_to(ego)
    centre = coax_state(ego, human, internals.vehicles(env), gaps="centre", radius=200, max_vehicles=64)
    bumper = coax_state(ego, human, internals.vehicles(env), gaps="bumper", radius=200, max_vehicles=64)
    assert gap(centre, "human", "ego") == pytest.approx(d, abs=1e-9)
    assert gap(bumper, "human", "ego") == pytest.approx(d - (ego.LENGTH + 4.0) / 2, abs=1e-9)
    env.close()


def test_the_preset_reads_highway_envs_constants_at_run_time(monkeypatch):
    monkeypatch.setattr(IDMVehicle, "COMFORT_ACC_MAX", 2.5)
    monkeypatch.setattr(IDMVehicle, "TIME_WANTED", 1.2)
    h = highway_idm().config.human
    assert (h.a_max, h.b, h.min_gap, h.time_gap, h.delta, h.b_max) == (
        2.5, -IDMVehicle.COMFORT_ACC_MIN, IDMVehicle.DISTANCE_WANTED, 1.2, IDMVehicle.DELTA, IDMVehicle.ACC_MAX)
    # The action grid covers what highway-env can apply: -ACC_MAX … COMFORT_ACC_MAX.
    assert h.actions.min == -IDMVehicle.ACC_MAX and h.actions.max >= 2.5
    # An instance's own constants (randomize_behavior draws DELTA) win.
    env = make_env()
    env.reset(seed=1)
    human = add_follower(env, gap=30.0, speed=20.0, target_speed=25.0)
    human.DELTA = 3.7
    assert highway_idm(human).config.human.delta == 3.7
    assert highway_idm().gaps == "centre"
    env.close()


@pytest.mark.parametrize("accel_range", [None, (-4.0, 6.0)])
def test_the_planned_acceleration_is_what_highway_env_applies(client, accel_range):
    env = CoaxEnv(make_env(accel_range=accel_range), client, highway_idm(parameters=[GRID]),
                  watch=follower_at(20.0, 25.0))
    for a in (-3.0, -0.625, 0.0, 2.0):
        mapped = env.unwrapped.action_type.get_action(env.env_action(a))["acceleration"]
        assert mapped == pytest.approx(a, abs=1e-6)
    with pytest.raises(ValueError, match="outside the env's range"):
        env.env_action(-7.0)
    env.close()


def test_a_policy_frequency_below_the_simulations_is_refused(client):
    env = gymnasium.make("highway-v0", config={
        "vehicles_count": 0, "action": {"type": "ContinuousAction", "lateral": False},
        "simulation_frequency": 15, "policy_frequency": 5})
    with pytest.raises(ValueError, match="policy_frequency"):
        CoaxEnv(env, client, highway_idm())
    env.close()


def test_the_wrapper_identifies_an_idm_vehicle_and_reports_the_belief(client):
    band = RobotConfig(speed=SpeedBand(min=15.0, max=35.0))
    env = CoaxEnv(make_env(duration=8.0), client, highway_idm(parameters=[GRID], robot=band),
                  watch=follower_at(20.0, 27.0), schedule=Schedule(replan=10, observe_every=5))
    obs, info = env.reset(seed=2)
    assert info["coax"]["entropy"] == pytest.approx(math.log(42), rel=1e-9)  # uniform over 2 × 21
    v_before = env.human.speed
    obs, reward, terminated, truncated, info = env.step()
    # The human's acceleration is the one highway-env applied in the step.
    assert info["coax"]["human_action"] == pytest.approx((env.human.speed - v_before) * 10, abs=1e-9)
    assert info["coax"]["plan"]["actions"], "a probe plan was requested at step 0"
    speeds = []
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step()
        speeds.append(env.unwrapped.vehicle.speed)
    c = info["coax"]
    assert c["step"] >= 80 and not info["crashed"]
    assert abs(c["estimate"]["mean"]["desired_velocity"] - 27.0) <= 1.5
    assert idm_mass(info) >= 0.9 and c["map_model"] == "idm"
    assert 15.0 - 1e-6 <= min(speeds) and max(speeds) <= 35.0 + 1e-6
    assert c["warnings"] == [] and c["out_of_grid"] == 0 and c["skipped"] == 0
    view = client.get_session(c["session"])
    assert view.steps == c["step"]  # every step was sent
    env.close()
    with pytest.raises(Exception):
        client.get_session(c["session"])  # close() deleted the session


def test_lane_changes_of_the_watched_human_are_reported_or_disabled(client):
    # A slow ego in front of a fast human on two lanes: MOBIL overtakes unless disabled.
    def run(lane_changes):
        env = CoaxEnv(make_env(duration=10.0), client, highway_idm(parameters=[GRID]),
                      watch=follower_at(28.0, 30.0, gap=20.0, ego_speed=15.0, lane_changes=True),
                      lane_changes=lane_changes, schedule=Schedule(request={"safety_weight": 0.0}))
        env.reset(seed=0)
        done, info = False, {}
        while not done:
            _, _, terminated, truncated, info = env.step(env.env_action(0.0))  # the ego holds 15 m/s
            done = terminated or truncated
        env.close()
        return info["coax"]

    changed, kept = run(True), run(False)
    assert changed["human"]["lane_changes"] >= 1 and changed["skipped"] >= 1
    assert kept["human"]["lane_changes"] == 0 and kept["skipped"] == 0


def test_a_plain_session_config_is_sent_with_bumper_gaps_and_the_envs_dt(client):
    env = CoaxEnv(make_env(freq=5), client, SessionConfig(parameters=[GRID]), watch=follower_at(20.0, 25.0))
    assert env.gaps == "bumper" and env.session_config["dt"] == 0.2
    _, info = env.reset(seed=1)
    assert client.get_session(info["coax"]["session"]).config.dt == 0.2
    env.close()


def test_the_vehicle_the_human_follows_is_sent_however_far_ahead(client):
    from highway_env.vehicle.kinematics import Vehicle

    env = make_env()
    env.reset(seed=3)
    ego = internals.ego(env)
    human = add_follower(env, gap=10.0, speed=20.0, target_speed=25.0)
    lane = human.lane
    ego.position = lane.position(internals.centre(ego), lane.width_at(0) * (1 if human.lane_index[2] == 0 else -1))
    ego.on_state_update()  # the ego moves to the other lane
    far = Vehicle(env.unwrapped.road, lane.position(internals.centre(ego) + 250.0, 0.0), heading=0.0, speed=20.0)
    env.unwrapped.road.vehicles.append(far)
    assert internals.lane_id(ego) != internals.lane_id(human) and internals.leader(env, human) is far
    state = coax_state(ego, human, internals.vehicles(env), gaps="centre", radius=200, max_vehicles=64,
                       keep=[internals.leader(env, human)])
    assert leader_id(state, "human") == f"bg{internals.vehicles(env).index(far)}"
    env.close()


def test_a_step_whose_followed_vehicle_coax_cannot_place_in_the_humans_lane_is_not_sent(client):
    from highway_env.vehicle.kinematics import Vehicle

    def watch(env):
        human = follower_at(20.0, 25.0, gap=60.0)(env)
        ego = internals.ego(env)
        # Between them, 2.6 m to the left of lane 0's centre: its closest lane is 1, but
        # highway-env's IDM counts it on lane 0 too (1 m margin) and the human follows it.
        x = internals.centre(ego) - 30.0
        env.unwrapped.road.vehicles.append(Vehicle(env.unwrapped.road, [x, 2.6], heading=0.0, speed=20.0))
        return human

    env = CoaxEnv(make_env(duration=1.0), client, highway_idm(parameters=[GRID]), watch=watch)
    env.reset(seed=1)
    straddler = internals.vehicles(env)[-1]
    assert internals.lane_id(straddler) == 1 and internals.leader(env, env.human) is straddler
    _, _, _, _, info = env.step(env.env_action(0.0))
    assert info["coax"]["skipped"] == 1
    env.close()


def test_human_actions_outside_coax_default_grid_are_warned_with_their_step(client):
    # Coax's default action grid stops at 2 m/s² (its last cell at 2.125); an IDMVehicle
    # far behind the ego, at 20 m/s towards 30, accelerates at up to 2.4.
    env = CoaxEnv(make_env(duration=3.0), client, SessionConfig(parameters=[GRID]),
                  watch=follower_at(20.0, 30.0, gap=150.0, ego_speed=30.0), schedule=Schedule(observe_every=5))
    env.reset(seed=1)
    done, warned, above = False, {}, []
    while not done:
        _, _, terminated, truncated, info = env.step(env.env_action(0.0))
        c = info["coax"]
        if c["human_action"] > 2.125:
            above.append(c["step"] - 1)
        # `warnings` is the last batch's, reported at every step until the next one.
        warned.update({w["step"]: w for w in c["warnings"]})
        done = terminated or truncated
    env.close()
    assert above, "the human left the grid"
    assert sorted(warned) == above
    assert all(w["field"].endswith(".human_action") for w in warned.values())
    assert c["out_of_grid"] == len(above) and c["fit"]["out_of_grid"] == len(above)
