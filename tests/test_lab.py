"""Issue 24: marker sets as TOML files, the lab layout (TRC/C3D, any task), ``rhubm-qp convert``
and ``rhubm-qp markerset check``, on the real data (one participant, ADL001).

The answers are independent of the new code: the UE ADL reader's own measurement and report
(``evaluate ../shared/data/ue_adl``), the former Python marker sets written out here by hand,
and the files' own contents."""

from __future__ import annotations

import re
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from rhubm_testing import BOXLIFT, UE_ADL, require_data

from rhubm_qp.cli import main
from rhubm_qp.datasets import UEADL, open_dataset
from rhubm_qp.datasets.io import read_c3d, read_markers, read_trc, read_vicon_csv
from rhubm_qp.datasets.io.marker_writers import write_c3d, write_trc
from rhubm_qp.datasets.lab import LabDataset, read_participants
from rhubm_qp.datasets.lab.convert import convert_ue_adl
from rhubm_qp.datasets.mocap import BOX_LIFTING, ue_adl_markerset
from rhubm_qp.datasets.mocap.markersets import (
    SHIPPED_DIR,
    load_markersets,
    markerset_toml,
    read_markerset_file,
)
from rhubm_qp.exceptions import DataFormatError, MarkerSetError

PID = "ADL001"
ALL_METHODS = "ln,wln,wln_cwm,qp,qp_wln,qp_cwm,qp_human,wln_human,lookup"


# ------------------------------------------------------------------------- the marker-set files
def test_the_shipped_ue_adl_sets_are_the_former_python_sets():
    """The names as the former ue_adl_markerset() built them, written out here by hand."""
    for side, other in (("R", "L"), ("L", "R")):
        ms = ue_adl_markerset(side)
        four = lambda stem, s=side: tuple(f"{s}{stem}{k}" for k in (1, 2, 3, 4))  # noqa: E731
        assert dict(ms.clusters) == {
            "thorax": ("STRN", *four("SHO", other)),
            "acromion": four("SHO"),
            "humerus": four("UAR"),
            "forearm": four("LAR"),
            "hand": four("HAN"),
        }
        assert list(ms.landmarks.items()) == [
            ("sternum", "STRN"),
            ("greater_tubercle", f"{side}GTH"),
            ("lateral_epicondyle", f"{side}LEP"),
            ("medial_epicondyle", f"{side}MEP"),
            ("radial_styloid", f"{side}SPR"),
            ("ulnar_styloid", f"{side}SPU"),
            ("metacarpal", f"{side}FB"),
            ("thumb", f"{side}THUM"),
            ("fingertip", f"{side}FTP"),
        ]
        assert ms.static_only == {
            "greater_tubercle",
            "lateral_epicondyle",
            "medial_epicondyle",
            "radial_styloid",
            "ulnar_styloid",
        }
        assert ms.acromion == four("SHO") and ms.contralateral_acromion == four("SHO", other)
        assert ms.name == f"ue_adl_{side}" and ms.side == side
        # written out in full: every name of the set is a literal string of its file
        text = (SHIPPED_DIR / f"ue_adl_{side}.toml").read_text()
        assert "{" not in text and all(f'"{n}"' in text for n in ms.static_markers)


def test_the_shipped_box_lifting_set_is_the_former_one():
    assert BOX_LIFTING.pelvis == ("ASISl", "ASISr", "PSISl", "PSISr")
    assert BOX_LIFTING.thorax == ("STER", "XIPH", "T1", "T10")
    assert BOX_LIFTING.epicondyles == ("EPICl", "EPICm")
    assert BOX_LIFTING.styloids == ("STYLr", "STYLu")
    assert BOX_LIFTING.hand == ("WRIST", "INDEX", "LASTC")
    assert BOX_LIFTING.acromion == ("ACRO_tip", "SCAP_AA", "SCAP_CP", "CLAV_AC")
    assert BOX_LIFTING.humerus == ("DELT", "ARMl", "ARMm", "ARMp_up", "ARMp_do", "EPICl", "EPICm")


