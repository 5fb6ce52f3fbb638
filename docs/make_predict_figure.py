"""Draw docs/predict_frames.png: the base frame and the hand frame of ``rhubm-qp predict``.

``python docs/make_predict_figure.py`` (matplotlib). The model (1.75 m) as a stick figure at
the anatomical posture (q = 0, grey) and reaching forward (colour); the base frame at the
lumbar base and the hand frame at the palm centre of both, x red, y green, z blue.
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import rhubm_qp
from rhubm_qp.evaluate.report.stick import stick_points

model = rhubm_qp.UpperBodyModel(rhubm_qp.Subject(1.75, 70.0))
reach = np.deg2rad([0, 10, 0, 90, 60, 0, 60, 80, 10, 0])
postures = [("q = 0 (anatomical)", np.zeros(10), "0.6"), ("reaching forward", reach, "#1b9e77")]
fig = plt.figure(figsize=(9, 4.6))
for col, (elev, azim, title) in enumerate([(18, -55, "oblique"), (0, 0, "side (from the right)")]):
    ax = fig.add_subplot(1, 2, col + 1, projection="3d")
    for label, q, color in postures:
        p = stick_points(model, q)[0]
        # plot with the model's y up: matplotlib's z axis shows base y
        ax.plot(p[:, 2], p[:, 0], p[:, 1], "-o", color=color, ms=3, lw=2, label=label)
        hand = model.hand_pose(q)
        for k, c in enumerate(("#d62728", "#2ca02c", "#1f77b4")):
            a = hand[:3, 3]
            b = a + 0.12 * hand[:3, k]
            ax.plot([a[2], b[2]], [a[0], b[0]], [a[1], b[1]], color=c, lw=2)
    for k, (c, name) in enumerate(zip(("#d62728", "#2ca02c", "#1f77b4"), "xyz", strict=True)):
        e = np.zeros(3)
        e[k] = 0.2
        ax.plot([0, e[2]], [0, e[0]], [0, e[1]], color=c, lw=3)
        ax.text(e[2] * 1.15, e[0] * 1.15, e[1] * 1.15, name, color=c, fontsize=10, weight="bold")
    ax.set_xlabel("z right [m]")
    ax.set_ylabel("x forward [m]")
    ax.set_zlabel("y up [m]")
    ax.set_box_aspect((1, 1, 1.2))
    ax.set_xticks([-0.2, 0.2, 0.5])
    ax.set_yticks([0.0, 0.3, 0.6])
    ax.set_zticks([-0.2, 0.2, 0.6])
    ax.tick_params(labelsize=7)
    ax.set_xlim(-0.35, 0.55)
    ax.set_ylim(-0.2, 0.7)
    ax.set_zlim(-0.3, 0.8)
    ax.view_init(elev=elev, azim=azim)
    ax.set_title(title, fontsize=10)
    if col == 0:
        ax.legend(fontsize=8, loc="upper left")
fig.suptitle(
    "base frame at the lumbar base and hand frame at the palm centre (x red, y green, z blue)",
    fontsize=10,
)
fig.tight_layout()
out = Path(__file__).with_name("predict_frames.png")
fig.savefig(out, dpi=110)
print(out)
