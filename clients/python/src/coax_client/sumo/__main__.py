"""``python -m coax_client.sumo scenario1 --server URL`` (or ``--embedded``).

Runs the paper's scenario 1 in SUMO with Coax driving the robot, writes
``<out>/scenario1.csv`` (one row per step), ``<out>/scenario1.json`` (summary and
belief snapshots) and ``<out>/scenario1.png``, and exits non-zero on a collision, a
server error, or (with ``--require-plan``) a server without ``/plan``.

With ``--humans N`` it runs a paired population study instead (``population.py``):
N drawn SUMO humans, each under the active and the passive policy, summarised with
95 % intervals in ``<out>/population.json`` and ``<out>/population.md``.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import sys
from pathlib import Path
from typing import List, Optional, Tuple

from ..client import API_KEY_ENV, Client
from ..errors import ApiError, CoaxError
from ..rationality import parse_rationality_grid
from .names import parse_names
from .nuisance import parse_estimate
from .network import CAR_FOLLOW_MODELS, UNSUPPORTED, IdmType, Layout
from .scenario1 import Scenario1, Scenario1Config, ScenarioFailed


MODEL_FAMILIES = ("features", "idm")


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows a flag's default only when there is one to show: no "(default: None)"
    or "(default: False)" after options without a default or on/off switches."""

    def _get_help_string(self, action: argparse.Action) -> str:
        help = action.help or ""
        if action.default is None or action.default is False or action.default is argparse.SUPPRESS:
            return help
        return super()._get_help_string(action) or ""


def parse_models(text: str) -> List[str]:
    """``--models features,idm``: distinct family names, comma-separated."""
    return parse_names(text, MODEL_FAMILIES, "model", "features,idm")


def parse_car_follow_model(text: str) -> str:
    """``--car-follow-model NAME``: one of SUMO's models, any letter case, as SUMO spells it."""
    by_lower = {m.lower(): m for m in CAR_FOLLOW_MODELS}
    name = by_lower.get(text.strip().lower())
    if name is None:
        raise argparse.ArgumentTypeError(
            f"unknown SUMO car-following model {text!r}: choose from "
            f"{', '.join(m for m in CAR_FOLLOW_MODELS if m not in UNSUPPORTED)}")
    if name in UNSUPPORTED:
        raise argparse.ArgumentTypeError(f"{name} is not supported: {UNSUPPORTED[name]}")
    return name


def parse_speed_band(text: str) -> Tuple[float, Optional[float]]:
    """``--robot-speed MIN:MAX`` (m/s), or ``MIN:`` for no upper bound."""
    lo, sep, hi = text.partition(":")
    try:
        if not sep or not lo.strip():
            raise ValueError
        v_min = float(lo)
        v_max = float(hi) if hi.strip() else None
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected MIN:MAX in m/s (e.g. 15:25, or 15: for no maximum); got {text!r}") from None
    if not math.isfinite(v_min) or (v_max is not None and not math.isfinite(v_max)):
        raise argparse.ArgumentTypeError(f"the band's edges must be finite numbers; got {text!r}")
    if v_min < 0:
        raise argparse.ArgumentTypeError(f"MIN must be ≥ 0 m/s; got {text!r}")
    if v_max is not None and v_max < v_min:
        raise argparse.ArgumentTypeError(f"MAX must be ≥ MIN; got {text!r}")
    return v_min, v_max


def positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number ≥ 1; got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number ≥ 1; got {text!r}")
    return n