@pytest.mark.parametrize(
    "name", ["ue_adl_R", "ue_adl_L", "pyomeca_boxlifting", "isb_wu2005_R", "isb_wu2005_L"]
)
def test_every_shipped_file_reads_and_writes_back_to_equal_sets(tmp_path, name):
    sets = read_markerset_file(SHIPPED_DIR / f"{name}.toml")
    (tmp_path / "m.toml").write_text(markerset_toml(sets, name))
    back = read_markerset_file(tmp_path / "m.toml")
    assert set(back) == set(sets)
    for side, ms in sets.items():
        assert replace(back[side], name=ms.name) == ms


def test_a_shipped_name_without_its_side_gives_both_arms():
    both = load_markersets("isb_wu2005")
    assert set(both) == {"R", "L"} and both["L"].epicondyles == ("LEL", "LEM")


BAD = [
    ('schema = 2\nname = "x"\nfamily = "clusters"\nside = "R"\n', "schema", "expected 1"),
    ('schema = 1\nname = "x"\nfamily = "cluster"\nside = "R"\n', "family", "'clusters'"),
    ('schema = 1\nname = "x"\nfamily = "clusters"\nside = "X"\n', "side", "expected 'R' or 'L'"),
    ("schema = 1\n[clusters\n", None, "not valid TOML"),
]


@pytest.mark.parametrize(
    ("old", "new", "key", "expected"),
    [
        (
            'hand = ["RHAN1", "RHAN2", "RHAN3", "RHAN4"]',
            'hand = ["RHAN1", "RHAN2"]',
            "clusters.hand",
            "at least 3",
        ),
        (
            'hand = ["RHAN1", "RHAN2", "RHAN3", "RHAN4"]',
            'hand = ["RHAN1", "RHAN1", "RHAN3"]',
            "clusters.hand",
            "twice: RHAN1",
        ),
        ('metacarpal = "RFB"\n', "", "landmarks.metacarpal", "missing"),
        ('thumb = "RTHUM"', 'thumbs = "RTHUM"', "landmarks.thumbs", "unknown key"),
        ('fingertip = "RFTP"', "fingertip = 3", "landmarks.fingertip", "expected a marker name"),
        (
            'static_only = ["greater_tubercle"',
            'static_only = ["tubercle"',
            "static_only",
            "'tubercle' is no role",
        ),
        (
            'contralateral_acromion = ["LSHO1"',
            'contralateral_acromion = ["RSHO1"',
            "contralateral_acromion",
            "not in clusters.thorax",
        ),
    ],
)
def test_a_bad_file_names_itself_the_key_and_what_was_expected(tmp_path, old, new, key, expected):
    text = (SHIPPED_DIR / "ue_adl_R.toml").read_text()
    assert old in text
    path = tmp_path / "mine.toml"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(MarkerSetError) as err:
        read_markerset_file(path)
    assert str(path) in str(err.value) and f"key '{key}'" in str(err.value)
    assert expected in str(err.value)


@pytest.mark.parametrize(("text", "key", "expected"), BAD)
def test_a_bad_header_names_the_key(tmp_path, text, key, expected):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(MarkerSetError, match=re.escape(expected)) as err:
        read_markerset_file(path)
    assert str(path) in str(err.value)
    if key:
        assert f"key '{key}'" in str(err.value)


def test_an_unknown_shipped_name_lists_the_shipped_ones():
    with pytest.raises(MarkerSetError, match="shipped: isb_wu2005_L, isb_wu2005_R"):
        load_markersets("vicon_plug_in_gait")


# ------------------------------------------------------------------------------ writers, layout
def test_trc_reads_back_bit_for_bit_and_c3d_to_float32(tmp_path):
    src = read_vicon_csv(require_data(UE_ADL / PID) / f"{PID}_static.csv.gz")
    a = read_trc(write_trc(tmp_path / "s.trc", src))
    b = read_c3d(write_c3d(tmp_path / "s.c3d", src))
    for back in (a, b):
        assert back.full_names == src.full_names and back.rate == src.rate
        assert np.array_equal(back.frames, src.frames) and np.array_equal(back.time, src.time)
        assert np.array_equal(back.gaps, src.gaps)
    assert np.array_equal(a.positions, src.positions, equal_nan=True) and a.units == "m"
    # float32 in mm: half an ulp of the largest coordinate, in metres
    bound = 0.5 * np.spacing(np.float32(np.nanmax(np.abs(src.positions)) * 1000)) / 1000
    assert 0 < np.nanmax(np.abs(b.positions - src.positions)) <= bound and b.units == "mm"


