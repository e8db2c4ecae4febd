"""Coax probes a highway-env IDMVehicle and prints its estimate of the target speed.

    pip install './clients/python[gym]'
    coax &                                                   # or --embedded
    python clients/python/examples/highway_probe.py --server http://127.0.0.1:8080
    python clients/python/examples/highway_probe.py --embedded --target-speed 22 26 30 --check
    python clients/python/examples/highway_probe.py --embedded --defaults   # Coax's defaults, no preset
    python clients/python/examples/highway_probe.py --embedded --rationality-grid 0.1:3:5   # β estimated too

The ego drives highway-env's 2-lane highway with Coax's probe plans; the watched human
is an IDMVehicle 30 m behind it (lane changes off), starting at 20 m/s towards the
target speed. With ``--check`` it exits 1 unless, for every target speed, the mean
estimate is within 1.5 m/s of the truth, the mass on ``idm`` is ≥ 0.9, the ego stayed
inside its speed band and nothing collided. ``--defaults`` sends Coax's default
session config (bumper-to-bumper gaps) instead of highway-env's preset, and prints
the out-of-grid warnings and the model-fit signal the server gives.
``--rationality-grid MIN:MAX:COUNT`` estimates β with the target speed on a log grid
and prints β's estimate.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from typing import Any, Dict, Iterator, Optional

import gymnasium
import highway_env  # noqa: F401  (registers highway-v0)
from highway_env.vehicle import behavior

from coax_client import HumanConfig, ParameterGrid, RobotConfig, SessionConfig, SpeedBand
from coax_client.gym import CoaxEnv, Schedule, add_follower, highway_idm, idm_mass
from coax_client.rationality import RationalityGrid, parse_rationality_grid, rationality_axis
from coax_client.server import CoaxServer

BAND = (15.0, 35.0)  # the ego's speed band, m/s
GRID = ParameterGrid("desired_velocity", 15.0, 35.0, 21)


def make_env(duration: float) -> Any:
    return gymnasium.make("highway-v0", config={
        "lanes_count": 2, "vehicles_count": 0, "duration": duration,
        "action": {"type": "ContinuousAction", "longitudinal": True, "lateral": False},
        "simulation_frequency": 10, "policy_frequency": 10,
    })


def run(url: str, target: float, duration: float, defaults: bool, seed: int, vehicle: str,
        betas: Optional[RationalityGrid] = None) -> Dict[str, Any]:
    robot = RobotConfig(speed=SpeedBand(min=BAND[0], max=BAND[1]))
    human_class = getattr(behavior, vehicle)
    parameters = [GRID] + rationality_axis(betas)  # β, when estimated, after the target speed
    if defaults:
        config: Any = SessionConfig(parameters=parameters, human=HumanConfig(model=["features", "idm"]), robot=robot)
    else:
        config = highway_idm(human_class, parameters=parameters, robot=robot)

    def watch(env: Any) -> Any:  # both at 20 m/s, the human 30 m behind the ego
        return add_follower(env, gap=30.0, speed=20.0, target_speed=target, vehicle_class=human_class)

    env = CoaxEnv(make_env(duration), url, config, watch=watch, lane_changes=False,
                  schedule=Schedule(horizon=5, hold=10, replan=10, observe_every=10))
    try:
        obs, info = env.reset(seed=seed)
        ego = env.unwrapped.vehicle
        speeds, crashed, warnings, done = [ego.speed], False, [], False
        first_alarm = None  # the first step whose answer flagged the model's fit
        while not done:
            obs, reward, terminated, truncated, info = env.step()
            speeds.append(ego.speed)
            crashed = crashed or bool(info.get("crashed")) or env.human.crashed
            warnings.extend(info["coax"]["warnings"])
            if first_alarm is None and (info["coax"].get("fit") or {}).get("flagged"):
                first_alarm = info["coax"]["step"]
            done = terminated or truncated
        c = info["coax"]
        return {"target": c["human"]["target_speed"], "mean": c["estimate"]["mean"]["desired_velocity"],
                "map": c["estimate"]["map"]["desired_velocity"], "idm": idm_mass(info), "entropy": c["entropy"],
                "interval": (c.get("intervals") or {}).get("desired_velocity"), "fit": c.get("fit"),
                "beta": (c["estimate"]["map"].get("rationality"), c["estimate"]["mean"].get("rationality")),
                "warnings": warnings, "out_of_grid": c["out_of_grid"], "crashed": crashed, "first_alarm": first_alarm,
                "ego_speed": (min(speeds), max(speeds)), "steps": c["step"], "skipped": c["skipped"]}
    finally:
        env.close()


@contextlib.contextmanager
def server(args: argparse.Namespace) -> Iterator[str]:
    if args.embedded:
        with CoaxServer() as s:
            assert s.url is not None
            yield s.url
    else:
        yield args.server


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--server", default="http://127.0.0.1:8080", help="Coax URL (default %(default)s)")
    p.add_argument("--embedded", action="store_true", help="start the coax binary found as CoaxServer does")
    p.add_argument("--target-speed", type=float, nargs="+", default=[26.0], help="m/s (default 26)")
    p.add_argument("--duration", type=float, default=20.0, help="simulated seconds per run (default 20)")
    p.add_argument("--defaults", action="store_true", help="Coax's default session config instead of the preset")
    p.add_argument("--check", action="store_true", help="exit 1 unless every run identified the target")
    p.add_argument("--expect-warnings", action="store_true",
                   help="exit 1 unless every run got out-of-grid warnings (as --defaults should)")
    p.add_argument("--vehicle", default="IDMVehicle",
                   help="the human's class in highway_env.vehicle.behavior (default %(default)s; LinearVehicle, "
                        "AggressiveVehicle and DefensiveVehicle are neither Coax family)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--rationality-grid", type=parse_rationality_grid, metavar="MIN:MAX:COUNT",
                   help="estimate β with the target speed on a log grid, e.g. 0.1:10:5 (default: β fixed)")
    args = p.parse_args()
    failed = []
    with server(args) as url:
        for target in args.target_speed:
            r = run(url, target, args.duration, args.defaults, args.seed, args.vehicle, args.rationality_grid)
            lo, hi = r["ego_speed"]
            print(f"target {r['target']:.1f} m/s: mean {r['mean']:.2f}, MAP {r['map']:.1f}, idm mass {r['idm']:.4f}, "
                  f"entropy {r['entropy']:.3f}, interval {r['interval']}, ego {lo:.1f}…{hi:.1f} m/s, "
                  f"crashed {r['crashed']}, {r['steps']} steps ({r['skipped']} not sent)")
            if r["fit"] is not None:
                print(f"  fit: {r['fit']}; first alarm: "
                      + ("none" if r["first_alarm"] is None else f"step {r['first_alarm']}"))
            if r["beta"][0] is not None:
                print(f"  rationality β: MAP {r['beta'][0]:.3g}, mean {r['beta'][1]:.3g}")
            print(f"  out-of-grid warnings: {r['out_of_grid']}")
            for w in r["warnings"][:3]:
                print(f"    step {w.get('step')}: {w.get('field')}: {w.get('message')}")
            ok = (abs(r["mean"] - r["target"]) <= 1.5 and r["idm"] >= 0.9 and not r["crashed"]
                  and BAND[0] - 1e-6 <= lo and hi <= BAND[1] + 1e-6)
            if (args.check and not ok) or (args.expect_warnings and r["out_of_grid"] == 0):
                failed.append(target)
    if failed:
        print(f"failed (--check / --expect-warnings): target speeds {failed}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
