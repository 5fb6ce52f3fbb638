"""One look per method across every report: a fixed colour per method, and line styles and
markers that keep identical series visible.

**Colours.** Each built-in method (:data:`rhubm_qp.ik.METHOD_NAMES`, in its registered order)
has its own colour of :data:`METHOD_COLOURS`, whatever else a report shows: ``wln_cwm`` is the
same orange in a report of ``ln,wln_cwm`` and in one of ``qp_human,wln_cwm,lookup``. Any other
label (a user's recipe, a built-in method with options such as ``qp_cwm[A=2]``) takes a colour
of :data:`FALLBACK_COLOURS` chosen by a hash of the label (SHA-256, so the same label gets the
same colour in every process and report). The measured angles are drawn grey
(:data:`MEASURED_COLOUR`).

**Styles.** The k-th method of a figure gets the k-th line style and marker
(:func:`series_style`), so two methods with the same numbers (``qp_cwm`` on top of its
closed-form twin ``wln_cwm`` where no limit binds) stay visible, one dashed over the other.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

#: The built-in methods' colours (Okabe-Ito and Tableau hues, distinct from the grey of the
#: measured angles), in the order of :data:`rhubm_qp.ik.METHOD_NAMES`.
_BUILTIN_ORDER = (
    "ln",
    "wln",
    "wln_cwm",
    "qp",
    "qp_wln",
    "qp_cwm",
    "qp_human",
    "wln_human",
    "lookup",
)
_BUILTIN_HUES = (
    "#0072b2",  # ln: blue
    "#56b4e9",  # wln: sky blue
    "#e69f00",  # wln_cwm: orange
    "#009e73",  # qp: green
    "#cc79a7",  # qp_wln: pink
    "#d55e00",  # qp_cwm: vermilion
    "#7b3294",  # qp_human: purple
    "#8c564b",  # wln_human: brown
    "#bcbd22",  # lookup: olive
)
METHOD_COLOURS: Mapping[str, str] = MappingProxyType(
    dict(zip(_BUILTIN_ORDER, _BUILTIN_HUES, strict=True))
)
#: Colours of other labels, one picked by the label's hash.
FALLBACK_COLOURS: tuple[str, ...] = (
    "#1f77b4",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#17becf",
    "#e377c2",
    "#ff7f0e",
    "#393b79",
    "#637939",
    "#843c39",
)
#: The measured angles (and the measured arm of the animations).
MEASURED_COLOUR = "0.55"
#: Line styles and markers by position in a figure.
LINE_STYLES: tuple[Any, ...] = ("-", "--", ":", "-.", (0, (5, 1)), (0, (1, 1)), (0, (3, 1, 1, 1)))
MARKERS: tuple[str, ...] = ("o", "s", "^", "D", "v", "P", "X", "*", "<", ">")


def method_colour(label: str) -> str:
    """The colour of a method label: its own for a built-in method, else one chosen by a hash
    of the label (the same in every report)."""
    if label in METHOD_COLOURS:
        return METHOD_COLOURS[label]
    digest = hashlib.sha256(label.encode("utf-8")).digest()
    return FALLBACK_COLOURS[int.from_bytes(digest[:4], "big") % len(FALLBACK_COLOURS)]


def series_style(k: int) -> tuple[Any, str]:
    """(line style, marker) of the k-th method of a figure."""
    return LINE_STYLES[k % len(LINE_STYLES)], MARKERS[k % len(MARKERS)]


def identical_groups(series: Mapping[str, Any], atol: float) -> list[list[str]]:
    """Labels whose series are equal within ``atol`` everywhere (NaN where the other is NaN),
    in groups of two or more, in the order given."""
    import numpy as np

    labels = list(series)
    groups: list[list[str]] = []
    placed: set[str] = set()
    for i, a in enumerate(labels):
        if a in placed:
            continue
        group = [a]
        va = np.asarray(series[a], float)
        for b in labels[i + 1 :]:
            vb = np.asarray(series[b], float)
            if b not in placed and va.shape == vb.shape and _equal(va, vb, atol):
                group.append(b)
        if len(group) > 1:
            groups.append(group)
            placed.update(group)
    return groups


def _equal(a: Any, b: Any, atol: float) -> bool:
    import numpy as np

    nan_a, nan_b = np.isnan(a), np.isnan(b)
    if not np.array_equal(nan_a, nan_b):
        return False
    ok = ~nan_a
    return bool(np.all(np.abs(a[ok] - b[ok]) <= atol))


def identical_caption(groups: Sequence[Sequence[str]], what: str, note: str = "") -> str:
    """A caption naming the identical series (``""`` when there are none); ``note`` is added
    in brackets (how the figure keeps them apart)."""
    if not groups:
        return ""
    parts = [", ".join(g[:-1]) + " and " + g[-1] for g in groups]
    return "Identical " + what + ": " + "; ".join(parts) + (f" ({note})." if note else ".")


__all__ = [
    "FALLBACK_COLOURS",
    "MARKERS",
    "MEASURED_COLOUR",
    "METHOD_COLOURS",
    "identical_caption",
    "identical_groups",
    "method_colour",
    "series_style",
]
