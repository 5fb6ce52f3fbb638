"""How well prediction would have done: a trial tracked as if nothing of its arm were measured.

``evaluate --protocol`` and ``crossval --protocol`` (issue 23, item 3) track each method under
one or more *protocols* and score every one against the same measured angles:

* ``measured``: evaluate's own (protocol A): the marker-calibrated model, the measured start
  posture and the measured hand pose.
* ``cold``: what :func:`rhubm_qp.predict` is given from ``--height`` and ``--mass`` alone
  (protocol C): a model whose lengths are stature ratios (:func:`cold_subject`), the start
  posture from the prior (:func:`rhubm_qp.ik.cold_start.prior_start`), and the measured hand
  pose.
* ``position-only``: ``cold`` without the hand's orientation: the palm centre alone, the
  orientation estimated from the prior's lookup table as ``predict`` does
  (:func:`rhubm_qp.prior.orientation.lookup_orientation`).

The protocol is an option of the method's spec that the evaluation consumes
(:data:`PROTOCOL_OPTION`, like a method's own schedules folder), so a method under a cold
protocol is a method of its own in every table: :func:`with_protocols` gives ``qp_human``,
``qp_human@cold`` and ``qp_human@position-only`` (``measured`` keeps the plain label, so a
run without ``--protocol`` is unchanged).

**The prior of a cold protocol** (the start posture, the ratios, the estimated orientation) is
:data:`PROTOCOL_PRIOR_OPTION` of the spec: the prior the run's methods read (``--prior``, or in
``crossval`` the fold's learned prior, given to every spec of the fold, including the closed
forms that read none), else the shipped one. Its training participants count as the method's
(``training_participants``), so cross-validation refuses a protocol whose prior saw the
held-out person, as it refuses such a method.

**The lengths** of a cold model are the mean ``length / height`` of the people in that prior's
lookup table (its training people, both arms; :func:`rhubm_qp.prior.orientation.lookup_people`,
:func:`rhubm_qp.body.stature.learned_ratios`): with the shipped prior these are
:data:`~rhubm_qp.body.stature.UE_ADL_RATIOS`, and in a fold they are learned without the held-out
person. A prior without a lookup table gives ``UE_ADL_RATIOS``. The height and mass are the
trial's subject's, and the joint limits those the measured protocol would use.

**The score** is the same as the measured protocol's: the 10 joint angles against the measured
ones on the reliable frames; the elbow and swivel errors compare the two postures on the
calibrated model (a posture error, whatever the lengths).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rhubm_qp.evaluate.specs import MethodSpec
from rhubm_qp.exceptions import RhubmError

Array = NDArray[np.float64]

#: The protocols, in the order the tables show them.
PROTOCOLS: tuple[str, ...] = ("measured", "cold", "position-only")
#: The spec option naming the protocol (consumed by the evaluation, not the recipe).
PROTOCOL_OPTION = "protocol"
#: The spec option naming the prior file of a cold protocol ("shipped": the package's).
PROTOCOL_PRIOR_OPTION = "protocol_prior"
#: The label of a method under a cold protocol: ``<label>@<protocol>``.
PROTOCOL_SEPARATOR = "@"


def parse_protocols(protocols: str | Iterable[str] | None) -> tuple[str, ...]:
    """``"measured,cold"`` or a list, checked (None: ``("measured",)``).

    Raises:
        RhubmError: An unknown protocol, one listed twice, or none.
    """
    if protocols is None:
        return ("measured",)
    items = protocols.split(",") if isinstance(protocols, str) else list(protocols)
    out = [str(p).strip().lower() for p in items if str(p).strip()]
    bad = [p for p in out if p not in PROTOCOLS]
    if bad or not out:
        raise RhubmError(
            f"protocol: expected one or more of {', '.join(PROTOCOLS)} (comma-separated), got "
            f"{protocols!r}"
        )
    if len(set(out)) != len(out):
        raise RhubmError(f"protocol: listed twice in {protocols!r}")
    return tuple(out)


def protocol_of(spec: MethodSpec) -> str:
    """The spec's protocol (``measured`` when it names none)."""
    return str(dict(spec.options).get(PROTOCOL_OPTION, "measured"))


def with_protocols(
    specs: Sequence[MethodSpec], protocols: str | Iterable[str] | None, prior: str | None = None
) -> list[MethodSpec]:
    """Each spec under each protocol (module docstring): protocol by protocol, the methods in
    their order; ``prior`` the cold protocols' prior file (None: the first prior option among
    ``specs``, else the shipped one)."""
    chosen = parse_protocols(protocols)
    if chosen == ("measured",):
        return list(specs)
    if prior is None:
        named = [dict(s.options).get("prior") for s in specs]
        prior = next((str(p) for p in named if isinstance(p, str)), None)
    out = []
    for protocol in chosen:
        for spec in specs:
            if protocol == "measured":
                out.append(spec)
                continue
            options = tuple(
                (k, v) for k, v in spec.options if k not in (PROTOCOL_OPTION, PROTOCOL_PRIOR_OPTION)
            )
            options += ((PROTOCOL_OPTION, protocol), (PROTOCOL_PRIOR_OPTION, prior or "shipped"))
            label = f"{spec.label}{PROTOCOL_SEPARATOR}{protocol}"
            out.append(MethodSpec(label, spec.method, options))
    return out


