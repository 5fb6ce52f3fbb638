"""The main job: evaluation, its parallel and dask execution, the report and the CLI."""

from __future__ import annotations

import csv
import shutil

import numpy as np
import pytest

from rhubm_qp.cli import main
from rhubm_qp.evaluate import MethodSpec, evaluate, parse_methods, rms_per_joint
from rhubm_qp.exceptions import RhubmError
from rhubm_qp.report import write_report
from rhubm_qp.sample import sample_folder

FAST = dict(participants=["ADL003"], tasks=["forward_reach"])


def test_rms_per_joint_is_eq_6_21():
    q_meas = np.zeros((4, 10))
    q_sim = np.zeros((4, 10))
    q_sim[:, 2] = [1.0, -1.0, 1.0, -1.0]
    q_sim[3, 5] = 2.0
    rms = rms_per_joint(q_sim, q_meas)
    assert rms[2] == pytest.approx(1.0) and rms[5] == pytest.approx(1.0) and rms[0] == 0.0
    assert rms_per_joint(q_sim, q_meas, np.array([1, 1, 1, 0], bool))[5] == 0.0


def test_method_specs():
    specs = parse_methods("ln, qp_cwm:solver=osqp;A=2")
    assert [s.method for s in specs] == ["ln", "qp_cwm"]
    assert dict(specs[1].options) == {"solver": "osqp", "A": 2}
    assert specs[1].label == "qp_cwm[solver=osqp,A=2]"
    with pytest.raises(RhubmError, match="unknown method"):
        MethodSpec.parse("lm")
    with pytest.raises(RhubmError, match="twice"):
        parse_methods("ln,ln")


@pytest.fixture(scope="module")
def evaluation():
    return evaluate(sample_folder(), "ln,wln,wln_cwm,qp_cwm", **FAST)


def test_evaluation_of_the_bundled_trial(evaluation):
    (outcome,) = evaluation.outcomes
    assert outcome.ok, outcome.error
    for m in outcome.methods:
        assert m.rms_deg.shape == (10,) and np.all(np.isfinite(m.rms_deg))
        assert m.converged[~outcome.measured_flags].mean() > 0.95
    # the dissertation's central observation: LN moves the heavy torso more than WLN
    ln, wln = outcome.method("ln"), outcome.method("wln")
    torso_ln = np.nanmax(np.abs(ln.q[:, :3] - ln.q[0, :3]))
    torso_wln = np.nanmax(np.abs(wln.q[:, :3] - wln.q[0, :3]))
    assert torso_ln > 2 * torso_wln


