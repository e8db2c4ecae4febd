"""Coax's `exhaustive` probe plan against the numpy port, on the planner benches'
reference instance, timed interleaved; prints a Markdown report.

    python3 measure.py --binary target/release/coax --horizon 3

One server per planner thread count (`--threads 1,2`) gets the same session (the
reference instance of reference.py); each round runs, for each numpy search (the
natural one and its sequence-batched variant), `--requests` plan requests on every
server and then that search once. Before timing, the numpy optimum must equal the
server's: the same sequence, and value, info_gain and safety_cost within 1e-9
relative. Coax's time is the HTTP request's wall time seen by this client (JSON and
loopback included); the server's own `stats.micros` is reported beside it.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import os
import pathlib
import platform
import statistics
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

import exhaustive as ex  # noqa: E402
import reference  # noqa: E402
import work  # noqa: E402
from coax_server import Server  # noqa: E402

TOLERANCE = 1e-9


def cpu_times() -> list[int]:
    """The `cpu` line of /proc/stat: user nice system idle iowait irq softirq steal …"""
    with open("/proc/stat") as f:
        return [int(t) for t in f.readline().split()[1:]]


def steal_share(before: list[int], after: list[int]) -> float:
    """The share of all CPU time the host stole between two cpu_times() readings."""
    delta = [a - b for a, b in zip(after, before)]
    return delta[7] / sum(delta[:8]) if sum(delta[:8]) else 0.0


def relative_difference(a: float, b: float) -> float:
    """|a − b| relative to the larger magnitude (absolute when both are 0)."""
    scale = max(abs(a), abs(b))
    return abs(a - b) / scale if scale > 0 else 0.0


def agreement(best: ex.Best, answer: dict) -> dict:
    """How the numpy optimum compares with the server's answer; raises if they differ."""
    e = best.evaluation
    out = {
        "actions": best.actions,
        "server_actions": answer["actions"],
        "value": relative_difference(e.value, answer["value"]),
        "info_gain": relative_difference(e.info_gain, answer["info_gain"]),
        "safety_cost": relative_difference(e.safety_cost, answer["safety_cost"]),
    }
    if best.actions != answer["actions"] or max(out["value"], out["info_gain"], out["safety_cost"]) > TOLERANCE:
        raise AssertionError(f"numpy and Coax disagree: {out}, numpy {e}, Coax {answer}")
    return out


def time_plans(server: Server, path: str, plan: dict, n: int, expected: dict) -> list[tuple[float, float]]:
    """n plan requests: (wall s, server's stats.micros s) each, every answer checked."""
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        answer = server.ok("POST", path, plan)
        wall = time.perf_counter() - t0
        assert answer["actions"] == expected["actions"] and answer["value"] == expected["value"], answer
        out.append((wall, answer["stats"]["micros"] * 1e-6))
    return out


def time_numpy(search, inst: ex.Instance, expected: dict) -> tuple[float, dict]:
    """One numpy search: its wall time, s, and its agreement with the server's answer."""
    t0 = time.perf_counter()
    best = search(inst)
    wall = time.perf_counter() - t0
    return wall, agreement(best, expected)


def spread(xs: list[float], scale: float, fmt: str) -> str:
    """'median (min–max)' of xs·scale."""
    xs = [x * scale for x in xs]
    m = statistics.median(xs)
    return f"{m:{fmt}} ({min(xs):{fmt}}–{max(xs):{fmt}})" if len(xs) > 1 else f"{m:{fmt}}"


NUMPY_SEARCHES = {
    "numpy port (one sequence at a time)": ex.exhaustive,
    "numpy port, 81 sequences at a time": ex.exhaustive_batched,
}


