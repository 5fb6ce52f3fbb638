"""Marker sets as data: which markers form each technical cluster and each anatomical landmark.

Two sets are defined:

* :func:`ue_adl_markerset` -- the UE ADL database (Freitas and Scholz 2009 protocol, Vicon,
  seated). Technical clusters of four markers on the acromion (``RSHO1-4``), upper arm
  (``RUAR1-4``), forearm (``RLAR1-4``) and hand (``RHAN1-4``); ``STRN`` on the sternum;
  fingertip ``RFTP``. Anatomical landmarks present **only in the static trial**: greater
  tubercle ``RGTH``, lateral and medial epicondyles ``RLEP``/``RMEP``, radial and ulnar
  styloids ``RSPR``/``RSPU``. ``RFB`` (a dorsal hand marker about 0.1 m distal of the
  styloids, over the metacarpal heads; its radial-ulnar placement varies, see
  :mod:`~rhubm_qp.datasets.mocap.calibration`) and ``RTHUM`` (thumb) are present in every trial. The
  thorax "cluster" is ``STRN`` plus the *contralateral* acromion cluster: the only markers that
  the moving arm's shoulder girdle does not carry (not rigid: the other girdle moves against
  the sternum, so its shape is taken per trial, :mod:`~rhubm_qp.datasets.mocap.thorax`).
* :data:`BOX_LIFTING` -- the pyomeca/IRSST box-lifting c3d (Wu shoulder model marker set), with
  anatomical markers in every frame: pelvis ``ASISl/r, PSISl/r``; thorax ``STER, XIPH, T1,
  T10``; humerus ``EPICl/m``; forearm ``STYLr/u``; hand ``WRIST, INDEX, LASTC, MEDH, LATH``. It
  has no static trial: frames are built directly from the anatomical markers.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal, NoReturn

from rhubm_qp.exceptions import MarkerSetError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - the tomli backport (pyproject's dependency before 3.11)
    import tomli as tomllib

Side = Literal["R", "L"]

#: Segment names of the cluster-based (CAST) marker sets, proximal to distal.
SEGMENTS: tuple[str, ...] = ("thorax", "acromion", "humerus", "forearm", "hand")


@dataclass(frozen=True)
class MarkerSet:
    """Names of the markers of one side's technical clusters and anatomical landmarks.

    Attributes:
        name: Identifier (``"ue_adl_R"``).
        side: ``"R"`` or ``"L"``: the arm the set describes.
        clusters: Segment name -> names of the markers rigidly attached to it (technical
            cluster). ``thorax`` holds the sternum and the contralateral acromion cluster.
        landmarks: Landmark role -> marker name. Roles: ``greater_tubercle``,
            ``lateral_epicondyle``, ``medial_epicondyle``, ``radial_styloid``,
            ``ulnar_styloid``, ``metacarpal``, ``thumb``, ``fingertip``, ``sternum``.
        static_only: Landmark roles present only in the static trial.
        acromion: The ipsilateral acromion cluster's markers.
        contralateral_acromion: The other side's acromion cluster's markers.
    """

    name: str
    side: Side
    clusters: Mapping[str, tuple[str, ...]]
    landmarks: Mapping[str, str]
    static_only: frozenset[str] = field(default_factory=frozenset)
    acromion: tuple[str, ...] = ()
    contralateral_acromion: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "clusters", MappingProxyType(dict(self.clusters)))
        object.__setattr__(self, "landmarks", MappingProxyType(dict(self.landmarks)))

    @property
    def static_markers(self) -> tuple[str, ...]:
        """Every marker the static calibration reads."""
        names = [n for c in self.clusters.values() for n in c]
        names += [*self.acromion, *self.contralateral_acromion, *self.landmarks.values()]
        return tuple(dict.fromkeys(names))

    @property
    def movement_markers(self) -> tuple[str, ...]:
        """Markers a movement trial must hold (clusters; the landmarks present in motion)."""
        names = [n for c in self.clusters.values() for n in c]
        names += [m for role, m in self.landmarks.items() if role not in self.static_only]
        return tuple(dict.fromkeys(names))


@dataclass(frozen=True)
class AnatomicalMarkerSet:
    """A marker set with anatomical markers in every frame (no static calibration needed).

    Attributes:
        name: Identifier.
        side: The arm described.
        pelvis: ``(left ASIS, right ASIS, left PSIS, right PSIS)``.
        thorax: ``(IJ/sternum, xiphoid, C7/T1, T8/T10)``.
        epicondyles: ``(lateral, medial)`` humeral epicondyles.
        styloids: ``(radial, ulnar)``.
        hand: ``(wrist dorsum, index MCP, little-finger MCP)`` markers, or the two MCP markers
            alone: the hand's long axis runs from the wrist centre (the styloids' midpoint) to
            the MCP midpoint, its lateral axis from little to index; a wrist-dorsum marker is
            read (required) but enters no frame.
        acromion: Acromion/scapula markers (a cluster for the SCoRE shoulder centre); the
            first is the acromion tip (the SCoRE prior hangs 50 mm below it).
        humerus: Humerus technical markers (for the functional shoulder centre).
    """

    name: str
    side: Side
    pelvis: tuple[str, str, str, str]
    thorax: tuple[str, str, str, str]
    epicondyles: tuple[str, str]
    styloids: tuple[str, str]
    hand: tuple[str, ...]
    acromion: tuple[str, ...]
    humerus: tuple[str, ...]

    @property
    def markers(self) -> tuple[str, ...]:
        """All markers the set reads."""
        return tuple(
            dict.fromkeys(
                [
                    *self.pelvis,
                    *self.thorax,
                    *self.epicondyles,
                    *self.styloids,
                    *self.hand,
                    *self.acromion,
                    *self.humerus,
                ]
            )
        )


# ------------------------------------------------------------------- marker sets as TOML files
#: The shipped marker-set files (``rhubm_qp/data/markersets/<name>.toml``).
SHIPPED_DIR = Path(__file__).resolve().parents[2] / "data" / "markersets"

#: The schema version the files declare (``schema = 1``).
SCHEMA = 1
FAMILIES = ("clusters", "anatomical")
#: Cluster family: the technical clusters, proximal to distal (all required).
CLUSTER_SEGMENTS = SEGMENTS
#: Cluster family: landmark roles the calibration reads (required) and those it may read.
CLUSTER_ROLES_REQUIRED = (
    "sternum",
    "greater_tubercle",
    "lateral_epicondyle",
    "medial_epicondyle",
    "radial_styloid",
    "ulnar_styloid",
    "metacarpal",
)
CLUSTER_ROLES_OPTIONAL = ("thumb", "fingertip")
#: Anatomical family: the tables and their keys (``wrist`` optional).
ANATOMICAL_PELVIS = ("left_asis", "right_asis", "left_psis", "right_psis")
ANATOMICAL_THORAX = ("ij", "px", "c7", "t8")
ANATOMICAL_ROLES_REQUIRED = (
    "acromion_tip",
    "lateral_epicondyle",
    "medial_epicondyle",
    "radial_styloid",
    "ulnar_styloid",
    "mcp2",
    "mcp5",
)
ANATOMICAL_ROLES_OPTIONAL = ("wrist",)
#: The least number of markers of a rigid cluster (a rigid fit needs three).
MIN_CLUSTER = 3

AnyMarkerSet = MarkerSet | AnatomicalMarkerSet


def shipped_markersets() -> tuple[str, ...]:
    """The names of the shipped marker-set files (``ue_adl_R``, ``pyomeca_boxlifting`` ...)."""
    return tuple(sorted(p.stem for p in SHIPPED_DIR.glob("*.toml")))


def markerset_path(name_or_path: str | Path) -> list[Path]:
    """The file(s) of a marker set given as a path or a shipped name.

    A shipped name is a file stem (``ue_adl_R``), or a stem without its side
    (``ue_adl``: ``ue_adl_R.toml`` and ``ue_adl_L.toml``).

    Raises:
        MarkerSetError: Neither an existing file nor a shipped name (the names listed).
    """
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.is_file():
        if not path.is_file():
            raise MarkerSetError(path, "no such marker-set file")
        return [path]
    name = str(name_or_path)
    if (SHIPPED_DIR / f"{name}.toml").is_file():
        return [SHIPPED_DIR / f"{name}.toml"]
    sides = [SHIPPED_DIR / f"{name}_{s}.toml" for s in ("R", "L")]
    if any(p.is_file() for p in sides):
        return [p for p in sides if p.is_file()]
    raise MarkerSetError(
        name,
        "neither a marker-set file nor a shipped marker set; shipped: "
        + ", ".join(shipped_markersets()),
    )


def load_markersets(name_or_path: str | Path | Sequence[str | Path]) -> dict[str, AnyMarkerSet]:
    """The marker set(s) of one or more files or shipped names, by side (``"R"``, ``"L"``).

    A file describes one side (``side = "R"`` at the top) or both (tables ``[R]`` and
    ``[L]``); see :func:`parse_markerset` for the schema.

    Raises:
        MarkerSetError: A file is not valid (the file, the key, what was expected), or two
            files describe the same side.
    """
    items = [name_or_path] if isinstance(name_or_path, str | Path) else list(name_or_path)
    out: dict[str, AnyMarkerSet] = {}
    for item in items:
        for path in markerset_path(item):
            for side, ms in read_markerset_file(path).items():
                if side in out:
                    raise MarkerSetError(path, f"side {side!r}: described twice ({out[side].name})")
                out[side] = ms
    return out


def read_markerset_file(path: str | Path) -> dict[str, AnyMarkerSet]:
    """Read and validate one marker-set TOML file: its set(s) by side.

    Raises:
        MarkerSetError: Not TOML, or not a valid marker set (:func:`parse_markerset`).
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise MarkerSetError(path, f"cannot be read ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise MarkerSetError(path, f"not UTF-8 text ({exc.reason})") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise MarkerSetError(path, f"not valid TOML ({exc})") from None
    return parse_markerset(doc, path)


def parse_markerset(doc: Mapping[str, Any], source: str | Path) -> dict[str, AnyMarkerSet]:
    """Validate a parsed marker-set document; its set(s) by side.

    Schema (``schema = 1``; every marker name written out in full)::

        schema = 1
        name = "ue_adl_R"          # the set's name
        family = "clusters"        # or "anatomical"
        side = "R"                 # one side at the top, or tables [R] and [L] (both sides)

    ``family = "clusters"`` (technical clusters, anatomical landmarks from a static trial):
    ``static_only`` (landmark roles present only in the static trial), ``contralateral_acromion``
    (the thorax cluster's markers on the other shoulder), ``[clusters]`` with ``thorax``,
    ``acromion``, ``humerus``, ``forearm``, ``hand`` (lists of >= 3 marker names; the thorax
    cluster is the sternum marker plus the other shoulder's acromion cluster), ``[landmarks]``
    role -> marker for :data:`CLUSTER_ROLES_REQUIRED` and optionally ``thumb``, ``fingertip``.

    ``family = "anatomical"`` (anatomical markers in every frame, no static trial): ``[pelvis]``
    ``left_asis``, ``right_asis``, ``left_psis``, ``right_psis``; ``[thorax]`` ``ij``, ``px``,
    ``c7``, ``t8``; ``[landmarks]`` :data:`ANATOMICAL_ROLES_REQUIRED` (``wrist`` optional);
    ``[clusters]`` ``acromion`` (holding ``acromion_tip``) and ``humerus`` (>= 3 each).

    Unknown keys are refused (a typo must not drop a marker silently).

    Raises:
        MarkerSetError: Naming the file, the key and what was expected.
    """
    check = _Checker(source)
    top = check.table(doc, "", ("schema", "name", "family", "side", *SIDE_KEYS), partial=True)
    schema = top.get("schema")
    if schema != SCHEMA:
        check.fail("schema", f"expected {SCHEMA} (the schema version), got {schema!r}")
    name = check.name(top.get("name"), "name")
    family = top.get("family")
    if family not in FAMILIES:
        check.fail("family", f"expected one of {', '.join(map(repr, FAMILIES))}, got {family!r}")
    keys = _CLUSTER_KEYS if family == "clusters" else _ANATOMICAL_KEYS
    sides = [s for s in SIDE_KEYS if s in top]
    if "side" in top:
        if sides:
            check.fail("side", "expected either 'side' or tables [R]/[L], not both")
        side = top["side"]
        if side not in SIDE_KEYS:
            check.fail("side", f"expected 'R' or 'L', got {side!r}")
        body = {k: v for k, v in top.items() if k not in ("schema", "name", "family", "side")}
        check.table(body, "", keys)
        return {side: _build(check, family, name, side, body, "")}
    if not sides:
        check.fail("side", 'expected \'side = "R"\' (or "L"), or tables [R] and/or [L]')
    extra = sorted(set(top) - {"schema", "name", "family", *SIDE_KEYS})
    if extra:
        check.fail(extra[0], "a key of one side: put it inside [R] or [L]")
    out: dict[str, AnyMarkerSet] = {}
    for s in sides:
        body = check.table(top[s], s, keys)
        out[s] = _build(check, family, f"{name}_{s}", s, body, f"{s}.")
    return out


SIDE_KEYS: tuple[Side, ...] = ("R", "L")
_CLUSTER_KEYS = ("static_only", "contralateral_acromion", "clusters", "landmarks")
_ANATOMICAL_KEYS = ("pelvis", "thorax", "landmarks", "clusters")


class _Checker:
    """Validation of one file, each error naming the file and the key."""

    def __init__(self, source: str | Path) -> None:
        self.source = source

    def fail(self, key: str, message: str) -> NoReturn:
        raise MarkerSetError(self.source, f"key '{key}': {message}")

    def table(
        self, value: Any, key: str, allowed: Sequence[str], *, partial: bool = False
    ) -> dict[str, Any]:
        if not isinstance(value, dict):
            self.fail(key or "(top)", f"expected a table, got {type(value).__name__}")
        if not partial:
            unknown = sorted(set(value) - set(allowed))
            if unknown:
                where = f"{key}.{unknown[0]}" if key else unknown[0]
                self.fail(where, f"unknown key; expected some of {', '.join(allowed)}")
        return dict(value)

    def name(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value.strip() or value != value.strip():
            self.fail(
                key, f"expected a marker name (a non-empty string, no outer spaces), got {value!r}"
            )
        return value

    def names(self, value: Any, key: str, least: int = 1) -> tuple[str, ...]:
        if not isinstance(value, list):
            self.fail(key, f"expected a list of marker names, got {value!r}")
        out = tuple(self.name(v, f"{key}[{i}]") for i, v in enumerate(value))
        if len(set(out)) != len(out):
            twice = sorted({n for n in out if out.count(n) > 1})
            self.fail(key, f"expected distinct marker names; twice: {', '.join(twice)}")
        if len(out) < least:
            self.fail(key, f"expected at least {least} marker names, got {len(out)}")
        return out

    def roles(
        self, value: Any, key: str, required: Sequence[str], optional: Sequence[str] = ()
    ) -> dict[str, str]:
        table = self.table(value, key, (*required, *optional))
        missing = [r for r in required if r not in table]
        if missing:
            self.fail(
                f"{key}.{missing[0]}",
                f"missing; expected a marker name for each of {', '.join(required)}",
            )
        return {r: self.name(table[r], f"{key}.{r}") for r in (*required, *optional) if r in table}


def _build(
    check: _Checker, family: str, name: str, side: Side, body: Mapping[str, Any], at: str
) -> AnyMarkerSet:
    if family == "clusters":
        for key in _CLUSTER_KEYS:
            if key not in body:
                check.fail(f"{at}{key}", "missing (every key of the clusters family is required)")
        table = check.table(body["clusters"], f"{at}clusters", CLUSTER_SEGMENTS)
        clusters: dict[str, tuple[str, ...]] = {}
        for seg in CLUSTER_SEGMENTS:
            if seg not in table:
                check.fail(f"{at}clusters.{seg}", f"missing; expected the {seg} cluster's markers")
            clusters[seg] = check.names(table[seg], f"{at}clusters.{seg}", MIN_CLUSTER)
        # the file's order of roles is kept (it orders the static markers read)
        declared = check.table(
            body["landmarks"], f"{at}landmarks", (*CLUSTER_ROLES_REQUIRED, *CLUSTER_ROLES_OPTIONAL)
        )
        landmarks = check.roles(
            declared, f"{at}landmarks", CLUSTER_ROLES_REQUIRED, CLUSTER_ROLES_OPTIONAL
        )
        landmarks = {r: landmarks[r] for r in declared}
        static_only = check.names(body["static_only"], f"{at}static_only", 0)
        unknown = [r for r in static_only if r not in landmarks]
        if unknown:
            check.fail(
                f"{at}static_only",
                f"{unknown[0]!r} is no role of [landmarks] ({', '.join(landmarks)})",
            )
        contra = check.names(
            body["contralateral_acromion"], f"{at}contralateral_acromion", MIN_CLUSTER
        )
        outside = [m for m in contra if m not in clusters["thorax"]]
        if outside:
            check.fail(
                f"{at}contralateral_acromion",
                f"{outside[0]!r} is not in clusters.thorax (the thorax cluster holds the other "
                "shoulder's acromion markers)",
            )
        if landmarks["sternum"] not in clusters["thorax"]:
            check.fail(
                f"{at}landmarks.sternum", f"{landmarks['sternum']!r} expected in clusters.thorax"
            )
        return MarkerSet(
            name=name,
            side=side,
            clusters=clusters,
            landmarks=landmarks,
            static_only=frozenset(static_only),
            acromion=clusters["acromion"],
            contralateral_acromion=contra,
        )
    for key in _ANATOMICAL_KEYS:
        if key not in body:
            check.fail(f"{at}{key}", "missing (every key of the anatomical family is required)")
    pelvis = check.roles(body["pelvis"], f"{at}pelvis", ANATOMICAL_PELVIS)
    thorax = check.roles(body["thorax"], f"{at}thorax", ANATOMICAL_THORAX)
    lm = check.roles(
        body["landmarks"], f"{at}landmarks", ANATOMICAL_ROLES_REQUIRED, ANATOMICAL_ROLES_OPTIONAL
    )
    table = check.table(body["clusters"], f"{at}clusters", ("acromion", "humerus"))
    for seg in ("acromion", "humerus"):
        if seg not in table:
            check.fail(f"{at}clusters.{seg}", f"missing; expected the {seg} cluster's markers")
    acromion = check.names(table["acromion"], f"{at}clusters.acromion", MIN_CLUSTER)
    humerus = check.names(table["humerus"], f"{at}clusters.humerus", MIN_CLUSTER)
    tip = lm["acromion_tip"]
    if tip not in acromion:
        check.fail(f"{at}landmarks.acromion_tip", f"{tip!r} expected in clusters.acromion")
    hand = (lm["mcp2"], lm["mcp5"])
    return AnatomicalMarkerSet(
        name=name,
        side=side,
        pelvis=(
            pelvis["left_asis"],
            pelvis["right_asis"],
            pelvis["left_psis"],
            pelvis["right_psis"],
        ),
        thorax=(thorax["ij"], thorax["px"], thorax["c7"], thorax["t8"]),
        epicondyles=(lm["lateral_epicondyle"], lm["medial_epicondyle"]),
        styloids=(lm["radial_styloid"], lm["ulnar_styloid"]),
        hand=(lm["wrist"], *hand) if "wrist" in lm else hand,
        acromion=(tip, *(m for m in acromion if m != tip)),
        humerus=humerus,
    )


def markerset_toml(sets: Mapping[str, AnyMarkerSet], name: str) -> str:
    """One TOML file holding ``sets`` (by side) in the schema of :func:`parse_markerset`, every
    name written out (a lab's ``markerset.toml``; :func:`read_markerset_file` reads it back to
    equal sets)."""

    def q(v: str) -> str:
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'

    def lst(vs: Sequence[str]) -> str:
        return "[" + ", ".join(q(v) for v in vs) + "]"

    families = {"clusters" if isinstance(m, MarkerSet) else "anatomical" for m in sets.values()}
    if len(families) != 1:
        raise MarkerSetError(name, "expected sets of one family")
    lines = [f"schema = {SCHEMA}", f"name = {q(name)}", f"family = {q(families.pop())}", ""]
    for side, ms in sets.items():
        lines.append(f"[{side}]")
        if isinstance(ms, MarkerSet):
            static = [r for r in ms.landmarks if r in ms.static_only]
            lines += [f"static_only = {lst(static)}"]
            lines += [f"contralateral_acromion = {lst(ms.contralateral_acromion)}", ""]
            lines.append(f"[{side}.clusters]")
            lines += [f"{seg} = {lst(names)}" for seg, names in ms.clusters.items()]
            lines += ["", f"[{side}.landmarks]"]
            lines += [f"{role} = {q(m)}" for role, m in ms.landmarks.items()]
        else:
            lines.append(f"[{side}.pelvis]")
            lines += [f"{k} = {q(v)}" for k, v in zip(ANATOMICAL_PELVIS, ms.pelvis, strict=True)]
            lines += ["", f"[{side}.thorax]"]
            lines += [f"{k} = {q(v)}" for k, v in zip(ANATOMICAL_THORAX, ms.thorax, strict=True)]
            lines += ["", f"[{side}.landmarks]", f"acromion_tip = {q(ms.acromion[0])}"]
            lines += [f"lateral_epicondyle = {q(ms.epicondyles[0])}"]
            lines += [f"medial_epicondyle = {q(ms.epicondyles[1])}"]
            lines += [
                f"radial_styloid = {q(ms.styloids[0])}",
                f"ulnar_styloid = {q(ms.styloids[1])}",
            ]
            if len(ms.hand) == 3:
                lines.append(f"wrist = {q(ms.hand[0])}")
            lines += [f"mcp2 = {q(ms.hand[-2])}", f"mcp5 = {q(ms.hand[-1])}"]
            lines += ["", f"[{side}.clusters]", f"acromion = {lst(ms.acromion)}"]
            lines.append(f"humerus = {lst(ms.humerus)}")
        lines.append("")
    return "\n".join(lines)


def ue_adl_markerset(side: Side = "R") -> MarkerSet:
    """The UE ADL marker set of one arm (``"R"`` or ``"L"``), read from the shipped
    ``ue_adl_R.toml`` / ``ue_adl_L.toml`` (the one source of its names).

    Raises:
        ValueError: ``side`` is not ``"R"`` or ``"L"``.
    """
    if side not in ("R", "L"):
        raise ValueError(f"side: expected 'R' or 'L', got {side!r}")
    ms = _shipped(f"ue_adl_{side}")[side]
    assert isinstance(ms, MarkerSet)
    return ms


@cache
def _shipped(name: str) -> dict[str, AnyMarkerSet]:
    return read_markerset_file(SHIPPED_DIR / f"{name}.toml")


def _box_lifting() -> AnatomicalMarkerSet:
    ms = _shipped("pyomeca_boxlifting")["R"]
    assert isinstance(ms, AnatomicalMarkerSet)
    return ms


#: The pyomeca box-lifting set (right arm), read from the shipped ``pyomeca_boxlifting.toml``.
#: ``INDEX``/``LASTC`` are the second and fifth metacarpal heads of the Wu model's hand;
#: ``WRIST`` sits on the dorsal wrist.
BOX_LIFTING = _box_lifting()