def test_c3d_gaps_are_written_as_the_formats_negative_residual(tmp_path):
    src = read_vicon_csv(require_data(UE_ADL / PID) / f"{PID}DR1.csv.gz")
    pos = np.array(src.positions)
    pos[10:20, 3] = np.nan
    holed = replace(src, positions=pos, gaps=~np.isfinite(pos).all(axis=-1))
    back = read_c3d(write_c3d(tmp_path / "g.c3d", holed))
    assert np.array_equal(back.gaps, holed.gaps) and back.gaps[10:20, 3].all()


def test_participants_csv_is_checked(tmp_path):
    path = tmp_path / "participants.csv"
    path.write_text("participant,height_m,mass_kg\nP1,1.7,70\nP2,,\n")
    rows = read_participants(path)
    assert rows["P1"]["height_m"] == 1.7 and rows["P2"]["mass_kg"] is None
    path.write_text("participant,height_m,mass_kg\nP1,1.7,-70\n")
    with pytest.raises(DataFormatError, match=r"line 2: mass_kg of P1 is '-70'"):
        read_participants(path)
    path.write_text("participant,height\nP1,1.7\n")
    with pytest.raises(DataFormatError, match="height_m, mass_kg missing"):
        read_participants(path)


@pytest.fixture(scope="module")
def lab(tmp_path_factory) -> Path:
    """ADL001 converted to TRC (the CLI's own function; all trials: SCoRE pools them)."""
    out = tmp_path_factory.mktemp("lab") / "LAB"
    convert_ue_adl(require_data(UE_ADL), out, "trc", [PID])
    return out


def test_convert_writes_the_layout(lab):
    names = sorted(p.name for p in (lab / PID).iterdir())
    assert f"{PID}_static.trc" in names and f"{PID}_cup_to_mouth_R_1.trc" not in names
    assert len(names) == 1 + len(list((UE_ADL / PID).glob(f"{PID}[ACDF][RL][0-9].csv.gz")))
    rows = read_participants(lab / "participants.csv")
    # ADLinfo.xlsx: ADL001 1.702 m, 96 kg, right upper arm 325 mm, left forearm 235 mm
    assert rows[PID] == {
        "height_m": 1.702,
        "mass_kg": 96.0,
        "upper_arm_R_m": 0.325,
        "forearm_R_m": 0.255,
        "upper_arm_L_m": 0.325,
        "forearm_L_m": 0.235,
    }
    sets = read_markerset_file(lab / "markerset.toml")
    assert sets == {"R": ue_adl_markerset("R"), "L": ue_adl_markerset("L")}
    assert isinstance(open_dataset(lab), LabDataset)


def test_a_converted_trial_measures_the_same_angles_bit_for_bit(lab):
    ours = LabDataset(lab).load(PID, "drink", 1, "L")
    theirs = UEADL(UE_ADL).load(PID, "drink", 1, "L")
    assert np.array_equal(ours.q, theirs.q, equal_nan=True)
    assert np.array_equal(ours.flags, theirs.flags)
    assert ours.subject == theirs.subject
    # where the height and mass came from: the lab's table, not ADLinfo
    sources, theirs_sources = ours.metadata["subject_sources"], theirs.metadata["subject_sources"]
    assert sources["height"] == sources["mass"] == "participants.csv"
    assert theirs_sources["height"] == theirs_sources["mass"] == "ADLinfo"
    assert sources["upper_arm"] == theirs_sources["upper_arm"] == "static"


# ---------------------------------------------------------------------- renaming, mixed formats
def _renamed_copy(lab: Path, out: Path) -> dict[str, str]:
    """``lab`` with every marker renamed (files and markerset.toml, by text), the static and
    every other trial as C3D, the rest as TRC."""
    out.mkdir()
    (out / PID).mkdir()
    text = (lab / "markerset.toml").read_text()
    names = sorted(set(re.findall(r'"([A-Z][A-Z0-9]+)"', text)))
    mapping = {n: f"Renamed_{k:02d}_{n[::-1].lower()}_x" for k, n in enumerate(names)}
    renamed = re.sub(r'"([A-Z][A-Z0-9]+)"', lambda m: f'"{mapping[m[1]]}"', text)
    (out / "markerset.toml").write_text(renamed)
    shutil.copy(lab / "participants.csv", out / "participants.csv")
    for k, f in enumerate(sorted((lab / PID).iterdir())):
        trial = read_markers(f)
        new = replace(trial, names=tuple(mapping.get(n, f"Other_{n}") for n in trial.names))
        as_c3d = "static" in f.name or k % 2 == 0
        (write_c3d if as_c3d else write_trc)(
            (out / PID / f.name).with_suffix(".c3d" if as_c3d else ".trc"), new
        )
    return mapping