def _parser() -> argparse.ArgumentParser:
    d = Scenario1Config()  # every flag's default is the config's: stated once, there
    p = argparse.ArgumentParser(prog="python -m coax_client.sumo", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="scenario", required=True)
    s = sub.add_parser("scenario1", help="probe desired velocity, then block a fast human",
                       description="The paper's scenario 1 in SUMO, with Coax driving the robot.",
                       formatter_class=_HelpFormatter)
    where = s.add_mutually_exclusive_group(required=True)
    where.add_argument("--server", help="Coax base URL, e.g. http://127.0.0.1:8080")
    where.add_argument("--embedded", action="store_true", help="start the coax binary on a free loopback port")
    s.add_argument("--api-key", help="API key for a server started with --api-keys, sent as "
                   "'Authorization: Bearer KEY' (default: $COAX_API_KEY)")
    s.add_argument("--coax-bin", help="coax binary for --embedded (default: $COAX_BIN, target/{release,debug}/coax)")
    s.add_argument("--out", default="results/sumo", help="output directory")
    s.add_argument("--duration", type=float, default=d.duration, help="simulated time, s")
    s.add_argument("--approach", choices=["active", "passive"], default=d.approach,
                   help="active: alternate passive and probing phases; passive: never probe (the paper's baseline)")
    s.add_argument("--require-plan", action="store_true", help="fail when the server has no /plan instead of holding speed")
    s.add_argument("--traci", action="store_true", help="run SUMO as a TraCI server process instead of in-process libsumo")
    s.add_argument("--seed", type=int, default=d.layout.seed,
                   help="SUMO seed and background gap jitter; with --humans also the population's draws")
    pop = s.add_argument_group("population study (instead of one run)")
    pop.add_argument("--humans", type=positive_int, metavar="N",
                     help="run N SUMO humans with drawn v0, tau, accel, decel (which replace --true-desired-speed, "
                          "--human-tau, --human-accel, --human-decel), each under both policies, active and "
                          "passive (replacing --approach); writes population.json and population.md")
    pop.add_argument("--jobs", type=positive_int, default=1,
                     help="with --humans: runs at once, each in its own worker process (libsumo is one "
                          "simulation per process)")
    g = s.add_argument_group("the SUMO human (the truth)")
    g.add_argument("--car-follow-model", type=parse_car_follow_model, default=d.human.car_follow_model, metavar="NAME",
                   help="the human's SUMO car-following model (vType carFollowModel): "
                        + ", ".join(m for m in CAR_FOLLOW_MODELS if m not in UNSUPPORTED) + " (not Rail); accel, decel, tau, minGap, maxSpeed and sigma "
                        "go to every model, delta only to IDM, IDMM and EIDM")
    g.add_argument("--true-desired-speed", type=float, default=d.human.max_speed, help="the human's desired speed (vType maxSpeed), m/s")
    g.add_argument("--human-accel", type=float, default=d.human.accel, help="IDM a_max (vType accel), m/s²")
    g.add_argument("--human-decel", type=float, default=d.human.decel, help="IDM b (vType decel), m/s²")
    g.add_argument("--human-tau", type=float, default=d.human.tau, help="IDM time gap T (vType tau), s")
    g.add_argument("--human-min-gap", type=float, default=d.human.min_gap, help="IDM s0 (vType minGap), m")
    g.add_argument("--human-delta", type=float, default=d.human.delta, help="IDM acceleration exponent δ")
    g.add_argument("--human-sigma", type=float, default=d.human.sigma, help="SUMO driver imperfection (vType sigma)")
    g.add_argument("--human-lc-speed-gain", type=float, default=d.human.lc_speed_gain, help="LC2013 lcSpeedGain")
    g.add_argument("--human-lc-assertive", type=float, default=d.human.lc_assertive, help="LC2013 lcAssertive")
    g.add_argument("--human-lc-keep-right", type=float, default=d.human.lc_keep_right, help="LC2013 lcKeepRight")
    g.add_argument("--human-v", type=float, default=d.layout.human_v, help="initial speed, m/s")
    b = s.add_argument_group("background traffic (left lane)")
    b.add_argument("--background-count", type=int, default=d.layout.background_count, help="number of background cars")
    b.add_argument("--background-speed", type=float, default=d.layout.background_v, help="initial speed, m/s")
    b.add_argument("--background-desired-speed", type=float, default=d.background.max_speed, help="IDM v0, m/s")
    b.add_argument("--background-sigma", type=float, default=d.background.sigma, help="SUMO driver imperfection (vType sigma)")
    b.add_argument("--wide-gap", type=float, default=d.layout.wide_gap, help="the one wide gap in the background, m")
    r = s.add_argument_group("the robot")
    r.add_argument("--headway", type=float, default=d.layout.headway, help="robot ahead of the human, bumper to bumper, m")
    r.add_argument("--cruise-speed", type=float, default=d.cruise_speed,
                   help="initial speed and the speed held while passive, m/s")
    r.add_argument("--cutoff", type=float, default=d.cutoff, help="influence when MAP desired velocity ≥ this, m/s")
    r.add_argument("--block-speed", type=float, default=d.block_speed, help="influence target robot speed, m/s")
    r.add_argument("--decide-min-s", type=float, default=d.decide_min_s, help="earliest influence decision, s")
    r.add_argument("--passive-s", type=float, default=d.passive_s, help="length of each passive phase, s")
    r.add_argument("--probe-s", type=float, default=d.probe_s, help="length of each probing phase, s")
    r.add_argument("--horizon", type=int, default=d.horizon, help="plan stages K")
    r.add_argument("--hold", type=int, default=d.hold, help="steps each stage's action is held for")
    r.add_argument("--safety-weight", type=float, default=d.safety_weight, help="plan safety weight λ")
    r.add_argument("--robot-speed", type=parse_speed_band, metavar="MIN:MAX",
                   help="the session's robot.speed band, m/s, which every plan keeps (MIN: for no maximum; "
                        "the hold-speed targets are clipped into it too); "
                        "default: the server's (min 0, no maximum)")
    m = s.add_argument_group("the session (Coax's model)")
    m.add_argument("--rationality", type=float, default=d.rationality, help="Boltzmann rationality β")
    m.add_argument("--rationality-grid", type=parse_rationality_grid, metavar="MIN:MAX:COUNT",
                   help="estimate β jointly with the desired speed, on a log-spaced grid (e.g. 0.1:10:5); "
                        "default: β fixed at --rationality")
    m.add_argument("--estimate", type=parse_estimate, default=[], metavar="NAME[,NAME]",
                   help="nuisance parameters to estimate jointly with the desired speed instead of assuming "
                        "the family's values: time_gap, a_max, b (idm; features has time_gap only), each on "
                        "5 values over the population's range; default: none")
    family = m.add_mutually_exclusive_group()
    family.add_argument("--human-model", choices=MODEL_FAMILIES, default=d.human_model,
                        help="the one human-model family the session holds")
    family.add_argument("--models", type=parse_models, metavar="NAME[,NAME]",
                        help="several families, e.g. features,idm: the session's human.model list, whose "
                             "posterior is reported per step; default: --human-model alone")
    m.add_argument("--mixing", type=float, default=d.mixing, help="belief mixing ε")
    m.add_argument("--evidence", choices=["tempered", "independent"],
                   help="the session's belief.evidence (docs/model.md §4.6); default: the server's")
    m.add_argument("--grid-min", type=float, default=d.grid_min, help="desired-velocity grid minimum, m/s (idm: > 0)")
    m.add_argument("--grid-max", type=float, default=d.grid_max, help="desired-velocity grid maximum, m/s")
    m.add_argument("--grid-count", type=int, default=d.grid_count, help="desired-velocity grid points")
    s.add_argument("-v", "--verbose", action="store_true", help="debug logging, including every HTTP request")
    s.set_defaults(subparser=s)  # for errors found after parsing
    return p


