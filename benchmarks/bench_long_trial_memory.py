"""Peak memory of one long trial: markers -> measured angles -> tracking, against its length.

A UE ADL trial is made long by repeating ADL003's forward reach (frame numbers continued, so
it is one recording of N frames), beside the participant's real static trial. The steps run
in a fresh child process that prints its peak RSS after the imports, after
reading the file, after the marker pipeline (the load) and after tracking with LN, so that the
step holding the peak is seen (``VmHWM`` of ``/proc/self/status``: Linux). Also printed: the
ratio of each peak to that of a short trial run the same way (machine load changes times, not
these).

Goal (issue 14): a 100k-frame trial within 1 GB RSS.

Run: python benchmarks/bench_long_trial_memory.py [--frames 100000] [--steps read,load,track]
"""

from __future__ import annotations

import argparse
import gzip
import json
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SOURCE = REPO.parent / "shared" / "data" / "ue_adl" / "ADL003"


def make_long_trial(folder: Path, frames: int) -> Path:
    """``folder/ADL003/ADL003FR1.csv.gz`` of ``frames`` frames and the static trial beside it."""
    pid = folder / "ADL003"
    pid.mkdir(parents=True, exist_ok=True)
    (pid / "ADL003_static.csv.gz").write_bytes((SOURCE / "ADL003_static.csv.gz").read_bytes())
    lines = gzip.decompress((SOURCE / "ADL003FR1.csv.gz").read_bytes()).decode().splitlines()
    head, rows = lines[:5], [r for r in lines[5:] if r.strip()]
    # forth and back, so that the repeated motion has no jump where it starts again
    cycle = [r.split(",", 2)[2] for r in rows + rows[::-1]]
    body = "\n".join(f"{k + 1},0,{cycle[k % len(cycle)]}" for k in range(frames))
    path = pid / "ADL003FR1.csv.gz"
    path.write_bytes(gzip.compress(("\n".join(head) + "\n" + body + "\n").encode(), 1))
    return path


CHILD = r"""
import json, sys
def peak():  # VmHWM [MB]: this process's own peak (ru_maxrss would carry the parent's over exec)
    with open("/proc/self/status") as status:
        line = next(x for x in status if x.startswith("VmHWM:"))
    return int(line.split()[1]) / 1024.0
out = {}
import rhubm_qp, rhubm_qp.datasets, rhubm_qp.evaluate
out["imports"] = peak()
folder, steps = sys.argv[1], sys.argv[2].split(",")
from rhubm_qp.datasets.ue_adl.participant import read_trial
from pathlib import Path
raw = read_trial(Path(folder) / "ADL003" / "ADL003FR1.csv.gz", "R")
out["read"] = peak()
del raw
if "load" in steps or "track" in steps:
    from rhubm_qp.datasets import UEADL
    trial = UEADL(folder).load("ADL003", "forward_reach", 1)
    out["load"] = peak()
if "track" in steps:
    from rhubm_qp.evaluate import MethodSpec, evaluate_trial
    evaluate_trial(trial, [MethodSpec.parse("ln")])
    out["track"] = peak()
print(json.dumps(out))
"""


def measure(frames: int, steps: str) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as tmp:
        make_long_trial(Path(tmp), frames)
        done = subprocess.run(
            [sys.executable, "-c", CHILD, tmp, steps], capture_output=True, text=True, check=True
        )
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=100_000)
    parser.add_argument("--steps", default="read,load,track")
    args = parser.parse_args()
    short = measure(1_000, args.steps)
    long = measure(args.frames, args.steps)
    print(f"peak RSS [MB] after each step (short: 1000 frames; long: {args.frames} frames)")
    for step in long:
        print(
            f"  {step:8s} short {short[step]:7.0f}  long {long[step]:7.0f}  "
            f"ratio {long[step] / short[step]:5.2f}"
        )
    worst = max(long.values())
    print(f"peak {worst:.0f} MB: {'within' if worst <= 1024 else 'ABOVE'} the 1 GB goal")


if __name__ == "__main__":
    main()
