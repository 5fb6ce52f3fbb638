"""The analysis commands on the shipped data set with ``--jobs 2``: wall time of each (not a
timed test).

Goal (issue 13): each of ``analyse dominance``, ``analyse nullspace``, ``analyse extrema``,
``evaluate --schedules`` and ``crossval --learn schedules`` in <= 60 s wall with ``--jobs 2``
on the 2-core machine. Every command runs as its own process (imports included, as a user
runs it). The baseline, run in the same session, is ``rhubm-qp evaluate DATA --methods ln
--no-figures --jobs 2``: it loads every trial through the marker pipeline as the analyses do,
so each ratio says how much the analysis adds to reading the data. The machine is shared:
compare the ratios, repeat (``--repeat``) to see the spread, and read the CPU time (of the
command and its worker processes): on an idle 2-core machine the wall time of a ``--jobs 2``
run is about half of it.

Run: python benchmarks/bench_analyses.py [DATA_DIR] [--repeat N] [--only NAME[,NAME]]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DEFAULT = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ue_adl"
GOAL_S = 60.0


def commands(data: str, out: Path) -> dict[str, list[str]]:
    schedules = str(out / "dominance" / "schedules")
    return {
        "baseline: evaluate --methods ln": [
            "evaluate", data, "--out", str(out / "ln"), "--methods", "ln", "--no-figures",
        ],
        "analyse dominance": ["analyse", "dominance", data, "--out", str(out / "dominance")],
        "evaluate --schedules (wln_cwm)": [
            "evaluate", data, "--out", str(out / "ev"), "--methods", "wln_cwm",
            "--schedules", schedules, "--no-figures",
        ],
        "crossval --learn schedules": [
            "crossval", data, "--out", str(out / "cv"), "--methods", "wln_cwm",
        ],
        "analyse nullspace": [
            "analyse", "nullspace", data, "--participant", "ADL003", "--task", "drink",
            "--frame", "300", "--out", str(out / "ns"),
        ],
        "analyse extrema": ["analyse", "extrema", data, "--out", str(out / "ex")],
    }  # fmt: skip


def cpu_of_children() -> float:
    """User + system CPU time [s] of the finished child processes (and theirs)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run(args: list[str]) -> tuple[float, float]:
    """Wall time and CPU time [s] of one command (its worker processes included)."""
    parallel = [] if args[0] == "analyse" and args[1] == "nullspace" else ["--jobs", "2"]
    quiet = [] if args[0] == "analyse" and args[1] == "nullspace" else ["--quiet"]
    cpu = cpu_of_children()
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "rhubm_qp.cli", *args, *parallel, *quiet],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    wall = time.perf_counter() - start
    if done.returncode not in (0, 1):
        sys.exit(f"{' '.join(args)} failed:\n{done.stderr}")
    return wall, cpu_of_children() - cpu


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("data_dir", nargs="?", default=str(DEFAULT))
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--only", default=None, help="comma-separated command names")
    args = parser.parse_args()
    if not Path(args.data_dir).is_dir():
        sys.exit(f"no data folder at {args.data_dir}")
    with tempfile.TemporaryDirectory() as tmp:
        table = commands(args.data_dir, Path(tmp))
        wanted = list(table) if args.only is None else args.only.split(",")
        wanted = [w for w in table if w in wanted or w.startswith(tuple(wanted))]
        if "evaluate --schedules (wln_cwm)" in wanted and "analyse dominance" not in wanted:
            wanted.insert(0, "analyse dominance")  # it writes the schedules
        if table and "baseline: evaluate --methods ln" not in wanted:
            wanted.insert(0, "baseline: evaluate --methods ln")
        print(f"load average at start: {os.getloadavg()[0]:.1f} (2 cores)")
        for _ in range(args.repeat):
            base = None
            for name in wanted:
                wall, cpu = run(table[name])
                base = base or wall
                verdict = "ok" if wall <= GOAL_S else "OVER 60 s"
                print(
                    f"{name:34s} {wall:6.1f} s wall ({wall / base:4.2f}x baseline), "
                    f"{cpu:6.1f} s CPU  {verdict}"
                )
        print(f"load average at end: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
