"""The OpenSim twin of liftmj's scaled MuJoCo model (for peer benchmarks and checks).

`build(task)` loads the task's `model.osim` (`liftmj.io.osim_xml`: the fixed-foot MuJoCo model
body by body, the same masses, centres of mass and inertias, the common OpenSim models'
coordinate names and signs) into OpenSim, optionally with one CoordinateActuator per joint.
Nothing is read from the anthropometric tables a second time, so the models cannot drift
apart. `inverse_dynamics` takes and returns liftmj's qpos and moments (each OpenSim
coordinate is sign × qpos, its moment sign × liftmj's).

OpenSim (`pip install opensim`, the `bench` extra) is optional: it is imported only when a
function here is called, with a clear error if it is missing.
"""

from __future__ import annotations

import os
import tempfile
from typing import Any

import numpy as np

from liftmj._opensim import require_opensim
from liftmj.io import interchange
from liftmj.io.osim_xml import ROTATION, model_osim
from liftmj.motion.chain import OPENSIM_COORDINATES
from liftmj.task import JOINTS, Task


def coordinate_path(joint: str) -> str:
    """Model path of a liftmj joint's coordinate value state (`/jointset/<j>/<coord>/value`;
    the coordinate is `osim_xml.coordinate_sign(joint)` × qpos)."""
    return f"/jointset/{joint}/{OPENSIM_COORDINATES[joint][0]}/value"


def build(
    task: Task,
    *,
    actuators: bool = False,
    optimal_force: float = 1.0,
    control_limit_Nm: float = 5000.0,
    ranges: bool = True,
) -> Any:
    """The OpenSim model (`opensim.Model`, initialised) of a task's subject and load.

    Args:
        task: Subject and load (and the joint ranges, if `ranges`).
        actuators: Add one CoordinateActuator per joint (named after the joint, acting on
            its coordinate), so that the control u is the coordinate's moment
            u × optimal_force in N·m (`osim_xml.coordinate_sign(joint)` × liftmj's moment).
        optimal_force: The actuators' optimal force (1: control = moment in N·m).
        control_limit_Nm: Actuator control bounds ±this (in control units).
        ranges: Set each coordinate's range to the task's joint range; otherwise ±2π.

    Returns:
        The model after `initSystem()`.
    """
    osim = require_opensim()
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "model.osim")
        with open(path, "w", encoding="utf-8") as f:
            f.write(model_osim(task, ranges=ranges))
        model = osim.Model(path)
    if actuators:
        for jname in task.joints:
            act = osim.CoordinateActuator(OPENSIM_COORDINATES[jname][0])
            act.setName(jname)
            act.setOptimalForce(optimal_force)
            act.setMinControl(-control_limit_Nm)
            act.setMaxControl(control_limit_Nm)
            model.addForce(act)
    model.finalizeConnections()
    model.initSystem()
    return model


def inverse_dynamics(model: Any, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray, *,
                     joints: tuple[str, ...] = JOINTS) -> np.ndarray:
    """OpenSim's inverse dynamics at states in MuJoCo coordinates, (k, n) each -> (k, n) N·m
    in liftmj's sign.

    Uses `opensim.InverseDynamicsSolver`. Actuators (if any) get zero controls, so the
    result is the net joint moment. Columns are in `joints` order (mapped from OpenSim's
    multibody-tree order of the mobilities by name).
    """
    osim = require_opensim()
    state = model.initSystem()
    coords = [model.getCoordinateSet().get(OPENSIM_COORDINATES[j][0]) for j in joints]
    signs = interchange.coordinate_signs(joints)
    qpos, qvel, qacc = signs * qpos, signs * qvel, signs * qacc
    order = _mobility_order(state, coords)
    solver = osim.InverseDynamicsSolver(model)
    if model.getNumControls():
        model.realizeVelocity(state)
        model.setControls(state, osim.Vector(model.getNumControls(), 0.0))
    out = np.empty((len(qpos), len(joints)))
    for i in range(len(qpos)):
        for c, q, u in zip(coords, qpos[i], qvel[i], strict=True):
            c.setValue(state, float(q), False)
            c.setSpeedValue(state, float(u))
        model.realizeVelocity(state)
        udot = osim.Vector(len(joints), 0.0)
        for k, a in zip(order, qacc[i], strict=True):
            udot.set(k, float(a))
        tau = solver.solve(state, udot)
        out[i] = [tau.get(k) for k in order]
    return signs * out


def _mobility_order(state: Any, coords: list[Any]) -> list[int]:
    """Index in the system's u vector of each coordinate (found by tagging the speeds)."""
    for i, c in enumerate(coords):
        c.setSpeedValue(state, float(i + 1))
    u = state.getU()
    tags = [round(u.get(k)) for k in range(u.size())]
    return [tags.index(i + 1) for i in range(len(coords))]


__all__ = ["ROTATION", "build", "coordinate_path", "inverse_dynamics", "require_opensim"]
