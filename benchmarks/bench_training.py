"""Training time of ``crossval --learn prior``'s folds: this code against a baseline, same process.

The folds are fitted on the shipped data (``../shared/data/ue_adl``, both arms, the measured-
trial cache), the default :class:`~rhubm_qp.prior.fit.FitSettings`:

- **baseline**: each fold by :func:`~rhubm_qp.prior.fit.fit_human_prior`, one after the other
  (what a worker did per fold), with the prior modules of another git revision (``--baseline
  REV``, default ``main``: ``fit``, ``surrogate``, ``rbf_ridge``, ``posture_prior`` read from
  ``git show REV:...`` and loaded beside this checkout's), or with this code (``--baseline
  here``);
- **new**: the same folds by :func:`~rhubm_qp.prior.fit.fit_human_priors` (the way a worker of
  ``crossval --jobs 2`` now fits its group of folds: the gain searches in lockstep).

Each run starts with empty per-process caches (designs, centres, trial rows). It prints the
wall and CPU seconds of both, their ratio, and whether every fold's chosen width, penalty,
gains and fitted arrays are identical.

Both run with one BLAS thread (``--blas one``, as a worker of ``crossval`` now trains:
:mod:`rhubm_qp._plumbing.blas`), or numpy's default (``--blas default``).

Measured (issue 29, the shared 2-core machine at load 6-11, one BLAS thread, main at 94268bf):
one fold (ADL002 held out) 64.8 -> 57.1 s CPU (1.14x); two folds (ADL001, ADL003) 106.7 ->
79.0 s CPU (1.35x); identical choices and arrays. A worker of ``crossval --jobs 2`` fits four
folds together: 105-110 s CPU at load 2-5, against about 70 s CPU a fold before. With
numpy's default BLAS threads one fold's prior alone took 35 s CPU against 6.4 s with one, at
load 5 (:mod:`rhubm_qp._plumbing.blas`).

Run: python benchmarks/bench_training.py [--held ADL001,ADL003] [--baseline main] [--blas one]
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "ue_adl"
#: The prior modules a baseline revision supplies, in import order.
MODULES = ("rbf_ridge", "posture_prior", "surrogate", "fit")


def load_revision(rev: str) -> dict[str, ModuleType]:
    """The prior modules of git revision ``rev``, loaded as separate module objects: while
    they load, ``rhubm_qp.prior.<name>`` resolves to the revision's modules (so the
    revision's ``fit`` uses the revision's ``surrogate``); afterwards this checkout's are back."""
    folder = Path(tempfile.mkdtemp(prefix="bench-training-"))
    loaded: dict[str, ModuleType] = {}
    saved = {name: sys.modules.get(f"rhubm_qp.prior.{name}") for name in MODULES}
    try:
        for name in MODULES:
            path = folder / f"{name}.py"
            source = subprocess.run(
                ["git", "-C", str(ROOT), "show", f"{rev}:rhubm_qp/prior/{name}.py"],
                check=True,
                capture_output=True,
                text=True,
            ).stdout
            path.write_text(source)
            spec = importlib.util.spec_from_file_location(f"rhubm_qp.prior.{name}", path)
            assert spec is not None and spec.loader is not None
            module = importlib.util.module_from_spec(spec)
            sys.modules[f"rhubm_qp.prior.{name}"] = module
            spec.loader.exec_module(module)
            loaded[name] = module
    finally:
        for name, module in saved.items():
            if module is not None:
                sys.modules[f"rhubm_qp.prior.{name}"] = module
    return loaded


def clear(modules: dict[str, ModuleType]) -> None:
    """Empty the per-process caches of these modules."""
    for module in modules.values():
        for attr in ("_DESIGNS", "_CENTRES", "_ROWS"):
            cache = getattr(module, attr, None)
            if cache is not None:
                cache.clear()


def timed(fn: Any) -> tuple[Any, float, float]:
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - wall, time.process_time() - cpu


def same(a: Any, b: Any) -> bool:
    """The chosen and fitted numbers of two fold priors are identical."""
    return (
        a.metadata["hyperparameters"] == b.metadata["hyperparameters"]
        and a.metadata["cv"]["scores_deg"] == b.metadata["cv"]["scores_deg"]
        and a.ik["alpha"] == b.ik["alpha"]
        and a.ik["weights"] == b.ik["weights"]
        and a.ik["velocity_limits_deg_s"] == b.ik["velocity_limits_deg_s"]
        and {k: v for k, v in a.ik["fit"].items() if k != "seconds"}
        == {k: v for k, v in b.ik["fit"].items() if k != "seconds"}
        and all(
            np.array_equal(getattr(a.regressor, f), getattr(b.regressor, f))
            for f in ("centres", "coef", "mean")
        )
        and np.array_equal(a.lookup.q, b.lookup.q)
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--held", default="ADL001,ADL003", help="the folds (held-out people)")
    parser.add_argument("--baseline", default="main", help="a git revision, or 'here'")
    parser.add_argument(
        "--blas",
        choices=("one", "default"),
        default="one",
        help="BLAS threads of both runs: one (as crossval's workers now train) or numpy's default",
    )
    args = parser.parse_args()
    from rhubm_qp._plumbing.blas import blas_threads, one_blas_thread

    if args.blas == "one":
        with one_blas_thread():
            run(args)
    else:
        run(args)
    print(f"BLAS threads after: {blas_threads()} (during: {args.blas})")


def run(args: argparse.Namespace) -> None:
    from rhubm_qp.evaluate.training_data import collect_training_trials
    from rhubm_qp.prior import fit, posture_prior, rbf_ridge, surrogate

    here = {"rbf_ridge": rbf_ridge, "posture_prior": posture_prior, "surrogate": surrogate}
    here["fit"] = fit
    base = here if args.baseline == "here" else load_revision(args.baseline)
    trials, errors = collect_training_trials(DATA)
    if errors:
        raise SystemExit(f"unreadable trials: {errors}")
    held = args.held.split(",")
    jobs = [([t for t in trials if t.participant != h], f"without {h}") for h in held]
    clear(base)
    clear(here)
    old, old_wall, old_cpu = timed(lambda: [base["fit"].fit_human_prior(m) for m, _ in jobs])
    clear(base)
    clear(here)
    new, new_wall, new_cpu = timed(lambda: fit.fit_human_priors(jobs))
    print(f"{len(held)} folds ({', '.join(held)} held out), {len(trials)} trials")
    print(f"baseline ({args.baseline}, one fold after the other): ", end="")
    print(f"{old_wall:.1f} s wall, {old_cpu:.1f} s CPU")
    print(f"new (fit_human_priors, the folds together): {new_wall:.1f} s wall, {new_cpu:.1f} s CPU")
    print(f"ratio baseline / new: wall {old_wall / new_wall:.2f}x, CPU {old_cpu / new_cpu:.2f}x")
    for h, a, b in zip(held, old, new, strict=True):
        print(
            f"fold without {h}: gamma {b.metadata['hyperparameters']['gamma']}, lam "
            f"{b.metadata['hyperparameters']['lam']}, alpha {b.ik['alpha']!r}, torso "
            f"{b.ik['weights'][0]!r}; identical to the baseline's: {same(a, b)}"
        )


if __name__ == "__main__":
    main()