def test_no_code_path_reads_a_markers_name(lab, tmp_path):
    """Renamed markers, TRC and C3D mixed: the same angles (to the C3D float32)."""
    mapping = _renamed_copy(lab, tmp_path / "RENAMED")
    assert (
        "RSHO1" in mapping and "RSHO1" not in (tmp_path / "RENAMED" / "markerset.toml").read_text()
    )
    theirs = UEADL(UE_ADL).load(PID, "reach_across", 1, "R")
    dataset = open_dataset(tmp_path / "RENAMED")
    assert dataset.trial_files([PID], ["reach_across"], "R")[0].path.suffix == ".c3d"
    ours = dataset.load(PID, "reach_across", 1, "R")
    assert np.array_equal(ours.flags, theirs.flags)
    # float32 coordinates (about 1e-8 m) move the measured angles by about 1e-6 deg
    assert np.nanmax(np.abs(np.rad2deg(ours.q - theirs.q))) < 1e-5


# ------------------------------------------------------------------------- the commands, end to end
def _evaluate(folder: Path, out: Path, *extra: str) -> int:
    return main(
        [
            "evaluate",
            str(folder),
            "--out",
            str(out),
            "--no-cache",
            "--figures",
            "none",
            "--quiet",
            *extra,
        ]
    )


@pytest.mark.slow
def test_evaluate_lab_gives_the_rms_csv_of_evaluate_data(lab, tmp_path):
    """Both arms, every method: the same bytes (TRC), and the renamed TRC/C3D mix within the
    rounding of rms.csv's last digit (the float32 coordinates: see docs/lab_data.md)."""
    args = ("--participants", PID, "--tasks", "drink", "--methods", ALL_METHODS)
    assert _evaluate(UE_ADL, tmp_path / "data", *args) == 0
    assert _evaluate(lab, tmp_path / "lab", *args) == 0
    reference = (tmp_path / "data" / "rms.csv").read_bytes()
    assert (tmp_path / "lab" / "rms.csv").read_bytes() == reference
    assert {"R", "L"} <= {line.split(b",")[1].decode() for line in reference.splitlines()[1:]}
    _renamed_copy(lab, tmp_path / "RENAMED")
    assert _evaluate(tmp_path / "RENAMED", tmp_path / "renamed", *args) == 0
    got = (tmp_path / "renamed" / "rms.csv").read_text().splitlines()
    want = reference.decode().splitlines()
    assert len(got) == len(want) and got[0] == want[0]
    worst = 0.0
    for g, w in zip(got[1:], want[1:], strict=True):
        g_cells, w_cells = g.split(","), w.split(",")
        assert g_cells[:6] == w_cells[:6] and g_cells[7:] == w_cells[7:]
        worst = max(worst, abs(float(g_cells[6]) - float(w_cells[6])))
    assert worst <= 1.0001e-6  # at most one unit of the sixth decimal


def test_a_new_task_name_runs_end_to_end_with_the_defaults_noted(lab, tmp_path, capsys):
    data = tmp_path / "LAB"
    data.mkdir()
    (data / PID).mkdir()
    shutil.copy(lab / "markerset.toml", data)
    shutil.copy(lab / "participants.csv", data)
    for f in (lab / PID).iterdir():
        shutil.copy(f, data / PID / f.name.replace("_drink_", "_cup_to_mouth_"))
    code = _evaluate(
        data, tmp_path / "out", "--tasks", "cup_to_mouth", "--sides", "R", "--methods", "ln"
    )
    assert code == 0
    rms = (tmp_path / "out" / "rms.csv").read_text()
    assert f"{PID},R,cup_to_mouth,1,ln," in rms and f"{PID},R,cup_to_mouth,2,ln," in rms
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert (
        "task 'cup_to_mouth' has no phase schedule (none shipped): ln tracked with the defaults"
        in summary
    )


