"""Inverse dynamics over many sampled states at once, with MuJoCo.

The fast path runs `mujoco.batch.Batch.forward` to the velocity stage on a thread pool and
forms τ = M q̈ + bias − passive in numpy: the same equation `mj_inverse` solves for a model
without constraints, to rounding. It runs on the ground-reaction variant of the model
(`liftmj.model.build_spec(..., ground_reaction=True)`): three planar joints under the foot
held at zero motion, whose generalised forces are the ground's reaction on the foot, so the
centre of pressure comes out of the same call. The five hinge moments equal those of the
fixed-foot `model.xml`.

`joint_reactions` is a slow, exact per-sample path (mj_inverse + mj_rnePostConstraint) for
the reaction forces at the joints, used once per result rather than in the optimiser.
"""

from __future__ import annotations

import dataclasses
import os

import mujoco
import numpy as np
from mujoco import batch

from liftmj.model import GROUND_JOINTS
from liftmj.task import JOINTS

#: Bodies whose frame origins are the joint centres, plus the load (at the grip).
POINT_BODIES: tuple[str, ...] = ("shank", "thigh", "trunk", "upper_arm", "forearm", "load")


@dataclasses.dataclass(frozen=True)
class Kinetics:
    """Inverse-dynamics results at sampled states; leading shape (...) as the input.

    Attributes:
        moment: (..., 5) net joint moments, N·m; positive acts to increase the paper angle.
        ground_force: (..., 2) ground reaction on the foot [x, z], N.
        ground_moment: (...,) ground reaction moment about the y axis through the world
            origin (the floor below the ankle), N·m.
        cop_x: (...,) centre of pressure on the floor, m (x of the zero-moment point).
        com: (..., 2) centre of mass of body and load [x, z], m.
        points: (..., 6, 2) ankle, knee, hip, shoulder, elbow and grip positions [x, z], m.
    """

    moment: np.ndarray
    ground_force: np.ndarray
    ground_moment: np.ndarray
    cop_x: np.ndarray
    com: np.ndarray
    points: np.ndarray

    @property
    def load(self) -> np.ndarray:
        """(..., 2) load centre (the grip) [x, z], m."""
        return self.points[..., -1, :]