def test_report_files(evaluation, tmp_path):
    summary = write_report(evaluation, tmp_path, animation_options={"dpi": 40, "max_frames": 3})
    text = summary.read_text()
    assert "Does wln_cwm beat ln?" in text and "Does qp_cwm beat wln_cwm?" in text
    with (tmp_path / "rms.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["participant", "task", "trial", "method", "joint", "rms_deg"]
    assert len(rows) == 4 * 10
    with (tmp_path / "fit.csv").open() as f:
        fit = list(csv.DictReader(f))
    assert list(fit[0]) == [
        "participant",
        "task",
        "trial",
        "elbow_median_mm",
        "wrist_median_mm",
        "hand_angle_median_deg",
        "flagged_frames",
        "frames",
    ]
    assert (tmp_path / "frames.csv").stat().st_size > 0
    assert sorted(p.name for p in (tmp_path / "figures").glob("*.png"))
    mot = sorted((tmp_path / "mot").glob("*.mot"))
    assert len(mot) == 10  # measured + 4 methods, Rajagopal and the chain's own coordinates
    from rhubm_qp.io import read_mot

    table = read_mot(mot[0])
    assert table.values.shape[1] == 10
    assert "Rajagopal" in table.header["comment"]
    own = read_mot(tmp_path / "mot" / "ADL003_forward_reach_1_ln_rhubm.mot")
    assert own.names == evaluation.joint_names
    (outcome,) = evaluation.outcomes
    finite = np.all(np.isfinite(outcome.method("ln").q), axis=1)
    np.testing.assert_allclose(own.values, outcome.method("ln").q[finite], atol=1e-9)
    assert (tmp_path / "model_ADL003.osim").read_text().startswith("<?xml")
    assert sorted(p.name for p in (tmp_path / "animations").iterdir()) == [
        "ADL003_forward_reach_1.mp4"
    ]
    assert "## Files to open" in text and "| pro_sup_r | 0..90 |" in text


def test_parallel_and_dask_give_identical_rms_csv(tmp_path):
    distributed = pytest.importorskip("distributed")
    kwargs = dict(participants=["ADL003"], methods="ln,qp_cwm")
    serial = evaluate(sample_folder(), jobs=1, **kwargs)
    parallel = evaluate(sample_folder(), jobs=2, **kwargs)
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        on_dask = evaluate(sample_folder(), scheduler=client, **kwargs)
    texts = []
    for name, ev in (("serial", serial), ("parallel", parallel), ("dask", on_dask)):
        write_report(ev, tmp_path / name, figures=False, mot=False)
        texts.append((tmp_path / name / "rms.csv").read_bytes())
    assert texts[0] == texts[1] == texts[2]


def test_a_failing_trial_is_reported_and_the_others_run(tmp_path):
    folder = tmp_path / "data"
    shutil.copytree(sample_folder(), folder)
    broken = folder / "ADL003" / "ADL003FR1.csv.gz"
    broken.write_bytes(broken.read_bytes()[:5000])  # cut mid-file
    out = tmp_path / "out"
    code = main(
        ["evaluate", str(folder), "--out", str(out), "--methods", "ln", "--quiet", "--no-figures"]
    )
    assert code == 1
    summary = (out / "summary.md").read_text()
    assert "Failed trials" in summary and "forward_reach" in summary
    assert "drink" in (out / "rms.csv").read_text()


def test_cli_bad_input_is_a_clear_error(tmp_path, capsys):
    assert main(["evaluate", str(tmp_path / "nowhere"), "--out", str(tmp_path / "o")]) == 2
    assert "not a folder" in capsys.readouterr().err
    assert (
        main(["evaluate", str(sample_folder()), "--out", str(tmp_path / "o"), "--methods", "foo"])
        == 2
    )
    assert "unknown method" in capsys.readouterr().err


@pytest.mark.parametrize("command", [[], ["demo"], ["evaluate"], ["track"], ["animate"]])
def test_cli_help(command, capsys):
    with pytest.raises(SystemExit) as info:
        main([*command, "--help"])
    assert info.value.code == 0
    assert "usage: rhubm-qp" in capsys.readouterr().out


def test_cli_track_writes_mot(tmp_path):
    out = tmp_path / "angles.mot"
    assert (
        main(
            [
                "track",
                str(sample_folder()),
                "--participant",
                "ADL003",
                "--task",
                "forward_reach",
                "--method",
                "ln",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    from rhubm_qp.io import read_mot

    assert read_mot(out).values.shape[1] == 10


def test_subject_limits_only_widen_the_table(model):
    from rhubm_qp.evaluate import subject_ranges

    rng = np.random.default_rng(3)
    inside = rng.uniform(model.lower + 0.1, model.upper - 0.1, size=(50, 10))
    same = subject_ranges(model, [inside], 0.0)
    np.testing.assert_array_equal(same.lower, model.lower)
    np.testing.assert_array_equal(same.upper, model.upper)
    beyond = inside.copy()
    beyond[0, 9] = model.lower[9] - 0.3  # a wrist deviation past the table's radial limit
    wider = subject_ranges(model, [beyond], 0.05)
    assert wider.lower[9] == pytest.approx(model.lower[9] - 0.35)
    np.testing.assert_array_equal(wider.upper, model.upper)
    assert subject_ranges(model, [], 0.05) is model.ranges


def test_evaluation_with_subject_limits_runs_leave_one_out():
    ev = evaluate(sample_folder(), "qp_wln", participants=["ADL003"], limits="subject")
    assert all(o.ok for o in ev.outcomes) and len(ev.outcomes) == 2
    with pytest.raises(RhubmError, match="limits"):
        evaluate(sample_folder(), "ln", limits="mine")


def _mot_folder(tmp_path, q, subjects="participant,height,mass\nP01,1.75,70\n"):
    from rhubm_qp.io import write_mot
    from rhubm_qp.model import JOINT_NAMES

    folder = tmp_path / "mot"
    folder.mkdir()
    (folder / "subjects.csv").write_text(subjects)
    write_mot(folder / "P01_reach_1.mot", np.arange(len(q)) / 100.0, q, list(JOINT_NAMES))
    return folder


def _smooth_q(model, n=60):
    t = np.linspace(0, 1, n)[:, None]
    return model.ranges.middle + 0.2 * np.sin(2 * np.pi * t) * (model.upper - model.lower) / 4


def test_mot_folder_gap_is_bridged_not_a_jump(tmp_path, model):
    from rhubm_qp.datasets import open_dataset

    q = _smooth_q(model)
    q[20:25] = np.nan
    trial = open_dataset(_mot_folder(tmp_path, q)).load("P01", "reach", 1)
    assert trial.flags[20:25].all() and not trial.flags[:20].any()
    step = np.linalg.norm(np.diff(trial.hand[:, :3, 3], axis=0), axis=1)
    assert step.max() < 0.05  # no jump to the hanging arm inside the gap


def test_up_front_errors_and_all_flagged_trials(tmp_path, model, capsys):
    folder = _mot_folder(tmp_path, np.full((10, 10), np.nan))
    ev = evaluate(folder, "ln")
    (outcome,) = ev.outcomes
    assert not outcome.ok and "no reliable measured frame" in outcome.error
    for bad in (
        ["--methods", "ln:A=2"],
        ["--methods", "qp_cwm:solver=nope"],
        ["--tol-mm", "-1"],
        ["--jobs", "0"],
    ):
        code = main(["evaluate", str(folder), "--out", str(tmp_path / "o"), "--quiet", *bad])
        assert code == 2, bad
        assert "error" in capsys.readouterr().err
    assert main(["evaluate", str(folder), "--out", "/proc/rhubm-out", "--quiet"]) == 2
    assert "cannot write" in capsys.readouterr().err