def _damaged_copy(lab: Path, out: Path) -> None:
    """``lab`` with RUAR3 and RFTP gone from drink R2 and LLEP from the static trial."""
    shutil.copytree(lab, out)
    for name, gone in (
        (f"{PID}_drink_R_2.trc", {"RUAR3", "RFTP"}),
        (f"{PID}_static.trc", {"LLEP"}),
    ):
        trial = read_trc(out / PID / name)
        write_trc(out / PID / name, trial.select([n for n in trial.names if n not in gone]))


def test_markerset_check_names_each_missing_marker_with_its_file(lab, tmp_path, capsys):
    _damaged_copy(lab, tmp_path / "DAMAGED")
    assert main(["markerset", "check", str(tmp_path / "DAMAGED")]) == 1
    lines = capsys.readouterr().out.splitlines()
    by_file = {line.split(": ")[0].split()[-1]: line for line in lines if ": " in line}
    damaged = by_file[f"{PID}/{PID}_drink_R_2.trc"]
    assert damaged.startswith("MISS") and "missing 2: RUAR3, RFTP" in damaged
    static = [line for f, line in by_file.items() if f.endswith("_static.trc")]
    assert any("missing 1: LLEP" in line for line in static)  # the left arm's static check
    assert by_file[f"{PID}/{PID}_drink_R_1.trc"].startswith("ok") and "units m" in damaged
    assert "at 100 Hz" in damaged
    assert lines[-1].endswith("do not (listed MISS/FAIL above)")
    # the undamaged folder: every file complete, exit 0
    assert main(["markerset", "check", str(lab)]) == 0


def test_a_missing_marker_fails_that_trial_alone(lab, tmp_path, capsys):
    _damaged_copy(lab, tmp_path / "DAMAGED")
    code = _evaluate(
        tmp_path / "DAMAGED",
        tmp_path / "out",
        "--tasks",
        "drink",
        "--sides",
        "R",
        "--methods",
        "ln",
    )
    assert code == 1
    err = capsys.readouterr().err
    failed = [line for line in err.splitlines() if "failed" in line]
    assert len(failed) == 1 and f"{PID}_drink_R_2.trc" in failed[0]
    assert "RUAR3, RFTP" in failed[0]
    assert f"{PID},R,drink,1,ln," in (tmp_path / "out" / "rms.csv").read_text()


def test_markerset_option_replaces_the_folders_file(lab, tmp_path, capsys):
    data = tmp_path / "NOSET"
    shutil.copytree(lab, data)
    (data / "markerset.toml").unlink()
    assert main(["markerset", "check", str(data)]) == 2
    assert "no markerset.toml" in capsys.readouterr().err
    assert main(["markerset", "check", str(data), "--markerset", "ue_adl"]) == 0
    assert main(["markerset", "check", str(data), "--markerset", "nope"]) == 2
    # any command: --markerset reaches the data set (and its workers), and is gone after
    import os

    from rhubm_qp.datasets.registry import MARKERSET_ENV

    assert (
        _evaluate(
            data,
            tmp_path / "out",
            "--markerset",
            "ue_adl",
            "--tasks",
            "drink",
            "--sides",
            "R",
            "--methods",
            "ln",
        )
        == 0
    )
    assert "drink,1,ln," in (tmp_path / "out" / "rms.csv").read_text()
    assert MARKERSET_ENV not in os.environ
    assert _evaluate(data, tmp_path / "out2", "--markerset", "nope.toml") == 2
    assert "nope.toml: no such marker-set file" in capsys.readouterr().err


@pytest.mark.slow
def test_box_lifting_runs_through_evaluate_from_the_lab_layout(tmp_path, capsys):
    require_data(BOXLIFT)
    assert main(["convert", "box_lifting", str(BOXLIFT), "--out", str(tmp_path / "BOX")]) == 0
    assert (tmp_path / "BOX" / "P01" / "P01_box_lifting_R_1.c3d").is_file()
    assert _evaluate(tmp_path / "BOX", tmp_path / "out", "--methods", "ln") == 0
    rms = (tmp_path / "out" / "rms.csv").read_text()
    assert "P01,R,box_lifting,1,ln,elbow_flexion," in rms
    # the angles it scored are those of load_box_lifting (the former path)
    from rhubm_qp.datasets import load_box_lifting

    ours = open_dataset(tmp_path / "BOX").load("P01", "box_lifting", 1, "R")
    assert np.array_equal(ours.q, load_box_lifting(BOXLIFT).q)