class InverseDynamics:
    """Batched inverse dynamics of one ground-reaction model.

    A `Batch` is kept and reused while the number of states stays the same (the optimiser
    calls with one population size); it is rebuilt when that number changes.
    """

    def __init__(self, model: mujoco.MjModel, *, nthread: int | None = None) -> None:
        """Set up index maps.

        Args:
            model: A model built with `ground_reaction=True`.
            nthread: Threads of the batch (default: all CPUs).
        """
        self.model = model
        self.nthread = nthread or os.cpu_count() or 1
        self._ground = np.array([model.joint(j).dofadr[0] for j in GROUND_JOINTS])
        self._hinge = np.array([model.joint(j).dofadr[0] for j in JOINTS])
        self._hinge_q = np.array([model.joint(j).qposadr[0] for j in JOINTS])
        self._bodies = np.array([model.body(b).id for b in POINT_BODIES])
        self._root = model.body("foot").id
        nv = model.nv
        rows = np.repeat(np.arange(nv), model.M_rownnz)
        cols = np.asarray(model.M_colind)
        # τ_i = Σ_e M_e q̈_col(e) [row(e) = i] + Σ_{e off-diagonal} M_e q̈_row(e) [col(e) = i]:
        # two gathers and two one-hot products over the CSR lower triangle.
        self._rows, self._cols = rows, cols
        self._row_hot = np.eye(nv)[rows]
        self._col_hot = np.eye(nv)[cols] * (rows != cols)[:, None]
        self._batch: batch.Batch | None = None
        self._fields: dict[str, np.ndarray] = {}
        self._count = 0

    def _ensure(self, n: int) -> dict[str, np.ndarray]:
        if self._batch is None or self._batch.nsim != n:
            self._batch = batch.Batch(self.model, n, nthread=self.nthread)
            # Bind everything before the first call: a field bound between calls reads zero.
            self._fields = {
                name: self._batch.bind(name)
                for name in ("qpos", "qvel", "M", "qfrc_bias", "qfrc_passive", "subtree_com",
                             "xpos")
            }
            self._fields["qpos"][:] = 0.0
            self._fields["qvel"][:] = 0.0
        return self._fields

    @property
    def samples(self) -> int:
        """States evaluated so far (for the optimiser's dynamics-sample count)."""
        return self._count

    def __call__(self, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray) -> Kinetics:
        """Inverse dynamics of the five lifting joints.

        Args:
            qpos: (..., 5) MuJoCo joint angles of the lifting joints, rad.
            qvel: (..., 5) rad/s.
            qacc: (..., 5) rad/s².

        Returns:
            Moments, ground reaction, centre of pressure, centre of mass and points.
        """
        shape = np.shape(qpos)[:-1]
        n = int(np.prod(shape, dtype=int))
        f = self._ensure(n)
        f["qpos"][:, self._hinge_q] = np.reshape(qpos, (n, -1))
        f["qvel"][:, self._hinge] = np.reshape(qvel, (n, -1))
        assert self._batch is not None
        self._batch.forward(stage=mujoco.mjtStage.mjSTAGE_VEL)
        self._count += n
        acc = np.zeros((n, self.model.nv))
        acc[:, self._hinge] = np.reshape(qacc, (n, -1))
        m = f["M"]
        tau = (m * acc[:, self._cols]) @ self._row_hot + (m * acc[:, self._rows]) @ self._col_hot
        tau += f["qfrc_bias"] - f["qfrc_passive"]
        fx, fz, my = (tau[:, i] for i in self._ground)
        with np.errstate(divide="ignore", invalid="ignore"):
            cop = np.where(np.abs(fz) > 1e-9, -my / fz, np.nan)
        xz = [0, 2]
        return Kinetics(
            moment=tau[:, self._hinge].reshape(*shape, len(JOINTS)),
            ground_force=np.stack([fx, fz], axis=-1).reshape(*shape, 2),
            ground_moment=my.reshape(shape),
            cop_x=cop.reshape(shape),
            com=f["subtree_com"][:, self._root][:, xz].reshape(*shape, 2),
            points=f["xpos"][:, self._bodies][:, :, xz].reshape(*shape, len(POINT_BODIES), 2),
        )


def joint_reactions(
    model: mujoco.MjModel, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray
) -> np.ndarray:
    """Reaction forces at the joints, from the parent segment onto the child segment.

    Args:
        model: The fixed-foot model (`model.xml`), five hinges.
        qpos, qvel, qacc: (k, 5) states in MuJoCo coordinates.

    Returns:
        (k, 5, 2) force [x, z] in N at ankle, knee, hip, shoulder, elbow, acting on the
        distal segment (it includes the weight the joint carries).
    """
    data = mujoco.MjData(model)
    bodies = [model.body(b).id for b in POINT_BODIES[:5]]
    out = np.empty((len(qpos), len(bodies), 2))
    for i in range(len(qpos)):
        data.qpos[:], data.qvel[:], data.qacc[:] = qpos[i], qvel[i], qacc[i]
        mujoco.mj_inverse(model, data)
        mujoco.mj_rnePostConstraint(model, data)
        # cfrc_int is the spatial force [torque; force] from the parent; its linear part
        # does not depend on the reference point.
        out[i] = data.cfrc_int[bodies][:, [3, 5]]
    return out


def energies(model: mujoco.MjModel, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """Kinetic and potential energy of body and load.

    Args:
        model: The fixed-foot model (five hinges).
        qpos, qvel: (k, 5) states in MuJoCo coordinates.

    Returns:
        (k, 2) [kinetic, potential] in J; potential is m g z relative to the floor.
    """
    data = mujoco.MjData(model)
    out = np.empty((len(qpos), 2))
    for i in range(len(qpos)):
        data.qpos[:], data.qvel[:] = qpos[i], qvel[i]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_energyPos(model, data)
        mujoco.mj_crb(model, data)  # mj_energyVel needs the mass matrix
        mujoco.mj_energyVel(model, data)
        out[i] = data.energy[1], data.energy[0]
    return out
