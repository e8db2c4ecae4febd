"""Scenario 1's road and traffic as SUMO input files, written into a directory.

The road is one straight edge ``road`` with two lanes: SUMO lane 0 is the right
(outer) lane of the robot and the human, lane 1 the left (inner, faster) lane of the
background traffic. Lane indices are sent to Coax unchanged; positions are SUMO lane
positions of the front bumper, which is also Coax's ``x``.

The network is built with ``netconvert`` from the ``eclipse-sumo`` package at run
time.
"""

from __future__ import annotations

import os
import random
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import List, Tuple


def sumo_binary(name: str) -> str:
    """Path of a SUMO tool (``sumo``, ``netconvert``…) from the ``eclipse-sumo`` wheel,
    else from ``$SUMO_HOME/bin``."""
    try:
        import sumo  # the eclipse-sumo wheel

        home = sumo.SUMO_HOME
    except ImportError:  # pragma: no cover - a system SUMO
        home = os.environ.get("SUMO_HOME", "")
    path = Path(home) / "bin" / name
    if not path.exists():
        raise FileNotFoundError(f"SUMO tool {name} not found under {home!r}: pip install eclipse-sumo")
    return str(path)


#: SUMO's car-following models (``carFollowModel``), as SUMO spells them.
CAR_FOLLOW_MODELS = (
    "IDM", "IDMM", "EIDM", "Krauss", "KraussOrig1", "KraussPS", "KraussX", "SmartSK", "Daniel1",
    "PWagner2009", "BKerner", "Wiedemann", "W99", "ACC", "CACC", "Rail", "CC",
)

#: The models that read IDM's acceleration exponent ``delta``.
IDM_FAMILY = ("IDM", "IDMM", "EIDM")

#: Models this driver cannot run, and why (SUMO refuses them with its settings here).
UNSUPPORTED = {
    "Rail": "SUMO's Rail model needs the Euler update; the driver steps ballistically "
            "(--step-method.ballistic, docs/model.md §2.3)",
}

#: Lanes of the road (SUMO's CC model needs the count as ``lanesCount``).
ROAD_LANES = 2


@dataclass
class IdmType:
    """A SUMO vType: the scenario's drivers, IDM unless ``car_follow_model`` names
    another of SUMO's models. ``accel``, ``decel``, ``emergencyDecel``, ``tau``,
    ``minGap``, ``maxSpeed`` and ``sigma`` go to every model; ``delta`` only to the
    IDM family (:data:`IDM_FAMILY`), the one place a vType is written."""

    accel: float = 0.73
    decel: float = 1.67
    tau: float = 1.5
    min_gap: float = 2.0
    delta: float = 4.0
    max_speed: float = 25.0
    sigma: float = 0.0
    length: float = 5.0
    emergency_decel: float = 9.0
    lc_speed_gain: float = 1.0
    lc_keep_right: float = 1.0
    lc_assertive: float = 1.0
    car_follow_model: str = "IDM"

    def __post_init__(self) -> None:
        if self.car_follow_model not in CAR_FOLLOW_MODELS:
            raise ValueError(f"unknown SUMO car-following model {self.car_follow_model!r}: "
                             f"choose from {', '.join(CAR_FOLLOW_MODELS)}")
        if self.car_follow_model in UNSUPPORTED:
            raise ValueError(UNSUPPORTED[self.car_follow_model])

    def xml(self, type_id: str, color: str) -> str:
        model = self.car_follow_model
        extra = f'delta="{self.delta}" ' if model in IDM_FAMILY else ""
        if model == "CC":
            extra += f'lanesCount="{ROAD_LANES}" '
        return (
            f'  <vType id="{type_id}" vClass="passenger" carFollowModel="{model}" '
            f'accel="{self.accel}" decel="{self.decel}" emergencyDecel="{self.emergency_decel}" '
            f'tau="{self.tau}" minGap="{self.min_gap}" {extra}maxSpeed="{self.max_speed}" '
            f'speedFactor="1" speedDev="0" sigma="{self.sigma}" length="{self.length}" '
            f'laneChangeModel="LC2013" lcSpeedGain="{self.lc_speed_gain}" '
            f'lcKeepRight="{self.lc_keep_right}" lcAssertive="{self.lc_assertive}" color="{color}"/>\n'
        )


