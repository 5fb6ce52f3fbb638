"""How well a palm path alone tells the hand's orientation, by leave-one-participant-out
(issue 23, position-only): the study behind *Where position-only stops* in docs/predicting.md.

For each shipped UE ADL participant (held out), a table of the other seven's frames (trials 1
and 2, the held-out trial's task, both arms in the model's frame, every 16th reliable frame as
the prior's lookup table keeps them) is searched for the 80 nearest neighbours of each frame of
the held-out trial 1 (both arms, every task), and their hand rotations averaged (chordal mean,
smoothed over 0.2 s), as :func:`rhubm_qp.prior.orientation.lookup_orientation` does. Printed:
the geodesic RMS error [deg] against the measured rotation, per arm and task, for

- ``palm``: the palm centre relative to the upright shoulder, in arm lengths (the default);
- ``+velocity c``: and ``c`` times its velocity [arm lengths / s] (smoothed 0.1 s);
- ``+displacement c``: and ``c`` times its displacement from the trial's first reliable frame;
- ``+phase c``: and ``c`` times the trial's normalised time;
- ``joints``: the same neighbours' joint angles averaged instead (the 7 arm joints' RMS);
- ``first pose known``: the estimate turned by the hand-frame offset between it and the
  measured rotation at the first reliable frame (one known hand orientation);
- ``other trial known``: turned by the mean offset over the same person's trial 2 of the task
  (a person's own style, from another movement of theirs);
- ``bias`` / ``residual``: the error's mean rotation over the trial and what is left about it.

Run: python benchmarks/orientation_floor.py [DATA_DIR]   (about a minute; reads the measured
trials through the measured-trial cache)
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

DEFAULT = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ue_adl"
TASKS = ("reach_across", "comb_hair", "drink", "forward_reach")
K, SMOOTH_S, STRIDE = 80, 0.2, 16


def load(data: Path) -> list[dict]:
    from rhubm_qp.datasets import open_dataset
    from rhubm_qp.datasets.trial_cache import load_trial, resolve_cache

    dataset = open_dataset(data)
    cache = resolve_cache(None)
    out = []
    for p in sorted(dataset.participants):
        for side in "RL":
            for task in TASKS:
                for n in (1, 2):
                    t = load_trial(dataset, p, task, n, side, cache)
                    s0 = t.model.landmarks(np.zeros(10))["shoulder"]
                    arm = float(t.model.subject.upper_arm + t.model.subject.forearm)
                    out.append(
                        dict(p=p, side=side, task=task, n=n, time=np.asarray(t.time, float),
                             hand=np.asarray(t.hand, float), q=np.asarray(t.q, float),
                             ok=~np.asarray(t.flags, bool), s0=s0, arm=arm)
                    )  # fmt: skip
    return out


def features(tr: dict, velocity: float = 0.0, displacement: float = 0.0, phase: float = 0.0):
    from scipy.ndimage import gaussian_filter1d

    rel = (tr["hand"][:, :3, 3] - tr["s0"]) / tr["arm"]
    t = tr["time"]
    step = float(np.median(np.diff(t)))
    vel = np.gradient(gaussian_filter1d(rel, 0.1 / step, axis=0, mode="nearest"), t, axis=0)
    f0 = int(np.argmax(tr["ok"]))
    s = (t - t[f0]) / (t[-1] - t[f0])
    cols = [rel, velocity * vel, displacement * (rel - rel[f0]), phase * s[:, None]]
    return np.hstack(cols)


def estimate(table: list[dict], tr: dict, what: str = "rot", **kw):
    from scipy.ndimage import gaussian_filter1d
    from scipy.spatial import cKDTree

    from rhubm_qp.prior.orientation import nearest_rotation

    rows = [np.nonzero(u["ok"])[0][::STRIDE] for u in table]
    feats = np.vstack([features(u, **kw)[r] for u, r in zip(table, rows, strict=True)])
    _, idx = cKDTree(feats).query(features(tr, **kw), k=K)
    step = float(np.median(np.diff(tr["time"])))
    if what == "joints":
        q = np.vstack([u["q"][r] for u, r in zip(table, rows, strict=True)])
        return gaussian_filter1d(q[idx].mean(axis=1), SMOOTH_S / step, axis=0, mode="nearest")
    rot = np.vstack([u["hand"][r, :3, :3] for u, r in zip(table, rows, strict=True)])
    mean = gaussian_filter1d(rot[idx].mean(axis=1), SMOOTH_S / step, axis=0, mode="nearest")
    return nearest_rotation(mean)


def angles(a, b):
    from scipy.spatial.transform import Rotation

    return np.linalg.norm(Rotation.from_matrix(np.einsum("nji,njk->nik", a, b)).as_rotvec(), axis=1)


def main() -> int:
    from scipy.spatial.transform import Rotation

    from rhubm_qp.prior.orientation import nearest_rotation

    trials = load(Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT)
    variants = {
        "palm": {},
        "+velocity 0.4": {"velocity": 0.4},
        "+displacement 0.6": {"displacement": 0.6},
        "+phase 0.4": {"phase": 0.4},
        "+velocity 0.4 +displacement 0.6": {"velocity": 0.4, "displacement": 0.6},
    }
    rows: dict[str, dict[tuple[str, str, str], float]] = {}
    for tr in (t for t in trials if t["n"] == 1):
        key = (tr["p"], tr["side"], tr["task"])
        table = [u for u in trials if u["p"] != tr["p"] and u["task"] == tr["task"]]
        ok = tr["ok"].copy()
        f0 = int(np.argmax(ok))
        ok[:f0] = False
        measured = tr["hand"][:, :3, :3]
        for name, kw in variants.items():
            est = estimate(table, tr, **kw)
            rows.setdefault(name, {})[key] = np.rad2deg(
                np.sqrt(np.mean(angles(est[ok], measured[ok]) ** 2))
            )
            if name != "palm":
                continue
            err = Rotation.from_matrix(np.einsum("nji,njk->nik", est[ok], measured[ok]))
            bias = err.mean()
            rows.setdefault("bias", {})[key] = np.rad2deg(np.linalg.norm(bias.as_rotvec()))
            resid = np.linalg.norm((bias.inv() * err).as_rotvec(), axis=1)
            rows.setdefault("residual", {})[key] = np.rad2deg(np.sqrt(np.mean(resid**2)))
            first = est @ (est[f0].T @ measured[f0])
            rows.setdefault("first pose known", {})[key] = np.rad2deg(
                np.sqrt(np.mean(angles(first[ok], measured[ok]) ** 2))
            )
            other = [u for u in trials if u["p"] == tr["p"] and u["side"] == tr["side"]
                     and u["task"] == tr["task"] and u["n"] == 2]  # fmt: skip
            if other:
                u = other[0]
                e2 = estimate(table, u)
                offset = nearest_rotation(
                    np.einsum("nji,njk->nik", e2[u["ok"]], u["hand"][u["ok"], :3, :3]).mean(axis=0)[
                        None
                    ]
                )[0]
                turned = est @ offset
                rows.setdefault("other trial known", {})[key] = np.rad2deg(
                    np.sqrt(np.mean(angles(turned[ok], measured[ok]) ** 2))
                )
        q = estimate(table, tr, what="joints")
        d = q[ok] - tr["q"][ok]
        per_joint = np.rad2deg(np.sqrt(np.mean(d**2, axis=0)))
        rows.setdefault("joints (7 arm joints)", {})[key] = float(per_joint[3:].mean())
        rows.setdefault("joints: pronation", {})[key] = float(per_joint[7])
    print(f"held out: {len({k[0] for k in rows['palm']})} people, trial 1; geodesic RMS [deg] "
          "(joints: joint RMS [deg])")  # fmt: skip
    head = " | ".join(f"{t} R / L" for t in TASKS)
    print(f"| estimate | {head} | all |")
    print("|---|" + "---|" * (len(TASKS) + 1))
    for name, values in rows.items():
        cells = []
        for task in TASKS:
            r = np.mean([v for (p, s, t), v in values.items() if s == "R" and t == task])
            l_ = np.mean([v for (p, s, t), v in values.items() if s == "L" and t == task])
            cells.append(f"{r:.1f} / {l_:.1f}")
        print(f"| {name} | " + " | ".join(cells) + f" | {np.mean(list(values.values())):.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
