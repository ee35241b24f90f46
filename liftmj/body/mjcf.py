"""The MJCF builder: the template scaled to one subject and load, and the qpos <-> paper map.

`build_spec` reads the MJCF template (`models/mjcf/lifter.xml`, shipped inside the package
as `liftmj._mjcf`) and scales every length, mass, centre of mass and inertia to the subject
with `mujoco.MjSpec`; `liftmj.body.Body` owns the compiled models (nothing else builds one).
`qpos = 0` is upright standing; the joint axes make positive qpos increase the paper's angle,
so `paper = qpos + upright` and joint moments from MuJoCo are already in the paper's sign
convention (positive acts to increase the angle).

Besides the model's own joints, `build_spec` can add zero-motion joints whose inverse-dynamics
forces are loads the analysis needs: three planar joints under the foot (the ground reaction,
hence the centre of pressure) and, at L5/S1, a hinge (when pelvis and thorax are welded) and
two slides along the thorax's axes (the net L5/S1 moment and reaction force). Held at zero
motion they leave every other joint's moment unchanged.
"""

from __future__ import annotations

from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from xml.etree import ElementTree

import mujoco
import numpy as np

from liftmj.body import anthropometry
from liftmj.task import JOINTS, Load, Subject

#: Paper angle (deg) of each joint in the qpos = 0 posture: upright, arms hanging, straight.
UPRIGHT_DEG: dict[str, float] = {"ankle": 90.0, "knee": 180.0, "hip": 180.0, "lumbar": 180.0,
                                 "shoulder": 0.0, "elbow": 180.0}

#: Paper angles (rad) of the qpos = 0 posture of the paper's five joints.
UPRIGHT_RAD = np.radians([UPRIGHT_DEG[j] for j in JOINTS])

#: Names of the extra planar joints of the ground-reaction variants (see `build_spec`).
GROUND_JOINTS: tuple[str, ...] = ("ground_x", "ground_z", "ground_pitch")

#: Names of the zero-motion joints at L5/S1 of the analysis variant: the hinge (only when
#: pelvis and thorax are welded; else the model's `lumbar` joint) and the shear (thorax x,
#: forward) and compression (thorax z, along the spine) slides.
L5S1_HINGE = "l5s1_pitch"
L5S1_SLIDES: tuple[str, ...] = ("l5s1_x", "l5s1_z")

#: Bodies in chain order; each one's frame origin is a joint centre (the load's is the grip).
CHAIN: tuple[str, ...] = ("shank", "thigh", "pelvis", "thorax", "upper_arm", "forearm", "load")

TEMPLATE = "lifter.xml"

#: Radius of the drawn head as a fraction of stature (drawing only, not used in any number).
HEAD_DRAWING_RADIUS = 0.06


def template_path(name: str = TEMPLATE) -> Path:
    """Locate an MJCF template, in an installed package or in a source checkout."""
    packaged = resources.files("liftmj").joinpath("_mjcf", name)
    if packaged.is_file():
        return Path(str(packaged))
    source = Path(__file__).resolve().parents[2] / "models" / "mjcf" / name
    if source.is_file():
        return source
    raise FileNotFoundError(
        f"MJCF template {name!r} not found in the liftmj package or in {source.parent}; "
        "reinstall liftmj (pip install .) so that its models/mjcf templates are shipped"
    )


def upright_rad(joints: Sequence[str] = JOINTS) -> np.ndarray:
    """Paper angles (rad) of the qpos = 0 posture of the given joints, (n,)."""
    return np.radians([UPRIGHT_DEG[j] for j in joints])


def paper_to_qpos(theta_rad: np.ndarray, joints: Sequence[str] = JOINTS) -> np.ndarray:
    """Paper angles (..., n) rad -> MuJoCo qpos (..., n) rad (velocities: identity)."""
    return np.asarray(theta_rad) - upright_rad(joints)


