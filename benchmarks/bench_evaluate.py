"""The whole main job on the shipped data set: wall time and peak memory (not a timed test).

Goal (issue 6): 8 participants x 4 tasks x 2 trials x 3 methods in <= 30 s wall with
``--jobs 2`` on the 2-core machine, peak memory <= 1 GB (right arms: ``--sides R``; both arms,
the default since the left arms were shipped, are twice the trials). Also prints the --jobs 1
time in the same process as the baseline, so the ratio is measured, not assumed.

Run: python benchmarks/bench_evaluate.py [DATA_DIR] [--jobs-only N] [--sides R]
"""

from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from pathlib import Path

from rhubm_qp.evaluate import evaluate
from rhubm_qp.report import write_report

DEFAULT = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ue_adl"


def peak_rss_mb() -> tuple[float, float]:
    """Peak resident memory [MB] of this process and of its largest finished child."""
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    return own, children


def run(folder: Path, jobs: int, sides: str | None = None) -> float:
    start = time.perf_counter()
    ev = evaluate(folder, "ln,wln_cwm,qp_cwm", jobs=jobs, sides=sides)
    with tempfile.TemporaryDirectory() as out:
        write_report(ev, out, trajectory_figures="first")
    wall = time.perf_counter() - start
    n = len(ev.outcomes) - len(ev.failed)
    print(f"--jobs {jobs}: {n} trials x 3 methods in {wall:.1f} s wall ({len(ev.failed)} failed)")
    return wall


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("data_dir", nargs="?", default=str(DEFAULT))
    parser.add_argument("--jobs-only", type=int, default=None)
    parser.add_argument("--sides", default=None, help="R, L or R,L (default: both)")
    args = parser.parse_args()
    folder = Path(args.data_dir)
    if not folder.is_dir():
        sys.exit(f"no data folder at {folder}")
    if args.jobs_only:
        run(folder, args.jobs_only, args.sides)
    else:
        one = run(folder, 1, args.sides)
        two = run(folder, 2, args.sides)
        print(f"speed-up of --jobs 2 over --jobs 1: {one / two:.2f}x (goal: <= 30 s wall)")
    own, child = peak_rss_mb()
    print(f"peak memory: main process {own:.0f} MB, largest worker {child:.0f} MB (goal <= 1 GB)")


if __name__ == "__main__":
    main()