def config_from_args(a: argparse.Namespace) -> Scenario1Config:
    return Scenario1Config(
        duration=a.duration,
        approach=a.approach,
        human=IdmType(accel=a.human_accel, decel=a.human_decel, tau=a.human_tau, min_gap=a.human_min_gap,
                      delta=a.human_delta, max_speed=a.true_desired_speed, sigma=a.human_sigma,
                      lc_speed_gain=a.human_lc_speed_gain, lc_keep_right=a.human_lc_keep_right,
                      lc_assertive=a.human_lc_assertive, car_follow_model=a.car_follow_model),
        background=IdmType(max_speed=a.background_desired_speed, sigma=a.background_sigma),
        layout=Layout(human_v=a.human_v, headway=a.headway, robot_v=a.cruise_speed,
                      background_count=a.background_count, background_v=a.background_speed,
                      wide_gap=a.wide_gap, seed=a.seed),
        cruise_speed=a.cruise_speed,
        passive_s=a.passive_s,
        probe_s=a.probe_s,
        horizon=a.horizon,
        hold=a.hold,
        safety_weight=a.safety_weight,
        cutoff=a.cutoff,
        block_speed=a.block_speed,
        decide_min_s=a.decide_min_s,
        rationality=a.rationality,
        rationality_grid=a.rationality_grid,
        estimate=a.estimate,
        human_model=a.human_model,
        models=a.models,
        mixing=a.mixing,
        evidence=a.evidence,
        robot_speed=a.robot_speed,
        grid_min=a.grid_min,
        grid_max=a.grid_max,
        grid_count=a.grid_count,
        require_plan=a.require_plan,
        use_traci=a.traci,
    )


def access_problem(url: str, api_key: Optional[str]) -> Optional[str]:
    """Why the server at ``url`` will not let this key in (``None``: it will), asked
    before any SUMO run starts: a session that cannot exist is 404 once the key is
    accepted, 401 when it is missing or wrong."""
    with Client(url, api_key=api_key, retries=0) as client:
        try:
            client.get_session("00000000-0000-0000-0000-000000000000")
        except ApiError as e:
            if e.status == 401:
                given = api_key or os.environ.get(API_KEY_ENV)
                if given:
                    return f"{url} refused the API key given (--api-key or ${API_KEY_ENV}): 401"
                return f"{url} wants an API key (401): pass --api-key KEY or set ${API_KEY_ENV}"
            if e.status != 404:
                return str(e)
        except CoaxError as e:
            return str(e)
    return None


