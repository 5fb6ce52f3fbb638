"""The main job: evaluation, its parallel and dask execution, the report and the CLI."""

from __future__ import annotations

import csv
import shutil

import numpy as np
import pytest
from rhubm_testing import UE_ADL, require_data

from rhubm_qp.cli import main
from rhubm_qp.datasets.sample import sample_folder
from rhubm_qp.evaluate import MethodSpec, evaluate, parse_methods, rms_per_joint
from rhubm_qp.evaluate.report import write_report
from rhubm_qp.exceptions import RhubmError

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
        assert m.flags[~outcome.measured_flags].mean() < 0.05
    # the dissertation's central observation: LN moves the heavy torso more than WLN
    ln, wln = outcome.method("ln"), outcome.method("wln")
    torso_ln = np.nanmax(np.abs(ln.q[:, :3] - ln.q[0, :3]))
    torso_wln = np.nanmax(np.abs(wln.q[:, :3] - wln.q[0, :3]))
    assert torso_ln > 2 * torso_wln


def test_report_files(evaluation, tmp_path):
    summary = write_report(
        evaluation, tmp_path, animations="first", animation_options={"dpi": 40, "max_frames": 3}
    )
    text = summary.read_text()
    assert "Does wln_cwm beat ln?" in text and "Does qp_cwm beat wln_cwm?" in text
    with (tmp_path / "rms.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == [
        "participant",
        "side",
        "task",
        "trial",
        "method",
        "joint",
        "rms_deg",
        "training_data",
        "included",
    ]
    assert len(rows) == 4 * 10 and {(r["side"], r["included"]) for r in rows} == {("R", "1")}
    with (tmp_path / "fit.csv").open() as f:
        fit = list(csv.DictReader(f))
    assert list(fit[0]) == [
        "participant",
        "side",
        "task",
        "trial",
        "elbow_median_mm",
        "wrist_median_mm",
        "shoulder_median_mm",
        "hand_angle_median_deg",
        "flagged_frames",
        "frames",
        "included",
    ]
    assert fit[0]["side"] == "R" and float(fit[0]["shoulder_median_mm"]) < 30.0
    frames_header = (tmp_path / "frames.csv").read_text().splitlines()[0]
    assert frames_header.startswith("participant,side,task,trial,method,frame")
    (outcome,) = evaluation.outcomes
    assert f"1 trial ({outcome.scored_frames} scored frames) counts in the means" in text
    assert (tmp_path / "frames.csv").stat().st_size > 0
    assert sorted(p.name for p in (tmp_path / "figures").glob("*.png"))
    mot = sorted((tmp_path / "mot").glob("*.mot"))
    assert len(mot) == 10  # measured + 4 methods, Rajagopal and the chain's own coordinates
    from rhubm_qp.datasets.io import read_mot

    table = read_mot(mot[0])
    assert table.values.shape[1] == 10
    assert "Rajagopal" in table.header["comment"]
    own = read_mot(tmp_path / "mot" / "ADL003_forward_reach_1_R_ln_rhubm.mot")
    assert own.names == evaluation.joint_names
    (outcome,) = evaluation.outcomes
    finite = np.all(np.isfinite(outcome.method("ln").q), axis=1)
    np.testing.assert_allclose(own.values, outcome.method("ln").q[finite], atol=1e-9)
    assert (tmp_path / "model_ADL003.osim").read_text().startswith("<?xml")
    assert sorted(p.name for p in (tmp_path / "animations").iterdir()) == [
        "ADL003_forward_reach_1_R.mp4"
    ]
    assert "## Files to open" in text and "| pro_sup_r | 0..90 |" in text


def test_figure_levels(evaluation, tmp_path):
    from rhubm_qp.evaluate.report.writers import figure_policy

    write_report(evaluation, tmp_path / "none", figures="none")
    models = ["model.xml", "model_ADL003.osim", "model_ADL003.xml"]
    assert sorted(p.name for p in (tmp_path / "none").iterdir()) == [
        "fit.csv",
        "frames.csv",
        "measures.csv",
        *models,
        "rms.csv",
        "summary.md",
    ]  # the chain it scored, for OpenSim and MuJoCo, is in every report
    text = (tmp_path / "none" / "summary.md").read_text()
    assert "`mot/ADL003" not in text.split("## Files\n", 1)[1]  # no .mot file listed
    small = {"dpi": 40, "max_frames": 2}
    write_report(evaluation, tmp_path / "all", figures="all", animation_options=small)
    assert sorted(p.name for p in (tmp_path / "all" / "figures").iterdir()) == [
        "rms_forward_reach.png",
        "trajectories_ADL003_forward_reach_1_R.png",
    ]
    assert len(list((tmp_path / "all" / "mot").glob("*.mot"))) == 10
    assert figure_policy(False).rms is False and figure_policy(False).mot is True  # the old flag
    assert figure_policy("summary").animations == "none"
    assert figure_policy("summary", animations="first").animations == "first"
    with pytest.raises(RhubmError, match="figures"):
        figure_policy("some")
    with pytest.raises(RhubmError, match="animations"):
        figure_policy("all", animations="many")


