"""The thorax alternatives of :mod:`rhubm_qp.datasets.mocap.thorax`, measured on the shipped trials.

For every trial of both arms (markers gap-filled and low-passed as the pipeline does), each way
of tracking the thorax gives a rotation per frame; printed per alternative, as medians over
trials (worst trial in brackets):

* the cluster's fit RMS [mm] (median over frames, and its 99th percentile);
* the share of frames the former fixed cut (15 mm) would flag, and the trials it fails whole;
* how far the thorax turns during the trial [deg] (the largest angle from its mean orientation
  over the first 20 frames): the trunk was held still by instruction, so turning that the
  markers do not show in the sternum is the other girdle's motion picked up as trunk motion;
* the same with the contralateral acromion cluster moved 3 cm laterally in the static trial
  (its effect on the thorax's rotation since the start, [deg], largest over frames), and the
  trials the former 15 mm cut would then fail whole.

Alternatives: ``static`` (the static shape, the former behaviour), ``trial`` (the shape of the
trial's first 20 frames, the default), ``trial_all`` (the mean shape over the whole trial),
``weighted`` (the static shape, the sternum weighted as much as the four acromion markers
together), ``centroids`` (a frame built per frame from the sternum and the two acromion-cluster
centroids, no rigid fit).

Run: python benchmarks/thorax_alternatives.py [DATA_DIR]
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

from rhubm_qp.datasets.mocap import calibrate, rigid_fit, trial_shape, ue_adl_markerset
from rhubm_qp.datasets.mocap.filtering import lowpass
from rhubm_qp.datasets.mocap.gaps import fill_gaps
from rhubm_qp.datasets.mocap.quality import MAX_CLUSTER_RMS
from rhubm_qp.datasets.ue_adl import UEADL, read_trial

DEFAULT = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ue_adl"
START = 20


def _frame(sternum: np.ndarray, ipsi: np.ndarray, contra: np.ndarray) -> np.ndarray:
    z = ipsi - contra
    z = z / np.linalg.norm(z, axis=-1, keepdims=True)
    x = sternum - 0.5 * (ipsi + contra)
    x = x - np.sum(x * z, axis=-1, keepdims=True) * z
    x = x / np.linalg.norm(x, axis=-1, keepdims=True)
    return np.stack([x, np.cross(z, x), z], axis=-1)


def rotations(kind: str, ref: np.ndarray, thorax: np.ndarray, acromion: np.ndarray):
    """Rotation (N, 3, 3) of the thorax and the fit RMS (N,) [m] for one alternative."""
    if kind == "centroids":
        rot = _frame(thorax[:, 0], acromion.mean(axis=1), thorax[:, 1:].mean(axis=1))
        return rot, np.zeros(rot.shape[0])
    if kind == "weighted":
        fit = rigid_fit(
            np.concatenate([np.repeat(ref[:1], 3, axis=0), ref]),
            np.concatenate([np.repeat(thorax[:, :1], 3, axis=1), thorax], axis=1),
        )
        return fit.rotation, rigid_fit(ref, thorax).rms
    shape = {
        "static": ref,
        "trial": trial_shape(ref, thorax),
        "trial_all": trial_shape(ref, thorax, frames=thorax.shape[0]),
    }[kind]
    fit = rigid_fit(shape, thorax)
    return fit.rotation, fit.rms


def since_start(rot: np.ndarray) -> np.ndarray:
    """Rotations (N, 3, 3) relative to their mean over the first posed frames (NaN if none)."""
    ok = np.flatnonzero(np.all(np.isfinite(rot), axis=(1, 2)))
    if ok.size == 0:
        return np.full_like(rot, np.nan)
    u, _, vt = np.linalg.svd(rot[ok[:START]].mean(axis=0))
    return rot @ (u @ vt).T


def angle_deg(a: np.ndarray, b: np.ndarray | None = None) -> np.ndarray:
    """Angle [deg] of a^T b (of a, if b is None) per frame."""
    rel = a if b is None else np.einsum("nji,njk->nik", a, b)
    cos = (np.einsum("nii->n", rel) - 1.0) / 2.0
    return np.rad2deg(np.arccos(np.clip(cos, -1.0, 1.0)))


KINDS = ("static", "trial", "trial_all", "weighted", "centroids")


def main() -> None:
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT
    rows: dict[str, list[list[float]]] = {k: [] for k in KINDS}
    for side in ("R", "L"):
        ds = UEADL(folder, side=side)
        ms = ue_adl_markerset(side)
        for pid in ds.participants:
            static = read_trial(ds.static_path(pid), side)
            cal = calibrate(static, ms)
            moved = static.positions.copy()
            moved[:, [static.index(n) for n in ms.contralateral_acromion], 0] += 0.03
            cal_moved = calibrate(dataclasses.replace(static, positions=moved), ms)
            for tf in ds.trial_files([pid]):
                trial = read_trial(tf.path, side)
                names = [*ms.clusters["thorax"], *ms.acromion]
                pos = fill_gaps(trial.positions[:, [trial.index(n) for n in names]]).positions
                pos = lowpass(pos, trial.rate, 10.0)
                thorax, acromion = pos[:, :5], pos[:, 5:]
                for kind in KINDS:
                    rot, rms = rotations(kind, cal.references["thorax"], thorax, acromion)
                    rot3, rms3 = rotations(kind, cal_moved.references["thorax"], thorax, acromion)
                    rel, rel3 = since_start(rot), since_start(rot3)
                    shift = float(np.nanmax(angle_deg(rel, rel3)))
                    turn = float(np.nanmax(angle_deg(rel)))
                    flagged = float(np.mean(~(rms <= MAX_CLUSTER_RMS)))
                    rows[kind].append(
                        [
                            np.nanmedian(rms) * 1e3,
                            np.nanpercentile(rms, 99) * 1e3,
                            flagged,
                            float(flagged == 1.0),
                            turn,
                            shift,
                            float(np.all(~(rms3 <= MAX_CLUSTER_RMS))),
                        ]
                    )
    print(
        f"{'alternative':>10s} | RMS median [mm] | RMS p99 [mm] | >15 mm frames | trials "
        "failed | thorax turn [deg] | 3 cm static shift [deg] | trials failed after it"
    )
    for kind, values in rows.items():
        a = np.array(values)
        med, worst = np.nanmedian(a, axis=0), np.nanmax(a, axis=0)
        print(
            f"{kind:>10s} | {med[0]:5.1f} ({worst[0]:5.1f}) | {med[1]:5.1f} ({worst[1]:5.1f}) | "
            f"{np.mean(a[:, 2]):.2%} ({worst[2]:.0%}) | {int(a[:, 3].sum()):3d} | "
            f"{med[4]:4.1f} ({worst[4]:5.1f}) | {med[5]:5.2f} ({worst[5]:5.2f}) | "
            f"{int(a[:, 6].sum()):3d}"
        )
    print(f"{len(rows['static'])} trials")


if __name__ == "__main__":
    main()
