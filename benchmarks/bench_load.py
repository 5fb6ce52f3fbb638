"""Loading UE ADL trials (markers -> measured angles): per-trial time, as ratios in one run.

Two comparisons, each alternating its two sides round by round so that both see the same
machine load (the machine is shared):

* in this process: the thorax shape taken from each trial (``thorax="trial"``, the default)
  against the static shape (``thorax="static"``, the former behaviour);
* with ``--against REV``: this working tree against the package as of git revision REV
  (extracted with ``git archive`` to a temporary folder), each in a fresh child process that
  runs the same timing loop.

Times: ``setup`` is a participant's arm's calibration and SCoRE (it reads all of that arm's
trials), ``load`` a trial's load after it (the median over trials is printed, and the total).

Run: python benchmarks/bench_load.py [DATA_DIR] [--participants ADL001,ADL002] [--rounds 3]
     [--against 7f5458c]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DEFAULT = REPO.parent / "shared" / "data" / "ue_adl"


def time_loads(folder: str, participants: list[str] | None, **options: str) -> dict:
    """Load every trial of both arms once; the setup and load times [s]."""
    from rhubm_qp.datasets import UEADL

    setup, load = [], []
    for side in ("R", "L"):
        ds = UEADL(folder, side=side, **options)  # type: ignore[arg-type]
        for pid in participants or ds.participants:
            t0 = time.perf_counter()
            ds.setup(pid)
            setup.append(time.perf_counter() - t0)
            for tf in ds.trial_files([pid]):
                t0 = time.perf_counter()
                ds.load(tf.participant, tf.task, tf.number)
                load.append(time.perf_counter() - t0)
    return {"setup": setup, "load": load}


def _line(label: str, t: dict) -> str:
    return (
        f"{label:>14s}: load median {np.median(t['load']) * 1e3:6.1f} ms/trial, total "
        f"{np.sum(t['load']):6.2f} s over {len(t['load'])} trials; setup median "
        f"{np.median(t['setup']) * 1e3:6.0f} ms/arm"
    )


def _merge(runs: list[dict]) -> dict:
    """Per trial (and arm) the fastest of the rounds: the least disturbed by the others."""
    return {k: list(np.min([r[k] for r in runs], axis=0)) for k in ("setup", "load")}


def thorax_options(folder: str, participants: list[str] | None, rounds: int) -> None:
    time_loads(folder, participants[:1] if participants else ["ADL001"])  # imports, caches
    runs: dict[str, list[dict]] = {"static": [], "trial": []}
    for _ in range(rounds):
        for shape in runs:
            runs[shape].append(time_loads(folder, participants, thorax=shape))
    best = {k: _merge(v) for k, v in runs.items()}
    for shape, t in best.items():
        print(_line(f"thorax={shape}", t))
    ratio = np.sum(best["trial"]["load"]) / np.sum(best["static"]["load"])
    print(f"thorax=trial / thorax=static, total load time: {ratio:.3f}")


def _child(source: Path, folder: str, participants: list[str] | None) -> dict:
    code = (
        "import json, sys; sys.path.insert(0, sys.argv[1]); "
        "sys.path.insert(0, sys.argv[2]); import bench_load as b; "
        "p = json.loads(sys.argv[4]); "
        "b.time_loads(sys.argv[3], (p or ['ADL001'])[:1]); "  # imports, as the in-process run
        "print(json.dumps(b.time_loads(sys.argv[3], p)))"
    )
    env = {**os.environ, "PYTHONPATH": str(source)}
    out = subprocess.run(
        [
            sys.executable,
            "-c",
            code,
            str(source),
            str(REPO / "benchmarks"),
            folder,
            json.dumps(participants),
        ],
        check=True,
        capture_output=True,
        text=True,
        env=env,
        cwd=tempfile.gettempdir(),
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def against(rev: str, folder: str, participants: list[str] | None, rounds: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(
            ["git", "-C", str(REPO), "archive", rev, "rhubm_qp"], check=True, capture_output=True
        ).stdout
        old = Path(tmp) / "old"
        old.mkdir()
        with tarfile.open(fileobj=__import__("io").BytesIO(archive)) as tar:
            tar.extractall(old, filter="data")
        runs: dict[str, list[dict]] = {rev: [], "this tree": []}
        for _ in range(rounds):
            runs[rev].append(_child(old, folder, participants))
            runs["this tree"].append(_child(REPO, folder, participants))
    best = {k: _merge(v) for k, v in runs.items()}
    for label, t in best.items():
        print(_line(label, t))
    load = np.sum(best["this tree"]["load"]) / np.sum(best[rev]["load"])
    setup = np.sum(best["this tree"]["setup"]) / np.sum(best[rev]["setup"])
    print(f"this tree / {rev}: load {load:.3f}, setup {setup:.3f}")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("data_dir", nargs="?", default=str(DEFAULT))
    parser.add_argument("--participants", help="comma-separated (default: all)")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--against", help="a git revision to compare with (e.g. 7f5458c)")
    args = parser.parse_args()
    if not Path(args.data_dir).is_dir():
        sys.exit(f"no data folder at {args.data_dir}")
    participants = args.participants.split(",") if args.participants else None
    if args.against:
        against(args.against, args.data_dir, participants, args.rounds)
    else:
        thorax_options(args.data_dir, participants, args.rounds)


if __name__ == "__main__":
    main()