def test_parallel_and_dask_give_identical_results_and_reports(tmp_path):
    """Trials scheduled one by one on 2 processes or on dask, measured afresh, from a cold or
    a warm cache: the same tables byte for byte, and the report files rendered on the workers
    (written there, or sent back as bytes by dask) are those rendered in this process."""
    distributed = pytest.importorskip("distributed")
    from rhubm_qp._plumbing.parallel import Workers

    cache = tmp_path / "cache"
    kwargs = dict(participants=["ADL003"], methods="ln,qp_cwm")
    report = dict(figures="summary")
    serial = evaluate(sample_folder(), jobs=1, cache=False, **kwargs)
    with Workers(2) as workers:
        parallel = evaluate(sample_folder(), workers=workers, cache=cache, **kwargs)  # cold
        write_report(parallel, tmp_path / "parallel", workers=workers, **report)
    assert len(list(cache.glob("*.npz"))) == 2
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        on_dask = evaluate(sample_folder(), scheduler=client, cache=cache, **kwargs)  # warm
        write_report(on_dask, tmp_path / "dask", scheduler=client, **report)
    write_report(serial, tmp_path / "serial", **report)
    names = sorted(
        p.relative_to(tmp_path / "serial").as_posix()
        for p in (tmp_path / "serial").rglob("*")
        if p.is_file() and p.name != "summary.md"
    )
    assert (
        "figures/trajectories_ADL003_drink_1_R.png" in names
        and "mot/ADL003_drink_1_R_ln.mot" in names
    )
    for name in names:
        texts = [(tmp_path / run / name).read_bytes() for run in ("serial", "parallel", "dask")]
        assert texts[0] == texts[1] == texts[2], name


def test_progress_moves_per_trial(monkeypatch):
    from rhubm_qp._plumbing.parallel import Workers

    handed: list[int] = []
    start = Workers.start

    def spy(self, worker, jobs_list, *args):
        handed.append(len(list(jobs_list)))
        return start(self, worker, jobs_list, *args)

    monkeypatch.setattr(Workers, "start", spy)
    seen = []
    ev = evaluate(sample_folder(), "ln", progress=lambda done, total, o: seen.append((done, total)))
    assert handed == [2] and seen == [(1, 2), (2, 2)] and len(ev.outcomes) == 2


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


def test_cli_track_takes_the_side(tmp_path, capsys):
    require_data(UE_ADL / "ADL003")
    out = tmp_path / "left.csv"
    args = ["track", str(UE_ADL), "--participant", "ADL003", "--task", "forward_reach"]
    assert main([*args, "--method", "ln", "--side", "L", "--out", str(out)]) == 0
    assert "(L) with ln" in capsys.readouterr().out
    assert np.loadtxt(out, delimiter=",", skiprows=1).shape[1] == 11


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
    from rhubm_qp.datasets.io import read_mot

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


def _mot_folder(tmp_path, q, subjects="participant,height,mass\nP01,1.75,70\n", more=()):
    from rhubm_qp.body.model import JOINT_NAMES
    from rhubm_qp.datasets.io import write_mot

    folder = tmp_path / "mot"
    folder.mkdir()
    (folder / "subjects.csv").write_text(subjects)
    for k, qk in enumerate([q, *more], start=1):
        write_mot(folder / f"P01_reach_{k}.mot", np.arange(len(qk)) / 100.0, qk, list(JOINT_NAMES))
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


