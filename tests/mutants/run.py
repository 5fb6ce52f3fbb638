"""The curated mutation check: plant each bug of ``mutants.toml`` in a scratch copy of the
repository and run the tests that should catch it.

    python tests/mutants/run.py             # every mutant, 2 workers; exit 0 iff all killed
    python tests/mutants/run.py --list      # the mutants, checked, without running them
    python tests/mutants/run.py -k ddof     # only mutants whose name or file contains "ddof"

Each entry of ``mutants.toml`` names a file, an exact code pattern that must occur exactly once
in it, its replacement, why the change matters, and the tests that should kill it. For each
mutant the script writes the replacement into its worker's scratch copy (the repository copied
once per worker, beside a link to ``../shared``, so the data tests run too), runs the named
tests there (``pytest -x -q -p no:cacheprovider``, the mutated package first on
``PYTHONPATH``), and restores the file. A mutant is *killed* when the tests fail (pytest exit
1, or 2 for an error while collecting, or a time-out); if the named tests pass, the whole
suite runs as the fallback, and a mutant only it kills is reported as a stale entry. Nothing is
ever written to the repository itself.

Before any mutant: every pattern must match its file exactly once, every module of the packages
``evaluate/``, ``evaluate/analysis/``, ``evaluate/report/``, ``criteria/weights/``, ``limits/``
and ``prediction/`` and the modules ``body/conventions.py``, ``datasets/mocap/gaps.py`` and
``cli/predict.py`` must have at least one mutant (a new module gets one when it is added), the
nine mutants of issue 16 must be listed, and the named tests must pass on the unmutated copy
(``--no-baseline`` skips the run, not the collection check).

The last line printed is ``killed K/N``. Exit status 0 only if every listed mutant was killed
and every check passed; 1 otherwise.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

ROOT = Path(__file__).resolve().parents[2]
LIST = Path(__file__).with_name("mutants.toml")
#: Every module under these folders (``__init__.py`` aside) and these files needs a mutant.
COVERED_PACKAGES = (
    "evaluate",
    "evaluate/analysis",
    "evaluate/report",
    "criteria/weights",
    "limits",
    "prediction",
)
COVERED_FILES = ("body/conventions.py", "datasets/mocap/gaps.py", "cli/predict.py")
#: The mutants of issue 16 that passed the whole suite before it (``issue = 1..9``).
ISSUE_MUTANTS = range(1, 10)
#: Folders and files of the repository not copied to the scratch copies.
IGNORED = {
    ".git",
    ".venv",
    "venv",
    "__pycache__",
    ".mypy_cache",
    ".ruff_cache",
    ".pytest_cache",
    "build",
    "dist",
    "rhubm_report",
    "mutants",  # mutmut's output folder at the root (not tests/mutants, which holds this file)
    ".mutmut-cache",
}
PYTEST = ["-x", "-q", "-p", "no:cacheprovider", "--no-header"]
TIMEOUT_S = 600.0


@dataclass(frozen=True)
class Mutant:
    """One entry of ``mutants.toml``."""

    index: int
    name: str
    file: str
    pattern: str
    replacement: str
    why: str
    tests: tuple[str, ...]
    issue: int | None = None

    @property
    def label(self) -> str:
        return f"#{self.index} {self.name} ({self.file})"


@dataclass
class Outcome:
    mutant: Mutant
    killed: bool
    how: str
    seconds: float
    output: str = ""
    stale: bool = False


@dataclass
class Worker:
    """A scratch copy of the repository that one thread mutates, one mutant at a time."""

    root: Path
    repo: Path
    lock: threading.Lock = field(default_factory=threading.Lock)


def load(path: Path = LIST) -> tuple[list[Mutant], list[str]]:
    """The mutants and the problems of the list (each a sentence)."""
    problems = []
    with path.open("rb") as handle:
        data = tomllib.load(handle)
    entries = data.get("mutant", [])
    mutants = []
    names = set()
    for i, entry in enumerate(entries, start=1):
        missing = [k for k in ("name", "file", "pattern", "replacement", "why") if k not in entry]
        if missing:
            problems.append(f"mutant {i}: missing {', '.join(missing)}")
            continue
        unknown = set(entry) - {"name", "file", "pattern", "replacement", "why", "tests", "issue"}
        if unknown:
            problems.append(f"mutant {i} ({entry['name']}): unknown keys {sorted(unknown)}")
        if entry["name"] in names:
            problems.append(f"mutant {i}: the name {entry['name']!r} is used twice")
        names.add(entry["name"])
        tests = entry.get("tests", [])
        if isinstance(tests, str):
            tests = [tests]
        mutants.append(
            Mutant(
                i,
                str(entry["name"]),
                str(entry["file"]),
                str(entry["pattern"]),
                str(entry["replacement"]),
                " ".join(str(entry["why"]).split()),
                tuple(str(t) for t in tests),
                entry.get("issue"),
            )
        )
    return mutants, problems


def check(mutants: list[Mutant], root: Path = ROOT) -> list[str]:
    """Patterns that do not match exactly once, modules without a mutant, missing issue mutants."""
    problems = []
    for m in mutants:
        path = root / m.file
        if not path.is_file():
            problems.append(f"{m.label}: no file {m.file}")
            continue
        count = path.read_text(encoding="utf-8").count(m.pattern)
        if count != 1:
            problems.append(
                f"{m.label}: the pattern matches {count} times in {m.file}, expected exactly once "
                f"(a refactor moved the code: update the entry)\n    pattern: {m.pattern!r}"
            )
        if m.pattern == m.replacement:
            problems.append(f"{m.label}: the replacement equals the pattern")
    package = root / "rhubm_qp"
    modules = [
        p.relative_to(package).as_posix()
        for folder in COVERED_PACKAGES
        for p in sorted((package / folder).glob("*.py"))
        if p.name != "__init__.py"
    ] + list(COVERED_FILES)
    mutated = {Path(m.file).relative_to("rhubm_qp").as_posix() for m in mutants}
    for module in modules:
        if module not in mutated:
            problems.append(f"rhubm_qp/{module} has no mutant in {LIST.name}: add one")
    issues = {m.issue for m in mutants}
    for k in ISSUE_MUTANTS:
        if k not in issues:
            problems.append(f"the mutant {k} of issue 16 is not listed (issue = {k})")
    return problems


def _ignore(folder: str, names: list[str]) -> set[str]:
    skip = {n for n in names if n in IGNORED or n.endswith(".egg-info")}
    if Path(folder).resolve() != ROOT:  # "mutants" only at the root: keep tests/mutants
        skip.discard("mutants")
    return skip


def make_worker(index: int) -> Worker:
    """A scratch copy ``<tmp>/repo`` of the repository and ``<tmp>/shared`` -> ``../shared``."""
    root = Path(tempfile.mkdtemp(prefix=f"rhubm-mutants-{index}-"))
    repo = root / "repo"
    shutil.copytree(ROOT, repo, ignore=_ignore, symlinks=True)
    shared = ROOT.parent / "shared"
    if shared.exists():
        (root / "shared").symlink_to(shared.resolve(), target_is_directory=True)
    # compile once: a mutated module then recompiles (its mtime differs), the others do not
    subprocess.run(
        [sys.executable, "-m", "compileall", "-q", str(repo / "rhubm_qp"), str(repo / "tests")],
        check=False,
        capture_output=True,
    )
    return Worker(root, repo)


def _environment(worker: Worker) -> dict[str, str]:
    env = dict(os.environ)
    # The scratch copy's package first, for this process and every one it starts (workers,
    # the CLI in a subprocess, notebooks), over any installed (editable) rhubm_qp.
    paths = [str(worker.repo), str(worker.repo / "tests")]
    if env.get("PYTHONPATH"):
        paths.append(env["PYTHONPATH"])
    env["PYTHONPATH"] = os.pathsep.join(paths)
    env["PYTHONDONTWRITEBYTECODE"] = "1"  # never cache a mutated module's bytecode
    env.setdefault("MPLBACKEND", "Agg")
    return env


def pytest(worker: Worker, tests: tuple[str, ...], extra: tuple[str, ...] = ()) -> tuple[int, str]:
    """Run pytest in the worker's copy; (exit code, output). A time-out returns -1."""
    command = [sys.executable, "-m", "pytest", *PYTEST, *extra, *tests]
    process = subprocess.Popen(
        command,
        cwd=worker.repo,
        env=_environment(worker),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        output, _ = process.communicate(timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        output, _ = process.communicate()
        return -1, output
    return process.returncode, output


def run_mutant(worker: Worker, mutant: Mutant, fallback: bool) -> Outcome:
    path = worker.repo / mutant.file
    with worker.lock:
        original = path.read_text(encoding="utf-8")
        stat = path.stat()
        t0 = time.perf_counter()
        try:
            path.write_text(original.replace(mutant.pattern, mutant.replacement, 1), "utf-8")
            # a modification time its cached bytecode cannot match
            os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns + 10_000_000_000))
            code, output = pytest(worker, mutant.tests or ("tests",))
            how = _how(code, bool(mutant.tests))
            stale = False
            if code == 0 and mutant.tests and fallback:
                code, output = pytest(worker, ("tests",))
                how = _how(code, False)
                stale = code != 0
            elif code in (4, 5):
                how = f"pytest exit {code}: a listed test was not found (update the entry)"
        finally:
            path.write_text(original, encoding="utf-8")
            os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns))
        killed = code in (1, 2, -1)
        return Outcome(mutant, killed, how, time.perf_counter() - t0, output, stale)