@dataclass
class Layout:
    """Where everyone starts (scenario 1 as the Rust coax-sim lays it out,
    ``clients/rust/coax-sim/src/scenario.rs``).

    The human starts at ``human_x`` in lane 0 at ``human_v``; the robot ``headway`` m
    ahead of it (bumper to bumper) at ``robot_v``. ``background_count`` vehicles in
    lane 1 at ``background_v``, the front one ``background_front`` m ahead of the
    human, spaced by the IDM equilibrium gap at that speed jittered by
    ``±gap_jitter`` (relative, seeded), except gap number ``wide_gap_index``
    (counted from the front) which is ``wide_gap`` m.
    """

    human_x: float = 1000.0
    human_v: float = 20.0
    headway: float = 100.0
    robot_v: float = 20.0
    background_count: int = 12
    background_front: float = 130.0
    background_v: float = 24.0
    gap_jitter: float = 0.25
    wide_gap_index: int = 5
    wide_gap: float = 180.0
    seed: int = 1

    def background_positions(self, bg: IdmType) -> List[float]:
        """Front-bumper positions of the background vehicles, front first."""
        v, v0 = self.background_v, bg.max_speed
        ratio = min(v / v0, 0.99) ** bg.delta
        equilibrium = (bg.min_gap + v * bg.tau) / (1.0 - ratio) ** 0.5
        rng = random.Random(self.seed)
        xs = [self.human_x + self.background_front]
        for i in range(1, self.background_count):
            gap = self.wide_gap if i == self.wide_gap_index else equilibrium * (
                1.0 + self.gap_jitter * rng.uniform(-1.0, 1.0)
            )
            xs.append(xs[-1] - bg.length - gap)
        return xs


ROBOT_ID = "robot"
HUMAN_ID = "human"


def write_scenario(
    directory: Path,
    layout: Layout,
    human: IdmType,
    background: IdmType,
    robot_length: float,
    road_length: float,
) -> Tuple[Path, Path]:
    """Write ``road.net.xml`` and ``scenario1.rou.xml``; returns their paths."""
    directory.mkdir(parents=True, exist_ok=True)
    nodes = directory / "road.nod.xml"
    edges = directory / "road.edg.xml"
    net = directory / "road.net.xml"
    nodes.write_text(
        "<nodes>\n"
        '  <node id="start" x="0" y="0"/>\n'
        f'  <node id="end" x="{road_length:.1f}" y="0"/>\n'
        "</nodes>\n"
    )
    # A lane speed limit far above every desired speed: each driver's desired speed is
    # its vType's maxSpeed (speedFactor 1, speedDev 0).
    edges.write_text(
        "<edges>\n"
        f'  <edge id="road" from="start" to="end" numLanes="{ROAD_LANES}" speed="60"/>\n'
        "</edges>\n"
    )
    subprocess.run(
        [
            sumo_binary("netconvert"),
            "--node-files", str(nodes),
            "--edge-files", str(edges),
            "--output-file", str(net),
            "--no-turnarounds", "true",
            "--no-warnings", "true",
        ],
        check=True,
        capture_output=True,
    )
    robot_type = IdmType(accel=9.0, decel=9.0, emergency_decel=9.0, max_speed=60.0, length=robot_length)
    lines = ["<routes>\n"]
    lines.append(robot_type.xml("robot_t", "1,0,0"))
    lines.append(human.xml("human_t", "0,0,1"))
    lines.append(background.xml("background_t", "0.6,0.6,0.6"))
    lines.append('  <route id="r" edges="road"/>\n')
    vehicles = [
        (ROBOT_ID, "robot_t", 0, layout.human_x + layout.headway + robot_length, layout.robot_v),
        (HUMAN_ID, "human_t", 0, layout.human_x, layout.human_v),
    ]
    for i, x in enumerate(layout.background_positions(background)):
        vehicles.append((f"bg{i}", "background_t", 1, x, layout.background_v))
    # Everyone starts exactly where the layout puts them: insertion checks off (a
    # jittered gap below SUMO's insertion safety margin would otherwise delay a car).
    for vid, vtype, lane, x, v in vehicles:
        if x < background.length or x > road_length:
            raise ValueError(f"{vid} would start off the road at {x:.1f} m")
        lines.append(
            f'  <vehicle id="{vid}" type="{vtype}" route="r" depart="0" departLane="{lane}" '
            f'departPos="{x:.3f}" departSpeed="{v:.3f}" insertionChecks="none"/>\n'
        )
    lines.append("</routes>\n")
    routes = directory / "scenario1.rou.xml"
    routes.write_text("".join(lines))
    return net, routes
