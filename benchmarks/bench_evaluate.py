"""The main job end to end, as a user runs it: wall time, CPU time and peak memory of the
``rhubm-qp`` command against the goals of issue 12 (a benchmark that prints them, not a timed
test).

Each case runs the command in a fresh process (so the CLI's import time counts), repeated
(``--repeat``); the machine is shared, so the CPU time of the whole process tree (the CLI, its
fork server and workers, ffmpeg; Linux) is printed beside the wall time, and "wall if the
cores were ours" is the CPU time over the workers (the floor the wall time reaches on an idle
machine). Cases:

- ``R raw j1`` / ``R raw j2``: the right arm (64 trials x ln,wln_cwm,qp_cwm) from the raw
  markers (``--no-cache``), ``--jobs 1`` and ``--jobs 2`` (goal: <= 15 s; j2 >= 1.7x j1);
- ``R cached j2``: the same with the measured trials in the cache (goal: <= 8 s);
- ``R measured j2``: the same on the folder ``rhubm-qp measure`` wrote (goal: <= 8 s);
- ``RL raw j2``: both arms (128 trials) from the raw markers (goal: <= 30 s).

Every case writes the default report (``--figures summary``); ``--figures none`` is printed
too with ``--also-none``.

Run: python benchmarks/bench_evaluate.py [DATA_DIR] [--repeat 2] [--cases ...] [--also-none]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

DEFAULT = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ue_adl"
METHODS = "ln,wln_cwm,qp_cwm"

#: name -> (sides, jobs, source, goal [s] or None)
CASES = {
    "R raw j1": ("R", 1, "raw", None),
    "R raw j2": ("R", 2, "raw", 15.0),
    "R cached j2": ("R", 2, "cached", 8.0),
    "R measured j2": ("R", 2, "measured", 8.0),
    "RL raw j2": ("R,L", 2, "raw", 30.0),
}

#: Runs a command as its child and prints the child tree's rusage (as JSON) when it ends. The
#: runner is a child subreaper (Linux): the workers' fork server, orphaned when the command
#: exits, is reaped here, so that its CPU time and its workers' count too.
_RUSAGE = (
    "import ctypes, json, os, resource, subprocess, sys, time\n"
    "try:\n"
    "    ctypes.CDLL(None, use_errno=True).prctl(36, 1, 0, 0, 0)  # PR_SET_CHILD_SUBREAPER\n"
    "except (AttributeError, OSError):\n"
    "    pass\n"
    "t = time.perf_counter()\n"
    "code = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL).returncode\n"
    "wall = time.perf_counter() - t\n"
    "while True:  # the orphans adopted: the fork server ends when the command has\n"
    "    try:\n"
    "        os.waitpid(-1, 0)\n"
    "    except ChildProcessError:\n"
    "        break\n"
    "u = resource.getrusage(resource.RUSAGE_CHILDREN)\n"
    "print(json.dumps({'code': code, 'wall': wall, 'cpu': u.ru_utime + u.ru_stime,"
    " 'rss_mb': u.ru_maxrss / 1024}))\n"
)


def run_cli(args: list[str], env: dict[str, str]) -> dict[str, float]:
    """One ``rhubm-qp`` run in a fresh process: exit code, wall [s], CPU [s] of the process
    tree, peak RSS [MB] of its largest process."""
    cli = [sys.executable, "-c", "from rhubm_qp.cli import main; raise SystemExit(main())"]
    done = subprocess.run(
        [sys.executable, "-c", _RUSAGE, *cli, *args],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("data_dir", nargs="?", default=str(DEFAULT))
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--cases", default=",".join(CASES), help="comma-separated case names")
    parser.add_argument("--also-none", action="store_true", help="also with --figures none")
    args = parser.parse_args()
    data = Path(args.data_dir)
    if not data.is_dir():
        sys.exit(f"no data folder at {data}")
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    with tempfile.TemporaryDirectory(prefix="bench-evaluate-") as tmp:
        root = Path(tmp)
        env = dict(os.environ, RHUBM_QP_CACHE=str(root / "cache"))
        needs = {CASES[c][2] for c in cases}
        if needs & {"cached", "measured"}:  # fill the cache and write the measured folder once
            prep = run_cli(
                ["measure", str(data), "--out", str(root / "measured"), "--jobs", "2", "--quiet"],
                env,
            )
            print(
                f"(measure, both arms, --jobs 2: {prep['wall']:.1f} s wall, "
                f"{prep['cpu']:.1f} s CPU)"
            )
        figure_levels = ["summary", "none"] if args.also_none else ["summary"]
        rows = []
        for case in cases:
            sides, jobs, source, goal = CASES[case]
            for level in figure_levels:
                runs = []
                for _ in range(args.repeat):
                    out = root / "out"
                    shutil.rmtree(out, ignore_errors=True)
                    folder = root / "measured" if source == "measured" else data
                    cli = ["evaluate", str(folder), "--out", str(out), "--methods", METHODS]
                    cli += ["--jobs", str(jobs), "--quiet", "--figures", level]
                    cli += ["--sides", sides]
                    if source == "raw":
                        cli.append("--no-cache")
                    runs.append(run_cli(cli, env))
                    if runs[-1]["code"] != 0:
                        sys.exit(f"{case}: rhubm-qp exited with {runs[-1]['code']}")
                wall = min(r["wall"] for r in runs)
                cpu = statistics.median(r["cpu"] for r in runs)
                rss = max(r["rss_mb"] for r in runs)
                rows.append((case, level, wall, [r["wall"] for r in runs], cpu, jobs, rss, goal))
    print(
        f"\n{'case':15s} {'figures':8s} {'wall [s]':>9s} {'(runs)':18s} {'CPU [s]':>8s} "
        f"{'CPU/jobs':>9s} {'RSS [MB]':>9s}  goal"
    )
    for case, level, wall, walls, cpu, jobs, rss, goal in rows:
        ours = cpu / jobs
        verdict = ""
        if goal is not None and level == "summary":
            verdict = f"<= {goal:g} s: wall {'met' if wall <= goal else 'MISSED'}, "
            verdict += f"CPU/jobs {'met' if ours <= goal else 'MISSED'}"
        runs_text = "(" + ", ".join(f"{w:.1f}" for w in walls) + ")"
        print(
            f"{case:15s} {level:8s} {wall:9.1f} {runs_text:18s} {cpu:8.1f} {ours:9.1f} "
            f"{rss:9.0f}  {verdict}"
        )
    by = {(r[0], r[1]): r for r in rows}
    for level in figure_levels:
        one, two = by.get(("R raw j1", level)), by.get(("R raw j2", level))
        if one and two:
            print(
                f"--jobs 2 over --jobs 1 ({level}): {one[2] / two[2]:.2f}x wall, CPU "
                f"{two[4] / one[4]:.2f}x of --jobs 1's (goal: >= 1.7x wall)"
            )


if __name__ == "__main__":
    main()
