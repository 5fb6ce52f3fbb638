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

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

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


def ue_adl_markerset(side: Side = "R") -> MarkerSet:
    """The UE ADL marker set of one arm (``"R"`` or ``"L"``).

    Raises:
        ValueError: ``side`` is not ``"R"`` or ``"L"``.
    """
    if side not in ("R", "L"):
        raise ValueError(f"side: expected 'R' or 'L', got {side!r}")
    other = "L" if side == "R" else "R"

    def four(stem: str, s: str = side) -> tuple[str, ...]:
        return tuple(f"{s}{stem}{k}" for k in range(1, 5))

    return MarkerSet(
        name=f"ue_adl_{side}",
        side=side,
        clusters={
            "thorax": ("STRN", *four("SHO", other)),
            "acromion": four("SHO"),
            "humerus": four("UAR"),
            "forearm": four("LAR"),
            "hand": four("HAN"),
        },
        landmarks={
            "sternum": "STRN",
            "greater_tubercle": f"{side}GTH",
            "lateral_epicondyle": f"{side}LEP",
            "medial_epicondyle": f"{side}MEP",
            "radial_styloid": f"{side}SPR",
            "ulnar_styloid": f"{side}SPU",
            "metacarpal": f"{side}FB",
            "thumb": f"{side}THUM",
            "fingertip": f"{side}FTP",
        },
        static_only=frozenset(
            {
                "greater_tubercle",
                "lateral_epicondyle",
                "medial_epicondyle",
                "radial_styloid",
                "ulnar_styloid",
            }
        ),
        acromion=four("SHO"),
        contralateral_acromion=four("SHO", other),
    )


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
        hand: ``(wrist dorsum, index MCP, little-finger MCP)`` markers: the hand's long axis runs
            from the wrist centre to the MCP midpoint, its lateral axis from little to index.
        acromion: Acromion/scapula markers (a cluster for the SCoRE shoulder centre).
        humerus: Humerus technical markers (for the functional shoulder centre).
    """

    name: str
    side: Side
    pelvis: tuple[str, str, str, str]
    thorax: tuple[str, str, str, str]
    epicondyles: tuple[str, str]
    styloids: tuple[str, str]
    hand: tuple[str, str, str]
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


#: The pyomeca box-lifting set (right arm). ``INDEX``/``LASTC`` are the second and fifth
#: metacarpal heads of the Wu model's hand; ``WRIST`` sits on the dorsal wrist.
BOX_LIFTING = AnatomicalMarkerSet(
    name="pyomeca_boxlifting",
    side="R",
    pelvis=("ASISl", "ASISr", "PSISl", "PSISr"),
    thorax=("STER", "XIPH", "T1", "T10"),
    epicondyles=("EPICl", "EPICm"),
    styloids=("STYLr", "STYLu"),
    hand=("WRIST", "INDEX", "LASTC"),
    acromion=("ACRO_tip", "SCAP_AA", "SCAP_CP", "CLAV_AC"),
    humerus=("DELT", "ARMl", "ARMm", "ARMp_up", "ARMp_do", "EPICl", "EPICm"),
)
