"""``qp_human`` against ``qp_cwm`` per trial, same process: the issue-11 budget is 2x.

Tracks trials with ``qp_cwm`` and ``qp_human`` (the shipped prior), interleaved, ``--repeat``
times each, and prints the best time per trial of each and the ratio of the sums;
``wln_human`` and ``wln_cwm`` (their closed forms) beside them. The trials: the bundled
sample's (ADL003 forward reach and drink, right arm), or with ``--data DIR`` trial 1 of each
task of ``--participants`` (both arms) of a UE-ADL-style folder. CPU time
(``time.process_time``) as well as wall time: the machine is shared, CPU time is the steadier.

Run: python benchmarks/bench_qp_human.py [--repeat 3] [--data ../shared/data/ue_adl]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from rhubm_qp.datasets import open_dataset
from rhubm_qp.datasets.sample import sample_folder
from rhubm_qp.ik import get_method, track

METHODS = ("qp_cwm", "qp_human", "wln_cwm", "wln_human")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--data", help="a UE-ADL-style folder (default: the bundled sample)")
    parser.add_argument("--participants", default="ADL003,ADL006")
    args = parser.parse_args()
    if args.data is None:
        dataset = open_dataset(sample_folder())
        trials = [dataset.load("ADL003", task, 1) for task in ("forward_reach", "drink")]
    else:
        dataset = open_dataset(args.data)
        tasks = ("reach_across", "comb_hair", "drink", "forward_reach")
        trials = [
            dataset.load(p, task, 1, side=side)
            for p in args.participants.split(",")
            for side in ("R", "L")
            for task in tasks
        ]
    built = {name: get_method(name) for name in METHODS}
    wall: dict[str, list[float]] = {m: [] for m in METHODS}
    cpu: dict[str, list[float]] = {m: [] for m in METHODS}
    for trial in trials:
        best_wall = {m: np.inf for m in METHODS}
        best_cpu = {m: np.inf for m in METHODS}
        for _ in range(args.repeat):
            for name in METHODS:  # interleaved: the same load for both
                w0, c0 = time.perf_counter(), time.process_time()
                result = track(
                    trial.model,
                    trial.hand,
                    trial.q[0],
                    method=built[name],
                    time=trial.time,
                    task=trial.task,
                )
                best_wall[name] = min(best_wall[name], time.perf_counter() - w0)
                best_cpu[name] = min(best_cpu[name], time.process_time() - c0)
                assert result.q.shape == trial.q.shape
        for name in METHODS:
            wall[name].append(best_wall[name])
            cpu[name].append(best_cpu[name])
        print(
            f"{trial.participant} {trial.task} {trial.side} ({trial.q.shape[0]} frames): "
            + ", ".join(f"{m} {best_cpu[m]:.3f} s cpu / {best_wall[m]:.3f} s wall" for m in METHODS)
        )
    ratio_cpu = sum(cpu["qp_human"]) / sum(cpu["qp_cwm"])
    ratio_wall = sum(wall["qp_human"]) / sum(wall["qp_cwm"])
    closed = sum(cpu["wln_human"]) / sum(cpu["wln_cwm"])
    print(
        f"qp_human / qp_cwm per trial: {ratio_cpu:.2f}x cpu, {ratio_wall:.2f}x wall "
        f"(budget 2x); wln_human / wln_cwm: {closed:.2f}x cpu"
    )


if __name__ == "__main__":
    main()
