"""How the main job scales: N = 16, 64, 128, 256 trials on ``--jobs 1``, ``--jobs 2`` and a dask
LocalCluster with 2 workers (issue 12; a benchmark that prints, not a timed test).

The shipped data hold 128 trials (8 participants x 2 arms x 4 tasks x 2); for 256 each
participant is there twice (``ADL1xx``: the same files under another id, with their own row in
``ADLinfo.xlsx``), so every trial is a real one. N trials are N / 16 participants (both arms).
Each run is a fresh process (its own peak memory), from the raw markers (``cache=False``; with
``--cached`` from a cache filled first), ln,wln_cwm,qp_cwm, and the tables only (the report's
figures are measured by ``bench_evaluate.py``). Printed per run: wall time, trials per second,
CPU time (this process, its workers), seconds per trial, peak RSS of the main process and of
the largest worker; then whether ``rms.csv`` is byte-identical across the three modes at each
N, and the marginal cost per trial between sizes (linear: about constant). The machine is
shared: repeat, and read the CPU column.

Run: python benchmarks/bench_scale.py [DATA_DIR] [--sizes 16,64,128,256] [--modes j1,j2,dask]
     [--cached]
"""

from __future__ import annotations

import argparse
import itertools
import json
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DEFAULT = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ue_adl"
METHODS = "ln,wln_cwm,qp_cwm"
TRIALS_PER_PARTICIPANT = 16  # 2 arms x 4 tasks x 2 trials


def build_data(source: Path, target: Path, copies: int) -> list[str]:
    """``target``: the participants of ``source`` and ``copies - 1`` renamed copies of each
    (files and ``ADLinfo.xlsx`` rows); returns the participant ids in order."""
    import openpyxl

    target.mkdir(parents=True)
    originals = sorted(p.name for p in source.iterdir() if p.is_dir())
    ids = []
    for copy in range(copies):
        for pid in originals:
            new = pid if copy == 0 else f"{pid[:3]}{copy}{pid[4:]}"  # ADL001 -> ADL101
            (target / new).mkdir()
            for f in (source / pid).iterdir():
                shutil.copyfile(f, target / new / f.name.replace(pid, new))
            ids.append(new)
    book = openpyxl.load_workbook(source / "ADLinfo.xlsx")
    sheet = book.worksheets[0]
    header = [c.value for c in sheet[1]]
    column = header.index("Participant")
    rows = [list(r) for r in sheet.iter_rows(min_row=2, values_only=True)]
    for copy in range(1, copies):
        for row in rows:
            if row[column] in originals:
                clone = list(row)
                clone[column] = f"{row[column][:3]}{copy}{row[column][4:]}"
                sheet.append(clone)
    book.save(target / "ADLinfo.xlsx")
    return ids


def one_run(folder: str, participants: list[str], mode: str, out: str, cache: str | None) -> dict:
    """Evaluate in this process (``mode``: j1, j2, dask); the numbers of the run as a dict."""
    from rhubm_qp.evaluate import evaluate
    from rhubm_qp.evaluate.report.writers import write_rms_csv

    kwargs = dict(participants=participants, cache=False if cache is None else cache)
    client = cluster = None
    startup = 0.0
    if mode == "dask":
        import distributed

        t = time.perf_counter()
        cluster = distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = distributed.Client(cluster)
        startup = time.perf_counter() - t
        kwargs["scheduler"] = client
    else:
        kwargs["jobs"] = 1 if mode == "j1" else 2
    cpu0 = _cpu()
    t0 = time.perf_counter()
    ev = evaluate(folder, METHODS, **kwargs)
    wall = time.perf_counter() - t0
    workers_rss = workers_cpu = 0.0
    if client is not None:
        stats = client.run(_self_usage)
        workers_rss = max(s[0] for s in stats.values())
        workers_cpu = sum(s[1] for s in stats.values())
        client.close()
        cluster.close()
    _reap_fork_server()
    write_rms_csv(ev, Path(out))
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return {
        "trials": len(ev.outcomes),
        "failed": len(ev.failed),
        "wall": wall,
        "cpu": _cpu() - cpu0 + workers_cpu,
        "rss_main_mb": own,
        "rss_worker_mb": max(children, workers_rss / 1024),
        "startup": startup,
    }