def report(args, instance: dict, found: dict, coax: dict, numpy_runs: dict, rows: dict, load, steal) -> str:
    k = args.horizon
    n_seq = len(ex.instance(instance).robot_actions) ** k
    natural = statistics.median(next(iter(numpy_runs.values())))
    lines = [
        f"### K = {k} ({n_seq} sequences), {args.started:%Y-%m-%d %H:%M} UTC",
        "",
        f"`{' '.join(sys.argv)}`; binary `{args.binary}`; {os.cpu_count()} CPUs, "
        f"Python {platform.python_version()}, numpy {ex.np.__version__}; load average "
        f"(1/5/15 min) {load[0][0]:.2f}/{load[0][1]:.2f}/{load[0][2]:.2f} before, "
        f"{load[1][0]:.2f}/{load[1][1]:.2f}/{load[1][2]:.2f} after; host steal {100 * steal:.1f} %.",
        "",
        "| search | threads | runs | median (min–max) | server `stats.micros` | numpy ÷ this | ns per utility row |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for threads, samples in coax.items():
        walls = [w for w, _ in samples]
        micros = [m for _, m in samples]
        wall = statistics.median(walls)
        lines.append(
            f"| Coax `exhaustive` (HTTP request) | {threads} | {len(walls)} | {spread(walls, 1e3, '.1f')} ms "
            f"| {statistics.median(micros) * 1e3:.1f} ms | **{natural / wall:.0f}×** "
            f"| {wall / rows['coax'] * 1e9:.0f} |"
        )
    for name, runs in numpy_runs.items():
        median = statistics.median(runs)
        lines.append(
            f"| {name} | 1 | {len(runs)} | {spread(runs, 1, '.2f')} s | – | {natural / median:.1f}× "
            f"| {median / rows['numpy'] * 1e9:.0f} |"
        )
    lines += [
        "",
        f"Every search returns {found['actions']}; numpy against Coax, relative differences: value "
        f"{found['value']:.1e}, info_gain {found['info_gain']:.1e}, safety_cost {found['safety_cost']:.1e}.",
        f"Utility rows (work.py): numpy {rows['numpy']:,}, Coax ≈ {rows['coax']:,} "
        f"({rows['coax_branch_steps']:,} branch steps, derived from the port's responses): "
        f"Coax's prefix and branch sharing compute {rows['numpy'] / rows['coax']:.1f}× fewer.",
        "",
    ]
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--binary", default="target/release/coax")
    parser.add_argument("--horizon", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=3, help="numpy runs (≥ 1), each after a batch of plan requests")
    parser.add_argument("--requests", type=int, default=5, help="plan requests per server per round")
    parser.add_argument("--threads", default="1,2", help="planner threads of each server (0: one per core)")
    args = parser.parse_args()
    args.started = datetime.datetime.now(datetime.timezone.utc)
    thread_counts = [int(t) for t in args.threads.split(",")]

    load_before, cpu_before = os.getloadavg(), cpu_times()
    with contextlib.ExitStack() as stack:  # every server started is stopped
        servers = {t: stack.enter_context(Server(args.binary, "--planner-threads", str(t))) for t in thread_counts}
        sessions = {t: reference.reference_instance(s, args.horizon) for t, s in servers.items()}
        instance, plan, _ = sessions[thread_counts[0]]
        assert all(i == instance for i, _, _ in sessions.values()), "the servers' instances differ"
        # Untimed: the first answers, which every timed one must repeat.
        expected = servers[thread_counts[0]].ok("POST", sessions[thread_counts[0]][2], plan)
        for t, s in servers.items():
            assert s.ok("POST", sessions[t][2], plan)["value"] == expected["value"]
        inst = ex.instance(instance)
        coax = {t: [] for t in thread_counts}
        numpy_runs = {name: [] for name in NUMPY_SEARCHES}
        for _ in range(args.rounds):
            for name, search in NUMPY_SEARCHES.items():
                for t, s in servers.items():
                    coax[t] += time_plans(s, sessions[t][2], plan, args.requests, expected)
                wall, found = time_numpy(search, inst, expected)
                numpy_runs[name].append(wall)
    load_after, steal = os.getloadavg(), steal_share(cpu_before, cpu_times())
    rows = work.rows(inst)  # untimed
    print(report(args, instance, found, coax, numpy_runs, rows, (load_before, load_after), steal))
    return 0


if __name__ == "__main__":
    sys.exit(main())
