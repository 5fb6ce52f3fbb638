"""The command line: everything validated before any work or write, exit codes 0/1/2, reports
written atomically (a failed run never destroys or mixes a previous report), ``--overwrite``."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from conftest import mot_text, smooth_q

Cli = Callable[..., tuple[int, str, str]]
FAST = ("--methods", "ln", "--no-figures", "--quiet")


@pytest.fixture()
def data(mot_folder: Callable[..., Path], good_mot: str) -> Path:
    return mot_folder(**{"P01_reach_1.mot": good_mot})


TWO_PEOPLE = "participant,height,mass\nP01,1.75,70\nP02,1.82,81\n"


def _listing(folder: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def test_exit_0_when_every_trial_is_fine_and_the_report_is_in_place(
    data: Path, tmp_path: Path, cli: Cli
) -> None:
    out = tmp_path / "out"
    code, stdout, _ = cli("evaluate", data, "--out", out, *FAST)
    assert code == 0 and "summary:" in stdout
    assert {"rms.csv", "frames.csv", "fit.csv", "summary.md"} <= set(os.listdir(out))
    assert oct(out.stat().st_mode & 0o777) == oct(0o777 & ~_umask())
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no staging left
    assert str(out.parent / ".out.") not in (out / "summary.md").read_text()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_exit_1_when_some_trials_fail_and_the_report_lists_them(
    mot_folder: Callable[..., Path], good_mot: str, tmp_path: Path, cli: Cli
) -> None:
    bad = mot_text(np.degrees(smooth_q()), header="")  # no inDegrees: refused
    data = mot_folder(**{"P01_reach_1.mot": good_mot, "P01_reach_2.mot": bad})
    code, _, err = cli("evaluate", data, "--out", tmp_path / "out", *FAST)
    assert code == 1
    assert "trial P01 reach #2 (R) failed: UnitError:" in err and "P01_reach_2.mot" in err
    assert "P01_reach_2.mot" in (tmp_path / "out" / "summary.md").read_text()


@pytest.mark.parametrize(
    ("args", "what"),
    [
        (("--methods", "wln_cwm:A=abc"), "method 'wln_cwm': option 'A': expected a number"),
        (("--methods", "qp_cwm:A=abc"), "method 'qp_cwm': option 'A': expected a number"),
        (("--methods", "qp_cwm:A=-1"), "method 'qp_cwm': A: expected a finite number >= 0"),
        (("--methods", "nope"), "unknown method 'nope'"),
        (("--tol-mm", "1e6"), r"tol_mm: expected a tolerance in (0, 50] mm, got 1e+06"),
        (("--tol-deg", "720"), r"tol_deg: expected a tolerance in (0, 45] deg, got 720"),
        (("--scheduler", "nonsense"), "scheduler: 'nonsense' is not a dask scheduler address"),
        (("--jobs", "0"), "jobs: expected an integer >= 1"),
    ],
)
def test_exit_2_and_nothing_written_for_a_bad_option(
    data: Path, tmp_path: Path, cli: Cli, args: tuple[str, ...], what: str
) -> None:
    out = tmp_path / "sub" / "out"
    code, _, err = cli("evaluate", data, "--out", out, "--quiet", *args)
    assert code == 2, err
    assert what in err and "Traceback" not in err
    assert not (tmp_path / "sub").exists()  # not even the parent of --out


def test_an_unreachable_scheduler_is_a_clear_error(data: Path, tmp_path: Path, cli: Cli) -> None:
    pytest.importorskip("distributed")
    import dask

    with dask.config.set({"distributed.comm.timeouts.connect": "2s"}):  # (default 30 s)
        code, _, err = cli("evaluate", data, "--out", tmp_path / "out", "--quiet",
                           "--scheduler", "tcp://127.0.0.1:1")  # fmt: skip
    assert code == 2
    assert "scheduler 'tcp://127.0.0.1:1': cannot connect to a dask scheduler" in err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_an_existing_report_needs_overwrite(data: Path, tmp_path: Path, cli: Cli) -> None:
    out = tmp_path / "out"
    assert cli("evaluate", data, "--out", out, *FAST)[0] == 0
    before = _listing(out)
    code, _, err = cli("evaluate", data, "--out", out, *FAST)
    assert code == 2
    assert f"--out {out}: the folder exists and is not empty" in err and "--overwrite" in err
    assert _listing(out) == before
    assert cli("evaluate", data, "--out", out, "--overwrite", *FAST)[0] == 0


def test_overwrite_never_deletes_a_folder_that_is_no_report(
    data: Path, tmp_path: Path, cli: Cli
) -> None:
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("years of work")
    code, _, err = cli("evaluate", data, "--out", out, "--overwrite", *FAST)
    assert code == 2 and "holds files but no rhubm-qp report" in err
    assert (out / "thesis.tex").read_text() == "years of work"


def test_a_failed_report_write_leaves_the_previous_report_untouched(
    data: Path, tmp_path: Path, cli: Cli, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "out"
    assert cli("evaluate", data, "--out", out, *FAST)[0] == 0
    before = _listing(out)
    import rhubm_qp.evaluate.report.writers as writers

    def broken(evaluation: object, path: Path) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(writers, "write_fit_csv", broken)  # fails half-way through the report
    code, _, err = cli("evaluate", data, "--out", out, "--overwrite", *FAST)
    assert code == 2 and "No space left on device" in err
    assert _listing(out) == before  # not a mix: the old report, whole
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_a_run_where_every_trial_fails_keeps_the_previous_report(
    mot_folder: Callable[..., Path], good_mot: str, tmp_path: Path, cli: Cli
) -> None:
    data = mot_folder(**{"P01_reach_1.mot": good_mot})
    out = tmp_path / "out"
    assert cli("evaluate", data, "--out", out, *FAST)[0] == 0
    before = _listing(out)
    (data / "P01_reach_1.mot").write_text(mot_text(np.degrees(smooth_q()), header=""))
    code, _, err = cli("evaluate", data, "--out", out, "--overwrite", *FAST)
    assert code == 1 and "every trial failed; the previous report" in err
    assert _listing(out) == before


def test_demo_refuses_a_bad_method_before_loading(
    tmp_path: Path, cli: Cli, monkeypatch: pytest.MonkeyPatch
) -> None:
    import rhubm_qp.datasets.sample

    def no_loading() -> Path:
        raise AssertionError("the sample was loaded before the methods were checked")

    monkeypatch.setattr(rhubm_qp.datasets.sample, "sample_folder", no_loading)
    code, _, err = cli("demo", "--out", tmp_path / "demo", "--methods", "nope")
    assert code == 2 and "unknown method 'nope'" in err
    assert not (tmp_path / "demo").exists()


def test_track_checks_out_before_computing_and_names_the_unit(
    data: Path, tmp_path: Path, cli: Cli, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "angles.mot"
    out.write_text("precious")
    import rhubm_qp.datasets

    def no_loading(*args: object, **kwargs: object) -> None:
        raise AssertionError("the data were loaded before --out was checked")

    with monkeypatch.context() as patch:
        patch.setattr(rhubm_qp.datasets, "open_dataset", no_loading)
        code, _, err = cli("track", data, "--participant", "P01", "--task", "reach",
                           "--method", "ln", "--out", out)  # fmt: skip
        assert code == 2 and f"--out {out}: the file exists; pass --overwrite" in err
        assert out.read_text() == "precious"
        code, _, err = cli("track", data, "--participant", "P01", "--task", "reach",
                           "--method", "ln:A=1", "--out", tmp_path / "x.mot")  # fmt: skip
        assert code == 2 and "method 'ln'" in err
    code, stdout, _ = cli("track", data, "--participant", "P01", "--task", "reach",
                          "--method", "ln", "--out", out, "--overwrite")  # fmt: skip
    assert code == 0
    assert "Rajagopal coordinates [deg] (.mot, inDegrees=yes) written to" in stdout
    assert "angles [rad]" not in stdout and "inDegrees=yes" in out.read_text()


def test_crossval_refuses_a_bad_method_without_creating_out(
    data: Path, tmp_path: Path, cli: Cli
) -> None:
    out = tmp_path / "sub" / "cv"
    code, _, err = cli("crossval", data, "--out", out, "--methods", "wln_cwm:A=abc")
    assert code == 2 and "method 'wln_cwm': option 'A': expected a number" in err
    assert not (tmp_path / "sub").exists()


@pytest.mark.parametrize(("option", "value"), [("--dpi", "100000"), ("--fps", "-5")])
def test_animate_refuses_unbounded_video_options_before_computing(
    data: Path, tmp_path: Path, cli: Cli, monkeypatch: pytest.MonkeyPatch, option: str, value: str
) -> None:
    import rhubm_qp.datasets

    def no_loading(*args: object, **kwargs: object) -> None:
        raise AssertionError("the data were loaded before the options were checked")

    monkeypatch.setattr(rhubm_qp.datasets, "open_dataset", no_loading)
    code, _, err = cli("animate", data, "--participant", "P01", "--task", "reach",
                       "--out", tmp_path / "a.gif", option, value)  # fmt: skip
    assert code == 2 and f"{option[2:]}: expected" in err


@pytest.mark.parametrize(
    ("args", "what"),
    [
        (("--methods", "qp_human:bogus=1"), "qp_human"),
        (("--tol-mm", "0"), "tol_mm: expected"),
        (("--jobs", "0"), "jobs: expected an integer >= 1"),
    ],
)
def test_crossval_checks_methods_and_tolerances_before_any_work(
    mot_folder: Callable[..., Path],
    good_mot: str,
    tmp_path: Path,
    cli: Cli,
    monkeypatch: pytest.MonkeyPatch,
    args: tuple[str, ...],
    what: str,
) -> None:
    import rhubm_qp.evaluate.training_data

    def no_reading(*a: object, **k: object) -> None:
        raise AssertionError("trials were read before the options were checked")

    monkeypatch.setattr(rhubm_qp.evaluate.training_data, "collect_training_trials", no_reading)
    data = mot_folder(TWO_PEOPLE, **{"P01_reach_1.mot": good_mot, "P02_reach_1.mot": good_mot})
    out = tmp_path / "sub" / "cv"
    code, _, err = cli("crossval", data, "--out", out, "--quiet", *args)
    assert code == 2 and what in err and "Traceback" not in err, err
    assert not (tmp_path / "sub").exists()


def test_crossval_needs_overwrite_and_writes_atomically(
    mot_folder: Callable[..., Path], good_mot: str, tmp_path: Path, cli: Cli
) -> None:
    data = mot_folder(TWO_PEOPLE, **{"P01_reach_1.mot": good_mot, "P02_reach_1.mot": good_mot})
    out = tmp_path / "cv"
    args = ("crossval", data, "--out", out, "--learn", "none", "--methods", "ln", "--quiet")
    assert cli(*args)[0] == 0
    assert {"rms.csv", "measures.csv", "crossval.md"} <= set(os.listdir(out))
    before = _listing(out)
    code, _, err = cli(*args)
    assert code == 2 and "--overwrite" in err
    assert _listing(out) == before
    assert cli(*args, "--overwrite")[0] == 0
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no staging left


def test_animate_refuses_an_existing_file_and_bad_views_before_computing(
    data: Path, tmp_path: Path, cli: Cli, monkeypatch: pytest.MonkeyPatch
) -> None:
    import rhubm_qp.datasets

    def no_loading(*args: object, **kwargs: object) -> None:
        raise AssertionError("the data were loaded before the options were checked")

    monkeypatch.setattr(rhubm_qp.datasets, "open_dataset", no_loading)
    existing = tmp_path / "a.gif"
    existing.write_bytes(b"a video of the user's")
    base = ("animate", data, "--participant", "P01", "--task", "reach")
    code, _, err = cli(*base, "--out", existing)
    assert code == 2 and "--overwrite" in err and existing.read_bytes() == b"a video of the user's"
    code, _, err = cli(*base, "--out", tmp_path / "b.gif", "--views", "front,back")
    assert code == 2 and "--views: expected two of" in err
    code, _, err = cli(*base, "--out", tmp_path / "c.gif", "--methods", "qp_cwm:A=abc")
    assert code == 2 and "option 'A': expected a number" in err
    assert not (tmp_path / "b.gif").exists() and not (tmp_path / "c.gif").exists()


def test_fit_checks_its_output_before_reading_anything(
    data: Path, tmp_path: Path, cli: Cli, monkeypatch: pytest.MonkeyPatch
) -> None:
    import rhubm_qp.evaluate.training_data

    def no_reading(*a: object, **k: object) -> None:
        raise AssertionError("trials were read before --out was checked")

    monkeypatch.setattr(rhubm_qp.evaluate.training_data, "collect_training_trials", no_reading)
    existing = tmp_path / "prior.npz"
    existing.write_bytes(b"someone's prior")
    code, _, err = cli("fit", data, "--out", existing, "--quiet")
    assert code == 2 and "--overwrite" in err and existing.read_bytes() == b"someone's prior"
    code, _, err = cli("fit", data, "--out", tmp_path / "prior.txt", "--quiet")
    assert code == 2 and "expected a .npz file name" in err
    blocker = tmp_path / "file"
    blocker.write_text("")
    code, _, err = cli("fit", data, "--out", blocker / "sub" / "p.npz", "--quiet")
    assert code == 2 and "Traceback" not in err
    assert not (blocker.parent / "sub").exists()
