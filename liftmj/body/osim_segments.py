"""A subject's own segment parameters, read from their OpenSim model (`--segments FILE.osim`).

Motion-capture pipelines such as OpenCap and AddBiomechanics give each subject a scaled (and
mass-fitted) OpenSim model; its segment masses, centres of mass, inertias and joint centres
are the subject's, where the published tables give a population average. This module lumps
that model's bodies onto liftmj's segments (both sides together) in the model's default pose
(every coordinate 0: standing upright, feet flat, which is liftmj's qpos = 0), in the
sagittal plane (OpenSim x forward, y up → liftmj x forward, z up):

| liftmj segment | OpenSim bodies (Rajagopal / Lai-Uhlrich / gait2392 names, or liftmj's own) |
|---|---|
| foot | calcn, talus, toes (foot) |
| shank | tibia (shank) |
| thigh | femur, patella (thigh) |
| pelvis | pelvis |
| thorax | torso (thorax) |
| upper_arm | humerus (upper_arm) |
| forearm | ulna, radius, hand (forearm) |

Each segment's frame has its origin at its lower joint (ankle, knee, hip, L5/S1 = the
torso's joint, shoulder, elbow) and its end at the next (the forearm's at the hand's centre
of mass, the grip); each joint centre is where the model's joint places its child body's
frame. Only the sagittal inertia (about the ground's z axis in the default pose) enters.
The foot's placement on the floor (ankle height, heel, toe) and the barrier radii stay the
table's: a joint-angle model holds no floor.

OpenSim is needed to read the file (`liftmj._opensim`).
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from liftmj._check import file_error
from liftmj._frozen import FrozenMap
from liftmj._opensim import require_opensim
from liftmj.body.anthropometry import SEGMENTS, Anthropometry, Segment, Table, lump

#: liftmj segment -> the OpenSim bodies lumped into it (either side's `_r` / `_l`, or bare).
BODIES: dict[str, tuple[str, ...]] = {
    "foot": ("calcn", "talus", "toes", "foot"),
    "shank": ("tibia", "shank"),
    "thigh": ("femur", "patella", "thigh"),
    "pelvis": ("pelvis",),
    "thorax": ("torso", "thorax"),
    "upper_arm": ("humerus", "upper_arm"),
    "forearm": ("ulna", "radius", "hand", "forearm"),
}
#: liftmj segment -> the body whose joint places the segment's origin (its lower joint).
#: (liftmj's own model.osim is rooted at the foot, so its leg joints' children are the
#: proximal bodies: its hip's child is the pelvis.)
ORIGIN: dict[str, str] = {"shank": "talus|shank", "thigh": "tibia|thigh",
                          "pelvis": "femur|pelvis", "thorax": "torso|thorax",
                          "upper_arm": "humerus|upper_arm", "forearm": "ulna|forearm"}

_FIX = ("give the subject's scaled OpenSim model (.osim) with Rajagopal, Lai-Uhlrich or "
        "gait2392 body names")


def _stem(name: str) -> str:
    return name[:-2] if name.endswith(("_r", "_l")) else name


@dataclasses.dataclass(frozen=True)
class _Part:
    mass_kg: float
    com: np.ndarray  # (2,) ground, m
    inertia: float  # about its own COM, ground z, kg m²


def _parts(model, state) -> dict[str, list[_Part]]:
    """Every body's mass, COM and sagittal inertia in the default pose, by name stem."""
    out: dict[str, list[_Part]] = {}
    for i in range(model.getBodySet().getSize()):
        body = model.getBodySet().get(i)
        com = body.findStationLocationInGround(state, body.getMassCenter())
        rot = body.getTransformInGround(state).R()
        r = np.array([[rot.get(a, b) for b in range(3)] for a in range(3)])
        moments, products = body.getInertia().getMoments(), body.getInertia().getProducts()
        tensor = np.array([[moments.get(0), products.get(0), products.get(1)],
                           [products.get(0), moments.get(1), products.get(2)],
                           [products.get(1), products.get(2), moments.get(2)]])
        inertia = float((r @ tensor @ r.T)[2, 2])
        out.setdefault(_stem(body.getName()), []).append(
            _Part(float(body.getMass()), np.array([com.get(0), com.get(1)]), inertia))
    return out