def _how(code: int, listed: bool) -> str:
    where = "the listed tests" if listed else "the whole suite"
    return {
        0: f"SURVIVED {where}",
        1: f"killed by {where}",
        2: f"killed by {where} (an error while collecting)",
        -1: f"killed by {where} (time-out after {TIMEOUT_S:.0f} s)",
    }.get(code, f"pytest exit {code}")


def baseline(worker: Worker, mutants: list[Mutant], run: bool) -> list[str]:
    """The listed tests exist and (``run``) pass on the unmutated copy."""
    tests = tuple(dict.fromkeys(t for m in mutants for t in m.tests))
    extra: tuple[str, ...] = () if run else ("--collect-only",)
    if run:  # the union of the listed tests, in parallel when pytest-xdist is there
        extra = ("-n", "2") if _has_xdist() else ()
    code, output = pytest(worker, tests, extra)
    if code == 0:
        return []
    tail = "\n".join(output.strip().splitlines()[-15:])
    what = "pass" if run else "exist"
    return [f"the listed tests do not all {what} on the unmutated copy (exit {code}):\n{tail}"]


def _has_xdist() -> bool:
    try:
        import xdist  # noqa: F401
    except ImportError:
        return False
    return True


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2, help="parallel workers (default 2)")
    parser.add_argument("-k", dest="select", default=None, help="only names/files with this")
    parser.add_argument("--list", action="store_true", help="check and list; run nothing")
    parser.add_argument("--no-baseline", action="store_true", help="skip the unmutated run")
    parser.add_argument("--no-fallback", action="store_true", help="no whole-suite fallback")
    parser.add_argument("-v", "--verbose", action="store_true", help="pytest output of each")
    args = parser.parse_args(argv)

    mutants, problems = load()
    problems += check(mutants)
    chosen = [
        m for m in mutants if args.select is None or args.select in m.name or args.select in m.file
    ]
    if args.list:
        for m in chosen:
            issue = f" [issue 16 #{m.issue}]" if m.issue else ""
            print(f"{m.label}{issue}: {m.why}\n    tests: {', '.join(m.tests) or 'all'}")
    for p in problems:
        print(f"ERROR: {p}")
    if args.list:
        print(f"{len(chosen)} mutants listed, {len(problems)} problems")
        return 1 if problems else 0
    broken = {m.index for m in mutants for p in problems if p.startswith(m.label)}
    runnable = [m for m in chosen if m.index not in broken]

    t0 = time.perf_counter()
    jobs = max(1, min(args.jobs, len(runnable) or 1))
    workers = [make_worker(i) for i in range(jobs)]
    outcomes: list[Outcome] = []
    try:
        problems += baseline(workers[0], runnable, run=not args.no_baseline)
        if not problems or all(not p.startswith("the listed tests") for p in problems):
            outcomes = _run_all(workers, runnable, not args.no_fallback, args.verbose)
    finally:
        for w in workers:
            shutil.rmtree(w.root, ignore_errors=True)
    survivors = [o for o in outcomes if not o.killed]
    stale = [o for o in outcomes if o.stale]
    for p in problems:
        if p.startswith("the listed tests"):
            print(f"ERROR: {p}")
    if survivors:
        print("\nSurvivors (a bug the tests let through):")
        for o in survivors:
            print(f"  {o.mutant.label}: {o.mutant.why}")
    if stale:
        print("\nKilled only by the whole suite (list the test that kills it):")
        for o in stale:
            print(f"  {o.mutant.label}")
    killed = sum(o.killed for o in outcomes)
    print(f"\n{len(problems)} problems; {time.perf_counter() - t0:.0f} s with {jobs} workers")
    print(f"killed {killed}/{len(chosen)}")
    return 0 if killed == len(chosen) and not problems else 1


def _run_all(
    workers: list[Worker], mutants: list[Mutant], fallback: bool, verbose: bool
) -> list[Outcome]:
    queue = list(mutants)
    lock = threading.Lock()
    results: list[Outcome] = []

    def work(worker: Worker) -> None:
        while True:
            with lock:
                if not queue:
                    return
                mutant = queue.pop(0)
            outcome = run_mutant(worker, mutant, fallback)
            with lock:
                results.append(outcome)
                done = len(results)
                mark = "KILLED  " if outcome.killed else "SURVIVED"
                print(
                    f"[{done:>2}/{len(mutants)}] {mark} {outcome.mutant.label}: "
                    f"{outcome.how} ({outcome.seconds:.1f} s)",
                    flush=True,
                )
                if verbose or not outcome.killed:
                    print("\n".join("    " + line for line in outcome.output.splitlines()[-12:]))

    with ThreadPoolExecutor(max_workers=len(workers)) as pool:
        list(pool.map(work, workers))
    return sorted(results, key=lambda o: o.mutant.index)


if __name__ == "__main__":
    sys.exit(main())