def run_scenario1(url: str, config: Scenario1Config, out: Path, api_key: Optional[str] = None) -> int:
    """Run, write the outputs, and return the exit code (0 = success)."""
    log = logging.getLogger("coax_client.sumo")
    with Client(url, api_key=api_key) as client:
        run = Scenario1(client, config)
        failure: Optional[str] = None
        try:
            summary = run.run()
        except (CoaxError, ScenarioFailed) as e:
            failure = f"{type(e).__name__}: {e}"
            summary = run.summary()
        summary["failure"] = failure
        if run.records:
            run.write_csv(out / "scenario1.csv")
            from .plot import plot_run

            plot_run(run.records, summary, out / "scenario1.png")
        run.write_summary(out / "scenario1.json", summary)
    brief = {k: summary[k] for k in (
        "approach", "steps", "truth_desired_velocity", "final_map", "final_mean", "final_entropy",
        "models", "final_models", "final_map_model",
        "final_honesty", "fit_flagged_ever", "fit_flagged_first_t",
        "decision_t", "human_lane_changes", "human_speed_before_influence", "human_speed_last_10s",
        "robot_speed_band", "robot_speed_min", "robot_speed_max",
        "collisions", "plan_available", "plan_calls", "plan_fallback_steps", "plan_infeasible",
        "plan_latency_ms_mean", "wall_s", "failure")}
    print(json.dumps(brief, indent=2, default=str))
    print(f"wrote {out / 'scenario1.csv'}, {out / 'scenario1.json'}, {out / 'scenario1.png'}")
    if summary["plan_available"] is False:
        log.warning("!! this run used the hold-speed FALLBACK: the server had no /plan")
    if failure:
        log.error("run failed: %s", failure)
        return 1
    if summary["collisions"]:
        log.error("run failed: %d collision(s)", len(summary["collisions"]))
        return 1
    return 0


def _command_words(argv: List[str]) -> List[str]:
    """The command line as the outputs record it: the server URL, the coax binary and
    the output directory replaced by placeholders, so that the same study gives the
    same bytes wherever it ran."""
    placeholders = {"--server": "URL", "--coax-bin": "COAX", "--out": "OUT", "--api-key": "KEY"}
    words: List[str] = []
    skip = False
    for word in argv:
        if skip:
            skip = False
            continue
        flag, eq, _ = word.partition("=")
        if flag in placeholders:
            words.append(f"{flag} {placeholders[flag]}")
            skip = not eq
            continue
        words.append(word)
    return words


def run_population(url: str, config: Scenario1Config, a: argparse.Namespace, out: Path, command: str) -> int:
    """``--humans N``: the paired study; the exit code is 1 if any run failed or collided."""
    from .population import study

    log = logging.getLogger("coax_client.sumo")
    doc = study(config, seed=a.seed, humans=a.humans, url=url, jobs=a.jobs, out=out, command=command,
                api_key=a.api_key)
    print((out / "population.md").read_text())
    print(f"wrote {out / 'population.json'}, {out / 'population.md'} ({doc['timing']['wall_s']:.0f} s)")
    failed = [r for r in doc["runs"] if r["failure"]]
    collided = [r for r in doc["runs"] if r["collisions"]]
    if any(r["plan_available"] is False for r in doc["runs"]):
        log.warning("!! some runs used the hold-speed FALLBACK: the server had no /plan")
    for r in failed:
        log.error("human %d %s failed: %s", r["human"], r["policy"], r["failure"])
    for r in collided:
        log.error("human %d %s: %d collision(s)", r["human"], r["policy"], len(r["collisions"]))
    return 1 if failed or collided else 0


def main(argv: Optional[List[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    a = _parser().parse_args(argv)
    families = a.models or [a.human_model]
    if "idm" in families and a.grid_min <= 0:
        a.subparser.error(
            f"--grid-min must be > 0 with the idm model (got {a.grid_min:g}); e.g. --grid-min 1.24 --grid-count 29")
    logging.basicConfig(level=logging.DEBUG if a.verbose else logging.INFO,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    if not a.verbose:
        logging.getLogger("httpx").setLevel(logging.WARNING)
    config = config_from_args(a)
    out = Path(a.out)
    if a.humans is not None:
        command = "python -m coax_client.sumo " + " ".join(_command_words(argv))

        def run(url: str) -> int:
            return run_population(url, config, a, out, command)
    else:
        def run(url: str) -> int:
            return run_scenario1(url, config, out, a.api_key)

    def go(url: str) -> int:
        problem = access_problem(url, a.api_key)
        if problem:
            print(f"python -m coax_client.sumo: error: {problem}", file=sys.stderr)
            return 1
        return run(url)

    if a.embedded:
        from ..server import BinaryNotFound, CoaxServer

        try:
            server = CoaxServer(a.coax_bin)
        except BinaryNotFound as e:
            # One line that says what to do, not a traceback.
            print(f"python -m coax_client.sumo: error: --embedded: {e}; or use --server URL", file=sys.stderr)
            return 2
        with server:
            assert server.url is not None
            return go(server.url)
    return go(a.server)


if __name__ == "__main__":
    sys.exit(main())