def _reap_fork_server() -> None:
    """End the workers' fork server and wait for it, so that its CPU time and peak memory, and
    those of the workers it reaped, count in this process's RUSAGE_CHILDREN (its workers are
    not this process's children). ``multiprocessing.forkserver._forkserver._stop`` is private
    (CPython's own tests use it); without it the workers' usage is not counted."""
    from multiprocessing import forkserver

    server = getattr(forkserver, "_forkserver", None)
    stop = getattr(server, "_stop", None)
    if stop is not None and getattr(server, "_forkserver_pid", None) is not None:
        stop()


def _cpu() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def _self_usage() -> tuple[float, float]:
    u = resource.getrusage(resource.RUSAGE_SELF)
    return u.ru_maxrss, u.ru_utime + u.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("data_dir", nargs="?", default=str(DEFAULT))
    parser.add_argument("--sizes", default="16,64,128,256")
    parser.add_argument("--modes", default="j1,j2,dask")
    parser.add_argument("--cached", action="store_true", help="measured trials from a cache")
    parser.add_argument("--one", nargs=5, help=argparse.SUPPRESS)  # folder pids mode out cache
    args = parser.parse_args()
    if args.one:
        folder, pids, mode, out, cache = args.one
        result = one_run(folder, pids.split(","), mode, out, None if cache == "-" else cache)
        print(json.dumps(result))
        return
    source = Path(args.data_dir)
    if not source.is_dir():
        sys.exit(f"no data folder at {source}")
    sizes = [int(n) for n in args.sizes.split(",")]
    modes = [m.strip() for m in args.modes.split(",")]
    with tempfile.TemporaryDirectory(prefix="bench-scale-") as tmp:
        root = Path(tmp)
        per = TRIALS_PER_PARTICIPANT
        copies = max(1, -(-max(sizes) // (per * 8)))
        ids = build_data(source, root / "data", copies)
        cache = "-"
        if args.cached:  # fill the cache with every participant once
            cache = str(root / "cache")
            _child(root, ids, "j2", root / "warm.csv", cache)
        rows = []
        for n in sizes:
            pids = ids[: max(1, n // per)]
            texts = {}
            for mode in modes:
                out = root / f"rms_{n}_{mode}.csv"
                r = _child(root, pids, mode, out, cache)
                texts[mode] = out.read_bytes()
                rows.append((n, mode, r))
                notes = ""
                if mode == "dask":
                    notes += f" (cluster start {r['startup']:.1f} s)"
                if r["failed"]:
                    notes += f", {r['failed']} FAILED"
                print(
                    f"N={n:4d} {mode:5s}: {r['wall']:6.1f} s wall, {r['trials'] / r['wall']:5.2f} "
                    f"trials/s, CPU {r['cpu']:6.1f} s ({r['cpu'] / r['trials']:.3f} s/trial), "
                    f"peak RSS main {r['rss_main_mb']:4.0f} MB, worker {r['rss_worker_mb']:4.0f} "
                    f"MB{notes}",
                    flush=True,
                )
            same = len(set(texts.values())) == 1
            print(f"N={n:4d}: rms.csv byte-identical across {', '.join(modes)}: {same}")
        print("\nmarginal cost per extra trial [s] (linear: about constant):")
        for mode in modes:
            mine = [(n, r) for n, m, r in rows if m == mode]
            steps = [
                f"{a}->{b}: wall {(rb['wall'] - ra['wall']) / (b - a):.3f}, "
                f"CPU {(rb['cpu'] - ra['cpu']) / (b - a):.3f}"
                for (a, ra), (b, rb) in itertools.pairwise(mine)
            ]
            print(f"  {mode:5s} " + "; ".join(steps))
        at = [r for n, m, r in rows if n == max(sizes)]
        peak = max(max(r["rss_main_mb"], r["rss_worker_mb"]) for r in at)
        print(f"peak RSS at N={max(sizes)}: {peak:.0f} MB (goal <= 1024 MB)")


def _child(root: Path, pids: list[str], mode: str, out: Path, cache: str) -> dict:
    cmd = [sys.executable, __file__, "--one", str(root / "data"), ",".join(pids), mode]
    done = subprocess.run([*cmd, str(out), cache], capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"run {mode} {len(pids)} participants failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


if __name__ == "__main__":
    main()
