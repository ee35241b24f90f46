"""Segment lengths, masses, centres of mass and inertias from stature, body mass and gender.

All numbers come from `liftmj/data/anthropometry.toml`; this module does the arithmetic. The
model is sagittally symmetric, so the two legs and the two arms are lumped: limb masses and
inertias are doubled, and the lumped segments add up to the whole body mass.

Two tables (`Table`): Winter's Table 4.1 (Dempster's data; the default) and de Leva's
(1996) adjusted Zatsiorsky–Seluyanov parameters (gender-specific; the women's rounded mass
percentages sum to 99.99 %, so de Leva masses are divided by their sum). Both place the
joints at Drillis & Contini's landmark heights. Every segment's frame has its origin at its
lower (or, for the arms, upper) joint, x forward and z along the segment, as when standing
upright; a segment's `com_m` and `end_m` (the next joint) are in that frame.

The trunk is split at L5/S1 into a pelvis (hip to L5/S1) and a thorax (L5/S1 to the
shoulder, with head and neck; the arms are their own segments). Neither table has an L5/S1
landmark, so the split follows the data file: L5/S1 at Dumas et al.'s (2007) pelvis length,
bridged to stature through de Leva's trunk length, in Reed et al.'s (1999) direction; the
pelvis's mass from the table (Winter) or Dumas (de Leva), its COM and radius of gyration from
Dumas; the thorax is the rest of the published trunk-head-neck, its COM and inertia derived
so that pelvis and thorax together have exactly the published trunk-head-neck mass, COM and
inertia. When the two are welded (the paper's 5-link model) the trunk is therefore the
published one, whatever the split.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import math
import tomllib
from collections.abc import Mapping, Sequence
from importlib import resources
from typing import Any

from liftmj._frozen import FrozenMap
from liftmj.task import Gender

#: The moving segments, proximal to distal (pelvis and thorax may be welded together).
SEGMENTS: tuple[str, ...] = ("shank", "thigh", "pelvis", "thorax", "upper_arm", "forearm")

#: Segments that exist twice in the body and are lumped in the model.
_PAIRED = frozenset({"foot", "shank", "thigh", "upper_arm", "forearm"})

#: Density used to give limb segments a thickness (kg/m^3); a modelling choice (data file).
SEGMENT_DENSITY_KG_M3 = 1000.0

Vec = tuple[float, float]


class Table(enum.StrEnum):
    """The segment-parameter table."""

    WINTER = "winter"
    DE_LEVA = "de-leva"
    OSIM = "osim"  # a subject's own OpenSim model (`liftmj.body.osim_segments`)


@functools.cache
def table() -> dict[str, Any]:
    """The anthropometric data file, parsed (cached; treat as read-only)."""
    text = resources.files("liftmj").joinpath("data/anthropometry.toml").read_text("utf-8")
    return tomllib.loads(text)


@dataclasses.dataclass(frozen=True)
class Segment:
    """One lumped rigid segment of the planar model, in its own frame (see the module).

    Attributes:
        name: Segment name (`SEGMENTS` or `foot`).
        mass_kg: Mass of both sides together.
        com_m: Centre of mass (x forward, z along the segment), m.
        inertia_kg_m2: Moment of inertia about the COM, about the sagittal axis.
        end_m: The next joint (or the grip, for the forearm; the toe for the foot), m.
        radius_m: Thickness used for drawing and for the load-penetration check.
    """

    name: str
    mass_kg: float
    com_m: Vec
    inertia_kg_m2: float
    end_m: Vec
    radius_m: float

    @property
    def length_m(self) -> float:
        """Joint-to-joint length (for the forearm: elbow to grip)."""
        return math.hypot(*self.end_m)


@dataclasses.dataclass(frozen=True)
class Anthropometry:
    """Segments and landmarks of one subject.

    Attributes:
        table: The table the segments come from.
        segments: The moving segments, by name (`SEGMENTS`; read-only).
        foot: The lumped feet (fixed to the ground; frame origin on the floor below the
            ankle).
        ankle_height_m: Height of the ankle joint above the floor.
        heel_m: Heel position, metres behind the ankle (positive number).
        toe_m: Toe position, metres ahead of the ankle.
        grip_m: Distance from the elbow to the grip (the hand's centre of mass).
        trunk_head_neck: Pelvis and thorax together, in the pelvis frame (the published
            trunk-head-neck segment; its `end_m` is the shoulder).
    """

    table: Table
    segments: Mapping[str, Segment]
    foot: Segment
    ankle_height_m: float
    heel_m: float
    toe_m: float
    grip_m: float
    trunk_head_neck: Segment

    @property
    def mass_kg(self) -> float:
        """Total body mass of the lumped model (kg)."""
        return self.foot.mass_kg + sum(s.mass_kg for s in self.segments.values())


def _cylinder_radius(name: str, mass_kg: float, length_m: float) -> float:
    """Radius of a water-density cylinder of one side's mass and the segment's length."""
    sides = 2.0 if name in _PAIRED else 1.0
    return math.sqrt(mass_kg / (sides * SEGMENT_DENSITY_KG_M3 * math.pi * length_m))


def _limb(name: str, mass_kg: float, com_from_origin: float, gyration: float,
          length_m: float, up: float) -> Segment:
    """A straight limb segment along ±z (up = +1 legs, -1 arms) of the given length."""
    return Segment(name, mass_kg, (0.0, up * com_from_origin * length_m),
                   mass_kg * (gyration * length_m) ** 2, (0.0, up * length_m),
                   _cylinder_radius(name, mass_kg, length_m))


def lump(parts: Sequence[tuple[float, Vec, float]]) -> tuple[float, Vec, float]:
    """Rigid parts as one: total mass (kg), common COM (m) and the sagittal inertia about it
    (kg·m², the parallel-axis theorem).

    Args:
        parts: (mass kg, COM [x, z] m, inertia about its own COM kg·m²) of each part, all
            in one frame.
    """
    mass = sum(m for m, _, _ in parts)
    com = (sum(m * c[0] for m, c, _ in parts) / mass, sum(m * c[1] for m, c, _ in parts) / mass)
    inertia = sum(i + m * ((c[0] - com[0]) ** 2 + (c[1] - com[1]) ** 2) for m, c, i in parts)
    return mass, com, inertia


def _combine(name: str, parts: list[tuple[float, Vec, float]], end_m: Vec,
             radius_m: float) -> Segment:
    """One rigid segment of parts (mass, COM, inertia about own COM) in one frame."""
    return Segment(name, *lump(parts), end_m, radius_m)


#: de Leva's segments of one side and the unpaired ones: their masses make up the body.
_DE_LEVA_PAIRED = ("thigh", "shank", "foot", "upper_arm", "forearm", "hand")
_DE_LEVA_SINGLE = ("trunk", "head")


def _de_leva_mass_share(g: str) -> float:
    """Sum of de Leva's mass percentages / 100 (both sides): 1.0000 for men, 0.9999 for
    women, whose rows are rounded; masses are divided by it so the model weighs the subject."""
    dl = table()["de_leva"]
    return (2 * sum(dl[r]["mass"][g] for r in _DE_LEVA_PAIRED)
            + sum(dl[r]["mass"][g] for r in _DE_LEVA_SINGLE)) / 100.0


def _gender_key(gender: Gender) -> str:
    return "f" if gender is Gender.FEMALE else "m"


def _l5s1(stature_m: float, g: str) -> Vec:
    """L5/S1 relative to the hip in the (upright) pelvis frame, m (see the data file)."""
    split = table()["trunk_split"]
    ref = table()["de_leva"]
    ratio = split["dumas_pelvis_length_mm"][g] / (split["dumas_pelvis_length_mm"][g]
                                                  + split["dumas_thorax_length_mm"][g])
    length = ratio * ref["trunk"]["length_mm"][g] / ref["reference"]["stature_mm"][g] * stature_m
    dx, dz = split["reed_l5s1_from_hip_asis_widths"][g]
    norm = math.hypot(dx, dz)
    return (length * dx / norm, length * dz / norm)


def _trunk_head_neck(t: dict[str, Any], mass_kg: float, stature_m: float, g: str,
                     chosen: Table) -> Segment:
    """The published trunk + head + neck in the pelvis frame (origin at the hip)."""
    land = t["landmarks"]
    shoulder = (0.0, (land["shoulder"] - land["hip"]) * stature_m)
    if chosen is Table.WINTER:
        row = t["winter"]["trunk_head_neck"]
        length = shoulder[1]
        m = row["mass"] * mass_kg
        return Segment("trunk_head_neck", m, (0.0, row["com"] * length),
                       m * (row["gyration"] * length) ** 2, shoulder, 0.0)
    dl = t["de_leva"]
    scale = stature_m / dl["reference"]["stature_mm"][g]
    trunk_len = dl["trunk"]["length_mm"][g] * scale
    head_len = dl["head"]["length_mm"][g] * scale
    parts = []
    for row, bottom, length in ((dl["trunk"], 0.0, trunk_len),
                                (dl["head"], trunk_len, head_len)):
        m = row["mass"][g] / 100.0 / _de_leva_mass_share(g) * mass_kg
        # trunk COM from the cervicale (its top), head COM from the vertex (its top)
        z = bottom + (1.0 - row["com"][g] / 100.0) * length
        parts.append((m, (0.0, z), m * (row["gyration"][g] / 100.0 * length) ** 2))
    return _combine("trunk_head_neck", parts, shoulder, 0.0)


def _split_trunk(thn: Segment, pelvis_mass: float, stature_m: float, g: str
                 ) -> tuple[Segment, Segment]:
    """Pelvis and thorax whose union is `thn` (see the module docstring)."""
    split = table()["trunk_split"]
    depths = table()["depths"]
    l5s1 = _l5s1(stature_m, g)
    length = math.hypot(*l5s1)
    up = (l5s1[0] / length, l5s1[1] / length)
    forward = (up[1], -up[0])
    cx, cy = (v / 100.0 for v in split["dumas_pelvis_com_percent"][g])
    com_p = (l5s1[0] + length * (cx * forward[0] + cy * up[0]),
             l5s1[1] + length * (cx * forward[1] + cy * up[1]))
    inertia_p = pelvis_mass * (split["dumas_pelvis_gyration_percent"][g] / 100.0 * length) ** 2
    radius_p = (0.5 * depths["buttock_depth_mm"][g] / depths["buttock_stature_mm"][g]
                * stature_m)
    pelvis = Segment("pelvis", pelvis_mass, com_p, inertia_p, l5s1, radius_p)
    m_t = thn.mass_kg - pelvis_mass
    com_t = tuple((thn.mass_kg * thn.com_m[i] - pelvis_mass * com_p[i]) / m_t for i in range(2))

    def offset(m: float, c: tuple[float, ...]) -> float:
        return m * ((c[0] - thn.com_m[0]) ** 2 + (c[1] - thn.com_m[1]) ** 2)

    inertia_t = (thn.inertia_kg_m2 - inertia_p - offset(pelvis_mass, com_p)
                 - offset(m_t, com_t))
    if inertia_t <= 0:
        raise ValueError("the trunk split leaves the thorax no inertia: check the data file")
    radius_t = 0.5 * depths["chest_depth_mm"][g] / depths["chest_stature_mm"][g] * stature_m
    thorax = Segment("thorax", m_t, (com_t[0] - l5s1[0], com_t[1] - l5s1[1]), inertia_t,
                     (thn.end_m[0] - l5s1[0], thn.end_m[1] - l5s1[1]), radius_t)
    return pelvis, thorax


def scaled(mass_kg: float, stature_m: float, *, gender: Gender = Gender.MALE,
           table_name: Table = Table.WINTER) -> Anthropometry:
    """Scale the published fractions to one subject.

    Args:
        mass_kg: Body mass.
        stature_m: Standing height.
        gender: Selects de Leva's (and Dumas's) gender-specific values.
        table_name: The segment-parameter table.

    Returns:
        The subject's lumped segments and landmarks.
    """
    t = table()
    g = _gender_key(gender)
    land, lengths, h = t["landmarks"], t["lengths"], stature_m
    shank_len = (land["knee"] - land["ankle"]) * h
    thigh_len = (land["hip"] - land["knee"]) * h
    upper_len = lengths["upper_arm"] * h
    forearm_len = lengths["forearm"] * h
    foot_len = lengths["foot_length"] * h
    bos = t["base_of_support"]
    heel, toe = bos["heel_behind_ankle"] * h, bos["toe_ahead_of_ankle"] * h
    ankle_height = land["ankle"] * h
    if table_name is Table.WINTER:
        w = t["winter"]

        def limb(name: str, row: str, length: float, up: float) -> Segment:
            r = w[row]
            com = (1.0 - r["com"]) if up > 0 else r["com"]  # legs start at their distal joint
            return _limb(name, 2.0 * r["mass"] * mass_kg, com, r["gyration"], length, up)

        shank = limb("shank", "shank", shank_len, 1.0)
        thigh = limb("thigh", "thigh", thigh_len, 1.0)
        upper = limb("upper_arm", "upper_arm", upper_len, -1.0)
        forearm = limb("forearm", "forearm_hand", forearm_len, -1.0)
        grip = forearm_len + w["hand"]["com"] * lengths["hand"] * h
        forearm = dataclasses.replace(forearm, end_m=(0.0, -grip))
        foot_mass = 2.0 * w["foot"]["mass"] * mass_kg
        foot_com_x = 0.5 * (toe - heel)
        foot_inertia = foot_mass * (w["foot"]["gyration"] * foot_len) ** 2
        pelvis_mass = w["pelvis"]["mass"] * mass_kg
    else:
        dl = t["de_leva"]

        def frac(row: str, key: str) -> float:
            share = _de_leva_mass_share(g) if key == "mass" else 1.0
            return float(dl[row][key][g]) / 100.0 / share

        def limb(name: str, row: str, length: float, up: float) -> Segment:
            com = (1.0 - frac(row, "com")) if up > 0 else frac(row, "com")
            return _limb(name, 2.0 * frac(row, "mass") * mass_kg, com, frac(row, "gyration"),
                         length, up)

        shank = limb("shank", "shank", shank_len, 1.0)
        thigh = limb("thigh", "thigh", thigh_len, 1.0)
        upper = limb("upper_arm", "upper_arm", upper_len, -1.0)
        fore = limb("forearm", "forearm", forearm_len, -1.0)
        hand_len = dl["hand"]["length_mm"][g] / dl["reference"]["stature_mm"][g] * h
        hand_mass = 2.0 * frac("hand", "mass") * mass_kg
        grip = forearm_len + frac("hand", "com") * hand_len
        forearm = _combine("forearm", [
            (fore.mass_kg, fore.com_m, fore.inertia_kg_m2),
            (hand_mass, (0.0, -grip), hand_mass * (frac("hand", "gyration") * hand_len) ** 2),
        ], (0.0, -grip), 0.0)
        forearm = dataclasses.replace(
            forearm, radius_m=_cylinder_radius("forearm", forearm.mass_kg, forearm_len))
        foot_mass = 2.0 * frac("foot", "mass") * mass_kg
        foot_com_x = -heel + frac("foot", "com") * (heel + toe)  # de Leva: from the heel
        foot_inertia = foot_mass * (frac("foot", "gyration") * foot_len) ** 2
        pelvis_mass = t["trunk_split"]["dumas_pelvis_mass"][g] * mass_kg
    thn = _trunk_head_neck(t, mass_kg, h, g, table_name)
    pelvis, thorax = _split_trunk(thn, pelvis_mass, h, g)
    # The feet's COM at half the ankle height (they never move, so this only places the
    # whole-body COM, by millimetres).
    foot = Segment("foot", foot_mass, (foot_com_x, 0.5 * ankle_height), foot_inertia,
                   (toe, 0.0), _cylinder_radius("foot", foot_mass, foot_len))
    return Anthropometry(
        table=table_name,
        segments=FrozenMap({s.name: s for s in (shank, thigh, pelvis, thorax, upper, forearm)}),
        foot=foot,
        ankle_height_m=ankle_height,
        heel_m=heel,
        toe_m=toe,
        grip_m=grip,
        trunk_head_neck=thn,
    )