def _joint_centres(model, state) -> dict[str, np.ndarray]:
    """Where each body's joint places it, (2,) ground m, averaged over the sides, by stem."""
    found: dict[str, list[np.ndarray]] = {}
    for i in range(model.getJointSet().getSize()):
        joint = model.getJointSet().get(i)
        child = joint.getChildFrame()
        p = child.getPositionInGround(state)
        found.setdefault(_stem(child.findBaseFrame().getName()), []).append(
            np.array([p.get(0), p.get(1)]))
    return {k: np.mean(v, axis=0) for k, v in found.items()}


def _combine(parts: list[_Part]) -> _Part:
    """One rigid part of several (`anthropometry.lump`)."""
    mass, com, inertia = lump([(p.mass_kg, (float(p.com[0]), float(p.com[1])), p.inertia)
                               for p in parts])
    return _Part(mass, np.array(com), inertia)


def _lumped(path: str, parts: dict[str, list[_Part]], segment: str) -> _Part:
    chosen = [p for stem in BODIES[segment] for p in parts.get(stem, [])]
    if not chosen:
        raise file_error("segments", path, f"no body for liftmj's {segment} (looked for "
                         f"{', '.join(BODIES[segment])}, with _r / _l)", _FIX)
    return _combine(chosen)


def _centre(path: str, centres: dict[str, np.ndarray], which: str) -> np.ndarray:
    for stem in which.split("|"):
        if stem in centres:
            return centres[stem]
    raise file_error("segments", path, f"no joint for the body {which.split('|')[0]}", _FIX)


def read_segments(path: str | os.PathLike[str], table: Anthropometry) -> Anthropometry:
    """A subject's segments from their OpenSim model, on a table body's foot and radii.

    Args:
        path: The .osim file.
        table: The table body of the same subject (its foot placement and barrier radii).

    Returns:
        The lumped segments (`Table.OSIM`).

    Raises:
        FileFormatError: the file does not load in OpenSim or lacks a body or joint.
    """
    name = os.fspath(path)
    osim = require_opensim("reading a subject's segments from an OpenSim model")
    try:
        model = osim.Model(name)
        state = model.initSystem()
        coordinates = model.getCoordinateSet()
        for i in range(coordinates.getSize()):  # the default pose is every coordinate at 0
            coordinates.get(i).setValue(state, 0.0, False)
        model.realizePosition(state)
    except Exception as e:  # OpenSim reports every problem as a RuntimeError
        raise file_error("segments", name, f"does not load in OpenSim ({str(e).splitlines()[0]})",
                         _FIX) from None
    parts, centres = _parts(model, state), _joint_centres(model, state)
    joint = {seg: _centre(name, centres, ORIGIN[seg]) for seg in SEGMENTS}
    # The grip: the hand's centre of mass (liftmj's own model: where its load is welded).
    if "load" in centres:
        grip = centres["load"]
    elif "hand" in parts:
        grip = _combine(parts["hand"]).com
    else:
        raise file_error("segments", name, "no hand body (nor a load) to place the grip", _FIX)
    ends = {"shank": joint["thigh"], "thigh": joint["pelvis"], "pelvis": joint["thorax"],
            "thorax": joint["upper_arm"], "upper_arm": joint["forearm"], "forearm": grip}
    segments = {}
    for seg in SEGMENTS:
        part = _lumped(name, parts, seg)
        origin = joint[seg]
        segments[seg] = Segment(seg, part.mass_kg, tuple(part.com - origin), part.inertia,
                                tuple(ends[seg] - origin), table.segments[seg].radius_m)
    foot = _lumped(name, parts, "foot")
    ankle = joint["shank"]
    foot_seg = dataclasses.replace(
        table.foot, mass_kg=foot.mass_kg, inertia_kg_m2=foot.inertia,
        com_m=(float(foot.com[0] - ankle[0]),
               float(table.ankle_height_m + foot.com[1] - ankle[1])))
    pelvis, thorax = segments["pelvis"], segments["thorax"]
    trunk = _combine([_lumped(name, parts, "pelvis"), _lumped(name, parts, "thorax")])
    thn = Segment("trunk_head_neck", trunk.mass_kg, tuple(trunk.com - joint["pelvis"]),
                  trunk.inertia, tuple(np.add(pelvis.end_m, thorax.end_m)), 0.0)
    return Anthropometry(table=Table.OSIM, segments=FrozenMap(segments), foot=foot_seg,
                         ankle_height_m=table.ankle_height_m, heel_m=table.heel_m,
                         toe_m=table.toe_m, grip_m=segments["forearm"].length_m,
                         trunk_head_neck=thn)
