"""The README's main job: the bundled real sample, end to end."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import rhubm_qp
from rhubm_qp.sample import SAMPLE_PARTICIPANT, sample_folder


def run_demo(out: Path) -> None:
    """Print the bundled subject's model and write its MJCF (and, as the pipeline grows, the
    tracking report) to ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    folder = sample_folder()
    subject = rhubm_qp.Subject.from_adlinfo(folder / "ADLinfo.xlsx", SAMPLE_PARTICIPANT)
    model = rhubm_qp.UpperBodyModel(subject)
    print(f"Subject {subject.name}: height {subject.height:.3f} m, mass {subject.mass:.1f} kg")
    for name, value in subject.lengths.items():
        tag = "measured" if name in subject.measured else "from height"
        print(f"  {name:16s} {value:6.3f} m  ({tag})")
    weights = rhubm_qp.link_weights(subject)
    print(f"\n{'joint':30s} {'lower':>8s} {'upper':>8s} {'link weight':>12s}")
    for i, name in enumerate(model.joint_names):
        lo, hi = np.rad2deg(model.lower[i]), np.rad2deg(model.upper[i])
        print(f"{name:30s} {lo:8.1f} {hi:8.1f} {weights[i]:9.3f} kg")
    mjcf_path = out / "model.xml"
    mjcf_path.write_text(model.mjcf(name=f"rhubm_{subject.name}"))
    print(f"\nMJCF written to {mjcf_path}")
