"""Reading a Vicon CSV export against numpy's own parser of the same numbers, same process.

The reader checks the header, the units, the frame numbers and the gaps as well as parsing;
the baseline (``np.loadtxt`` of the decompressed data rows, empty cells as NaN) only parses.
The ratio says what those checks cost (it was the test suite's "3000 frames of 49 markers in
well under half a second", a wall time that failed on loaded machines for no bug: the suite
now checks the reading, this script the speed).

Run: python benchmarks/bench_read_vicon.py [DATA_DIR] [--frames 3000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import gzip
import io
import tempfile
import time
from pathlib import Path

import numpy as np

from rhubm_qp.datasets.io import read_vicon_csv

REPO = Path(__file__).resolve().parents[1]
DEFAULT = REPO.parent / "shared" / "data" / "ue_adl"


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("data", nargs="?", default=str(DEFAULT))
    parser.add_argument("--frames", type=int, default=3000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    source = Path(args.data) / "ADL005" / "ADL005DR2.csv.gz"
    lines = gzip.decompress(source.read_bytes()).decode("utf-8-sig").splitlines()
    head, data = lines[:5], [line for line in lines[5:] if line]
    repeats = -(-args.frames // len(data))
    rows = [f"{k + 1}," + r.split(",", 1)[1] for k, r in enumerate((data * repeats)[: args.frames])]
    with tempfile.TemporaryDirectory() as folder:
        big = Path(folder) / "big.csv.gz"
        big.write_bytes(gzip.compress(("\ufeff" + "\n".join(head + rows) + "\n").encode()))

        def baseline() -> np.ndarray:
            text = gzip.decompress(big.read_bytes()).decode("utf-8-sig").splitlines()[5:]
            return np.genfromtxt(io.StringIO("\n".join(text)), delimiter=",")

        ours = best_of(lambda: read_vicon_csv(big), args.repeat)
        theirs = best_of(baseline, args.repeat)
    n_markers = read_vicon_csv(source).positions.shape[1]
    print(f"{args.frames} frames x {n_markers} markers, best of {args.repeat}")
    print(f"read_vicon_csv         {ours * 1e3:8.1f} ms")
    print(f"np.genfromtxt baseline {theirs * 1e3:8.1f} ms")
    print(f"ratio                  {ours / theirs:8.2f}x  (below 1: faster than numpy's parser)")


if __name__ == "__main__":
    main()