def qpos_to_paper(qpos: np.ndarray, joints: Sequence[str] = JOINTS) -> np.ndarray:
    """MuJoCo qpos (..., n) rad -> paper angles (..., n) rad."""
    return np.asarray(qpos) + upright_rad(joints)


def _xz(v: tuple[float, float]) -> list[float]:
    return [v[0], 0.0, v[1]]


def _set_segment(body: mujoco.MjsBody, geom: mujoco.MjsGeom | None,
                 seg: anthropometry.Segment) -> None:
    body.explicitinertial = True
    body.mass = seg.mass_kg
    body.ipos = _xz(seg.com_m)
    # Only the sagittal (y) inertia acts in a planar motion; the others are set so that
    # MuJoCo's triangle inequality holds (a slender segment about its long axis).
    body.inertia = [seg.inertia_kg_m2, seg.inertia_kg_m2, 0.1 * seg.inertia_kg_m2]
    if geom is not None:
        # Drawn capsules are one side's limb (the lumped radius would look bloated).
        geom.fromto = [0.0, 0.0, 0.0, *_xz(seg.end_m)]
        geom.size = [seg.radius_m, 0.0, 0.0]


def build_spec(body: anthropometry.Anthropometry, subject: Subject, load: Load, *,
               lumbar: bool = False, ground_reaction: bool = False,
               l5s1_reaction: bool = False, drawing: bool = True) -> mujoco.MjSpec:
    """Scale the template to a subject and load.

    Args:
        body: The subject's segments and landmarks (`anthropometry.scaled`).
        subject: The subject (its stature frames the camera and sizes the foot).
        load: The box at the grip: a point mass (the box is held level and does not turn).
        lumbar: Add the `lumbar` hinge between pelvis and thorax at L5/S1 (and its motor).
        ground_reaction: Add planar joints (slide x, slide z, hinge about y, all at the
            world origin) under the foot; their inverse-dynamics forces at zero foot motion
            are the ground reaction on the foot.
        l5s1_reaction: Add zero-motion joints at L5/S1 (`L5S1_HINGE` unless `lumbar`, and
            `L5S1_SLIDES`): their inverse-dynamics forces are the net moment and the
            reaction force the pelvis exerts on the thorax, in the thorax's axes.
        drawing: Keep the drawing elements (geoms, sites, lights, cameras, materials,
            textures) and the motors.
            Without them the bodies, joints and inertias, and so every dynamics quantity
            liftmj reads, are the same (geoms carry no mass here and contacts are off), and
            the forward pass that the optimiser runs tens of thousands of times is cheaper.

    Returns:
        An uncompiled spec; `spec.compile()` gives the model.
    """
    spec = mujoco.MjSpec.from_file(str(template_path()))
    seg = body.segments
    foot = spec.body("foot")
    foot.explicitinertial = True
    foot.mass = body.foot.mass_kg
    foot.ipos = _xz(body.foot.com_m)
    foot_inertia = body.foot.inertia_kg_m2
    foot.inertia = [0.1 * foot_inertia, foot_inertia, foot_inertia]
    length = body.toe_m + body.heel_m
    width = anthropometry.table()["lengths"]["foot_width"] * subject.stature_m
    for name in ("foot", "base_of_support"):
        element = spec.geom(name) if name == "foot" else spec.site(name)
        height = 0.5 * body.ankle_height_m if name == "foot" else 0.002
        element.pos = [0.5 * (body.toe_m - body.heel_m), 0.0, height]
        half_width = width if name == "foot" else 2.0 * width
        element.size = [0.5 * length, half_width, height]
    spec.site("heel").pos = [-body.heel_m, 0.0, 0.0]
    spec.site("toe").pos = [body.toe_m, 0.0, 0.0]
    if ground_reaction:
        foot.add_joint(name="ground_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
        foot.add_joint(name="ground_z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
        foot.add_joint(name="ground_pitch", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0])

    # Child body origins sit at the joints: each body starts at its parent's segment end.
    spec.body("shank").pos = [0.0, 0.0, body.ankle_height_m]
    for name, parent in zip(CHAIN[1:], CHAIN[:-1], strict=True):
        spec.body(name).pos = _xz(seg[parent].end_m)
    for name in CHAIN[:-1]:
        _set_segment(spec.body(name), spec.geom(name), seg[name])
    thorax = spec.body("thorax")
    if lumbar:
        thorax.add_joint(name="lumbar", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, -1, 0])
        spec.add_actuator(name="lumbar", target="lumbar",
                          trntype=mujoco.mjtTrn.mjTRN_JOINT, gear=[1, 0, 0, 0, 0, 0])
    if l5s1_reaction:
        if not lumbar:
            thorax.add_joint(name=L5S1_HINGE, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, -1, 0])
        for name, axis in zip(L5S1_SLIDES, ([1, 0, 0], [0, 0, 1]), strict=True):
            thorax.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis)

    # The head is drawn only (its mass is in the thorax's): a sphere whose top is at the
    # stature, above the shoulder, its size a drawing choice.
    head = spec.geom("head")
    head_radius = HEAD_DRAWING_RADIUS * subject.stature_m
    head.size = [head_radius, 0.0, 0.0]
    shoulder = seg["thorax"].end_m
    top_above_shoulder = (1.0 - anthropometry.table()["landmarks"]["shoulder"]) * subject.stature_m
    head.pos = [shoulder[0], 0.0, shoulder[1] + top_above_shoulder - head_radius]

    grip = seg["forearm"].end_m
    spec.site("grip").pos = _xz(grip)
    box = spec.body("load")
    box.explicitinertial = True
    box.mass = load.mass_kg
    box.ipos = [0.0, 0.0, 0.0]
    # A level box does not rotate, so its rotational inertia never enters: a point mass.
    box.inertia = [0.0, 0.0, 0.0]
    spec.site("load").size = [0.25 * min(load.depth_m, load.height_m), 0.0, 0.0]
    # The box's size, for the renderer to draw it level at the load body (depth, width,
    # height; the out-of-plane width is drawn equal to the depth).
    spec.add_numeric(name="load_box", data=[load.depth_m, load.depth_m, load.height_m])

    # Frame the whole body and the reach of the load: about 1.1 statures tall.
    stature = subject.stature_m
    distance = 0.55 * 1.1 * stature / np.tan(np.radians(22.5))
    spec.camera("side").pos = [0.22 * stature, -distance, 0.5 * stature]
    if not drawing:  # materials and textures after the geoms using them (~5 MB of texture)
        for group in (spec.actuators, spec.geoms, spec.sites, spec.lights, spec.cameras,
                      spec.materials, spec.textures):
            for element in list(group):
                spec.delete(element)
    return spec


def _numbers(values: np.ndarray) -> str:
    return " ".join(repr(float(v)) for v in values)


def to_xml(spec: mujoco.MjSpec) -> str:
    """A compiled spec as MJCF text, with every body's pose and inertia at full precision.

    `MjSpec.to_xml` writes 6 significant digits; the dynamics (body positions, masses, COMs
    and inertias) are rewritten with all 17 so that the saved model reproduces liftmj's
    numbers exactly. Drawing sizes stay as written.
    """
    root = ElementTree.fromstring(spec.to_xml())
    for element in root.iter("body"):
        body = spec.body(element.get("name"))
        if element.get("pos") is not None:
            element.set("pos", _numbers(body.pos))
        inertial = element.find("inertial")
        if inertial is not None:
            inertial.set("pos", _numbers(body.ipos))
            inertial.set("mass", repr(float(body.mass)))
            inertial.set("diaginertia", _numbers(body.inertia))
    ElementTree.indent(root)
    return ElementTree.tostring(root, encoding="unicode") + "\n"