def test_the_readme_and_docs_examples_are_the_shipped_sets():
    """The README's full example and the docs' ISB template parse to the shipped sets."""
    from rhubm_qp.datasets.mocap.markersets import parse_markerset

    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    root = Path(__file__).resolve().parents[1]
    for page, name in (("README.md", "ue_adl_R"), ("docs/lab_data.md", "isb_wu2005_R")):
        text = (root / page).read_text()
        block = re.search(r"^```toml\n(.*?)^```", text, re.DOTALL | re.MULTILINE)
        assert block is not None
        assert parse_markerset(tomllib.loads(block[1]), page) == read_markerset_file(
            SHIPPED_DIR / f"{name}.toml"
        )


def test_markerset_argument_and_variable_open_a_folder_without_its_file(lab, tmp_path, monkeypatch):
    from rhubm_qp.datasets.registry import MARKERSET_ENV

    data = tmp_path / "NOSET"
    shutil.copytree(lab, data)
    (data / "markerset.toml").unlink()
    assert open_dataset(data, markerset="ue_adl").markersets == load_markersets("ue_adl")
    monkeypatch.setenv(MARKERSET_ENV, f"{SHIPPED_DIR / 'ue_adl_R.toml'},ue_adl_L")
    assert set(open_dataset(data).markersets) == {"R", "L"}


@pytest.mark.slow
def test_a_left_anatomical_arm_is_the_mirrored_right_one(tmp_path):
    """The box-lifting trial mirrored through x = 0 is a left-arm recording (its ASISr now on
    the subject's left): read as side L it measures the right arm's angles exactly."""
    trial = read_c3d(require_data(BOXLIFT) / "markers_analogs.c3d")
    pos = np.array(trial.positions)
    pos[..., 0] *= -1.0
    (tmp_path / "P01").mkdir()
    write_trc(tmp_path / "P01" / "P01_lift_L_1.trc", replace(trial, positions=pos))
    write_trc(tmp_path / "P01" / "P01_lift_R_1.trc", trial)
    right = BOX_LIFTING
    left = replace(right, side="L", pelvis=("ASISr", "ASISl", "PSISr", "PSISl"))
    (tmp_path / "markerset.toml").write_text(markerset_toml({"R": right, "L": left}, "box"))
    dataset = LabDataset(tmp_path)
    q_left = dataset.load("P01", "lift", 1, "L").q
    q_right = dataset.load("P01", "lift", 1, "R").q
    assert np.array_equal(q_left, q_right, equal_nan=True)


def test_track_and_animate_take_the_markerset_option(lab, tmp_path, capsys):
    """track and animate read a lab folder without markerset.toml through --markerset, and
    track's angles are those of the folder with its own markerset.toml."""
    data = tmp_path / "NOSET"
    shutil.copytree(lab, data)
    (data / "markerset.toml").unlink()
    one = ["--participant", PID, "--task", "drink", "--trial", "1"]
    assert main(["track", str(data), *one, "--method", "ln", "--out", str(tmp_path / "a.csv")]) == 2
    assert "markerset.toml" in capsys.readouterr().err
    argv = ["track", str(data), *one, "--method", "ln", "--markerset", "ue_adl"]
    assert main([*argv, "--out", str(tmp_path / "b.csv")]) == 0, capsys.readouterr().err
    own = ["track", str(lab), *one, "--method", "ln", "--out", str(tmp_path / "c.csv")]
    assert main(own) == 0, capsys.readouterr().err
    assert (tmp_path / "b.csv").read_bytes() == (tmp_path / "c.csv").read_bytes()
    video = ["animate", str(data), *one, "--methods", "ln", "--markerset", "ue_adl"]
    assert main([*video, "--out", str(tmp_path / "v.gif"), "--fps", "2"]) == 0
    assert (tmp_path / "v.gif").stat().st_size > 0