def protocol_key(spec: MethodSpec) -> tuple[str, str]:
    """What a cold protocol's setup depends on besides the trial: the protocol and its prior
    (the methods of one protocol share the setup of a trial)."""
    return protocol_of(spec), str(dict(spec.options).get(PROTOCOL_PRIOR_OPTION, "shipped"))


def protocol_prior(spec: MethodSpec) -> Any:
    """The loaded prior of a cold protocol's spec (:data:`PROTOCOL_PRIOR_OPTION`)."""
    from rhubm_qp.ik.human import load_method_prior

    name = dict(spec.options).get(PROTOCOL_PRIOR_OPTION, "shipped")
    return load_method_prior(None if name in (None, "shipped") else str(name))


def cold_subject(subject: Any, prior: Any) -> tuple[Any, str]:
    """The :class:`~rhubm_qp.Subject` of ``subject``'s height and mass alone, its lengths from the
    stature ratios of the prior's people (module docstring), and a note saying so."""
    from rhubm_qp.body.stature import UE_ADL_RATIOS, learned_ratios
    from rhubm_qp.body.subject import LENGTH_FIELDS, Subject
    from rhubm_qp.prior.orientation import lookup_people

    people = lookup_people(prior)
    if people:
        ratios = learned_ratios(people)
        source = f"learned from the prior's {len(people)} training arms"
    else:
        ratios = dict(UE_ADL_RATIOS)
        source = "UE_ADL_RATIOS (the prior has no lookup table)"
    height = float(subject.height)
    values: dict[str, Any] = {f: ratios[f] * height for f in LENGTH_FIELDS}
    values.update(height=height, mass=float(subject.mass), name=getattr(subject, "name", ""))
    made = Subject(**values)
    return made, f"lengths from the height by stature ratios {source}"


@dataclass(frozen=True, eq=False)
class ProtocolSetup:
    """What a method of a cold protocol tracks with on one trial.

    Attributes:
        model: The cold model (lengths from the height).
        targets: (N, 4, 4) the hand poses to track (the estimated orientation under
            ``position-only``).
        prior: The protocol's prior (the start posture).
        position_only: Whether the method must be made position-only
            (:func:`rhubm_qp.ik.cold_start.position_only_method`: a prior without a lookup table).
        training_participants: The prior's.
        note: What the protocol changed, for the trial's notes.
    """

    model: Any
    targets: Array
    prior: Any
    position_only: bool
    training_participants: tuple[str, ...]
    note: str


def protocol_setup(
    spec: MethodSpec, trial: Any, hand: Array, time: Array, ranges: Any
) -> ProtocolSetup | None:
    """The setup of a cold protocol's spec for a trial whose tracked frames have hand poses
    ``hand`` (N, 4, 4) at ``time`` (N,) [s], with joint limits ``ranges``; None for
    ``measured``."""
    from rhubm_qp.body.model import UpperBodyModel

    protocol = protocol_of(spec)
    if protocol == "measured":
        return None
    if protocol not in PROTOCOLS:
        raise RhubmError(f"{spec.label}: unknown protocol {protocol!r}")
    prior = protocol_prior(spec)
    subject, lengths_note = cold_subject(trial.subject, prior)
    model = UpperBodyModel(subject, limits=ranges)
    targets = np.array(hand, dtype=float, copy=True)
    free = False
    parts = [f"{protocol} protocol: {lengths_note}; the start posture from the prior"]
    if protocol == "position-only":
        from rhubm_qp.prior.orientation import lookup_orientation

        rotation = lookup_orientation(prior, model, targets[:, :3, 3], time, trial.task)
        if rotation is None:
            from rhubm_qp.ik.cold_start import estimate_orientation

            rotation = estimate_orientation(prior, model, targets[:, :3, 3])
            free = True
            parts.append("the hand orientation left to the method (the prior has no lookup table)")
        else:
            parts.append("the hand orientation estimated from the prior's lookup table")
        targets[:, :3, :3] = rotation
    return ProtocolSetup(
        model=model,
        targets=targets,
        prior=prior,
        position_only=free,
        training_participants=tuple(getattr(prior, "participants", ()) or ()),
        note="; ".join(parts),
    )


__all__ = [
    "PROTOCOLS",
    "PROTOCOL_OPTION",
    "PROTOCOL_PRIOR_OPTION",
    "PROTOCOL_SEPARATOR",
    "ProtocolSetup",
    "cold_subject",
    "parse_protocols",
    "protocol_key",
    "protocol_of",
    "protocol_prior",
    "protocol_setup",
    "with_protocols",
]
