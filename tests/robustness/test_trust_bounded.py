"""Bounded work (issue 25, item 5): a FIFO or a device in place of a trial is refused, never
waited on (on main ``_fingerprint.file_digest`` hung on it, even with ``--no-cache``); a gzip
bomb is stopped at a cap relative to the file's size, naming the file; SIGTERM during
``evaluate --jobs 2`` leaves no process of ours and no staging folder, as Ctrl-C does."""

from __future__ import annotations

import gzip
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import PID, UE_ADL

from rhubm_qp.datasets.io import read_vicon_csv
from rhubm_qp.datasets.sample import sample_folder
from rhubm_qp.exceptions import DataFormatError

CLI = [sys.executable, "-c", "import sys; from rhubm_qp.cli import main; sys.exit(main())"]


def _env() -> dict[str, str]:
    return {**os.environ, "RHUBM_QP_CACHE": "off", "PYTHONUNBUFFERED": "1"}


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_or_a_device_in_place_of_a_trial_is_refused_not_waited_on(
    tmp_path: Path,
) -> None:
    folder = tmp_path / "data"
    shutil.copytree(sample_folder(), folder)
    (folder / "ADL003" / "ADL003DR1.csv.gz").unlink()
    os.mkfifo(folder / "ADL003" / "ADL003DR1.csv.gz")
    (folder / "ADL003" / "ADL003CR1.csv.gz").symlink_to("/dev/zero")
    args = ["evaluate", str(folder), "--out", str(tmp_path / "out"), "--methods", "ln",
            "--figures", "none", "--quiet"]  # fmt: skip
    done = subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=120, env=_env())
    assert done.returncode == 1, done.stderr
    assert "ADL003DR1.csv.gz: cannot be read (a FIFO (named pipe)" in done.stderr
    assert "ADL003CR1.csv.gz: cannot be read (a character device" in done.stderr
    assert (tmp_path / "out" / "rms.csv").is_file()  # the forward reach, evaluated


def test_a_gzip_bomb_is_stopped_at_the_cap_naming_the_file(tmp_path: Path) -> None:
    bomb = tmp_path / "bomb.csv.gz"
    with gzip.open(bomb, "wb", compresslevel=1) as handle:
        handle.write(b"Trajectories\n100\n")
        block = b"0" * (1 << 20)
        for _ in range(96):  # 96 MB of text in about 100 kB
            handle.write(block)
    assert bomb.stat().st_size < 1 << 20
    with pytest.raises(DataFormatError, match=r"bomb\.csv\.gz.*decompress to more than \d+ bytes"):
        read_vicon_csv(bomb)


def _ours(session: int) -> list[str]:
    """The processes of the session (the command and everything it started), as ps shows."""
    listing = subprocess.run(
        ["ps", "-e", "-o", "pid=,sid=,stat=,args="], capture_output=True, text=True, check=True
    ).stdout
    # a zombie (stat Z) has ended: only its parent (init, for an orphan) has yet to reap it
    rows = [line.split(None, 3) for line in listing.splitlines()]
    return [
        " ".join((row[0], row[1], row[3] if len(row) > 3 else ""))
        for row in rows
        if len(row) >= 3 and row[1] == str(session) and not row[2].startswith("Z")
    ]


@pytest.mark.parametrize("moment", ["workers", "report"])
def test_sigterm_leaves_no_process_and_no_staging_folder(tmp_path: Path, moment: str) -> None:
    if shutil.which("ps") is None or not (UE_ADL / PID).is_dir():
        pytest.skip("needs ps and the shared data")
    folder = tmp_path / "data"
    (folder / PID).mkdir(parents=True)
    for name in ("_static", "FR1", "FR2", "DR1", "AR1"):
        shutil.copy(UE_ADL / PID / f"{PID}{name}.csv.gz", folder / PID)
    out = tmp_path / "out"
    args = ["evaluate", str(folder), "--out", str(out), "--methods", "ln,wln_cwm", "--jobs",
            "2", "--figures", "summary", "--trajectory-figures", "all"]  # fmt: skip
    proc = subprocess.Popen(
        [*CLI, *args], env=_env(), start_new_session=True, stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            staging = list(tmp_path.glob(".out.*"))
            if moment == "report" and staging:
                break
            if moment == "workers" and len(_ours(proc.pid)) >= 4:  # the command, server, 2
                break
            time.sleep(0.02)
        if proc.poll() is not None:
            pytest.skip(f"the command ended before the {moment} moment")
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 143, err
        assert "rhubm-qp: terminated" in err
        left = _ours(proc.pid)
        for _ in range(100):  # the fork server and the resource tracker end as their pipes do
            if not left:
                break
            time.sleep(0.1)
            left = _ours(proc.pid)
        assert not left, left
        assert not list(tmp_path.glob(".out.*")), "the staging folder is left"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        for line in _ours(proc.pid):  # never leave ours behind, even when the test fails
            os.kill(int(line.split()[0]), signal.SIGKILL)


def _workers(session: int) -> set[str]:
    """The worker processes of the session: the children of its fork server."""
    listing = subprocess.run(
        ["ps", "-ww", "-e", "-o", "pid=,ppid=,sid=,args="], capture_output=True, text=True,
        check=True,
    ).stdout.splitlines()  # fmt: skip
    rows = [line.split(None, 3) for line in listing]
    ours = [row for row in rows if len(row) == 4 and row[2] == str(session)]
    servers = {row[0] for row in ours if "multiprocessing.forkserver" in row[3]}
    return {row[0] for row in ours if row[1] in servers}


def test_a_killed_command_leaves_no_worker_running_its_job(tmp_path: Path) -> None:
    """SIGKILL gives the command no chance to end its workers: each ends itself when the
    command is gone (``watch_submitter``), instead of running its trial to the end."""
    if shutil.which("ps") is None or not (UE_ADL / PID).is_dir():
        pytest.skip("needs ps and the shared data")
    folder = tmp_path / "data"
    (folder / PID).mkdir(parents=True)
    for name in ("_static", "FR1", "FR2", "DR1", "AR1"):
        shutil.copy(UE_ADL / PID / f"{PID}{name}.csv.gz", folder / PID)
    args = ["evaluate", str(folder), "--out", str(tmp_path / "out"), "--methods",
            "ln,wln_cwm,qp_cwm,qp_human", "--jobs", "2", "--figures", "none"]  # fmt: skip
    proc = subprocess.Popen(
        [*CLI, *args], env=_env(), start_new_session=True, stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        workers: set[str] = set()
        while time.monotonic() < deadline and proc.poll() is None and len(workers) < 2:
            workers = _workers(proc.pid)
            time.sleep(0.02)
        if proc.poll() is not None:
            pytest.skip("the command ended before its workers started")
        time.sleep(0.5)  # into their first jobs
        proc.kill()
        proc.wait(timeout=10)
        left = workers
        for _ in range(30):  # a worker notices at once (pidfd) or within half a second
            left = workers & {line.split()[0] for line in _ours(proc.pid)}  # orphans too
            if not left:
                break
            time.sleep(0.1)
        assert not left, _ours(proc.pid)
    finally:
        for line in _ours(proc.pid):
            os.kill(int(line.split()[0]), signal.SIGKILL)