def test_a_trial_with_few_reliable_frames_is_run_marked_and_left_out_of_every_mean(tmp_path, model):
    good = _smooth_q(model)
    poor = _smooth_q(model) + 0.05
    poor[10:25] = np.nan  # 15 of 60 frames unreliable: 75 % reliable, below the 80 % share
    folder = _mot_folder(tmp_path, good, more=[poor])
    ev = evaluate(folder, "ln")
    assert [o.ok for o in ev.outcomes] == [True, True]
    kept, left = ev.outcomes
    assert ev.included(kept) and not ev.included(left) and ev.excluded == [left]
    assert left.reliable_share == pytest.approx(0.75)
    assert "45 of 60 measured frames reliable (75% < 80%)" in ev.exclusion_reason(left)
    # every mean is the good trial's alone, and says so
    table = ev.table("reach")["ln"]
    assert (table.trials, table.frames) == (1, 60)
    np.testing.assert_array_equal(table.mean, kept.method("ln").rms_deg)
    # a lower share lets it in: both trials, their frames summed
    both = evaluate(folder, "ln", min_reliable=0.7).table("reach")["ln"]
    assert (both.trials, both.frames) == (2, 60 + 45)
    out = tmp_path / "out"
    assert (
        main(
            [
                "evaluate",
                str(folder),
                "--out",
                str(out),
                "--methods",
                "ln",
                "--quiet",
                "--no-figures",
            ]
        )
        == 0
    )
    with (out / "rms.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert {(r["trial"], r["included"]) for r in rows} == {("1", "1"), ("2", "0")}
    assert len(rows) == 20  # the left-out trial is marked, not deleted
    text = (out / "summary.md").read_text()
    assert "## Trials left out of the means" in text
    assert "- P01 reach #2 (R): 45 of 60 measured frames reliable (75% < 80%)" in text
    assert "| reach | right arm | 1 | 60 |" in text
    with pytest.raises(RhubmError, match="min_reliable"):
        evaluate(folder, "ln", min_reliable=1.5)
    with pytest.raises(RhubmError, match="no L trials"):
        evaluate(folder, "ln", sides="L")
    with pytest.raises(RhubmError, match="sides"):
        evaluate(folder, "ln", sides="X")


def test_both_arms_by_default_with_a_side_column_and_tables_per_side(tmp_path):
    from rhubm_qp.datasets import UEADL

    require_data(UE_ADL / "ADL003")
    assert UEADL(UE_ADL).sides == ("R", "L")
    adl003 = ["--methods", "ln", "--quiet", "--participants", "ADL003", "--no-figures"]
    adl003 += ["--tasks", "forward_reach"]
    out = tmp_path / "both"
    code = main(["evaluate", str(UE_ADL), "--out", str(out), *adl003])
    assert code == 0
    with (out / "rms.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert sorted({(r["side"], r["trial"]) for r in rows}) == [
        ("L", "1"),
        ("L", "2"),
        ("R", "1"),
        ("R", "2"),
    ]
    with (out / "fit.csv").open() as f:
        fit = {(r["side"], r["trial"]): r for r in csv.DictReader(f)}
    assert len(fit) == 4 and all(float(r["elbow_median_mm"]) < 30 for r in fit.values())
    frames = (out / "frames.csv").read_text()
    assert ",L,forward_reach," in frames and ",R,forward_reach," in frames
    with (out / "frames.csv").open() as f:
        per_trial: dict[tuple[str, str], list[tuple[int, int]]] = {}
        for r in csv.DictReader(f):
            per_trial.setdefault((r["side"], r["trial"]), []).append(
                (int(r["measured_flag"]), int(r["flagged"]))
            )
    for key, flags in per_trial.items():  # flag shares bounded, per arm and trial
        measured, tracked = np.array(flags).mean(axis=0)
        assert measured <= 0.01 and tracked < 0.05, (key, measured, tracked)
    text = (out / "summary.md").read_text()
    for heading in ("### both arms: 4 trials", "### right arm: 2 trials", "### left arm: 2 trials"):
        assert heading in text
    assert "| forward_reach | left arm | 2 |" in text
    mot = sorted(p.name for p in (out / "mot").glob("*.mot"))
    assert "ADL003_forward_reach_1_L_ln.mot" in mot and "ADL003_forward_reach_1_R_ln.mot" in mot
    one = tmp_path / "left"
    assert main(["evaluate", str(UE_ADL), "--out", str(one), *adl003, "--sides", "L"]) == 0
    assert "right arm" not in (one / "summary.md").read_text().split("## Marker fit")[0]
    # the left arm's rows are the same numbers whichever way it was asked for
    left = [r for r in rows if r["side"] == "L"]
    with (one / "rms.csv").open() as f:
        assert list(csv.DictReader(f)) == left


def test_path_options_reach_the_workers_as_absolute_paths(tmp_path, monkeypatch):
    """A dask worker runs in a folder of its own: a method's relative ``schedules=`` or
    ``prior=`` must travel as the absolute path it names here (labels unchanged)."""
    from rhubm_qp.evaluate import MethodSpec
    from rhubm_qp.evaluate.run import _absolute_paths

    monkeypatch.chdir(tmp_path)
    spec = MethodSpec("mine", "qp_human", (("prior", "priors/p.npz"), ("alpha", 0.2)))
    moved = _absolute_paths(spec)
    assert moved.label == "mine" and moved.method == "qp_human"
    assert moved.options == (("prior", str(tmp_path / "priors" / "p.npz")), ("alpha", 0.2))
    fixed = MethodSpec("w", "wln_cwm", (("schedules", str(tmp_path / "s")),))
    assert _absolute_paths(fixed) is fixed  # already absolute: the same spec
