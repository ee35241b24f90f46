"""The lifting cost: effort plus cubic constraint penalties, for one or many trajectories.

J = ∫ Σ_i (M_i / S_i)² dt  (objective `mur`, the paper's Eq. 1; `moment`: ∫ Σ M_i² dt)
  + Σ_c w_c ∫ Σ max(0, v_c)³ dt    for each constraint type c (the paper's cubic penalties):

- range: angle outside the joint range (rad);
- strength: |M| above the strength S, as MUR − 1;
- balance (`Task.balance`): `cop`, the dynamic centre of pressure outside the heel–toe base
  of support, in the moment form (heel·F_z + M_y or −M_y − toe·F_z, and a pulling foot −F_z,
  over the weight W of body and load: metres of CoP outside the foot scaled by F_z / W, so
  it is smooth where F_z is small); `com`, the paper's: the centre of mass of body and load
  outside the foot (m);
- penetration: how deep the level load box is inside the shank, thigh, pelvis or thorax,
  each a capsule of the segment's radius around the joint-to-joint line (m), its corners
  and the segments' ends both probed (`liftmj.body.barriers`). Alongside the shank, pelvis
  and thorax the depth is measured from their front surface (shin, belly, chest), so a box
  that has passed behind them between two samples is still deep inside, not free again: the
  optimum cannot tunnel through the body between samples. The shank's barrier runs on
  through the fixed foot to below the floor, so the box cannot pass under the ankle either.
  The thigh is checked on both sides: in a deep squat the box is legitimately below it;
- floor: how far the box's bottom is below the floor (m).

Integrals use the trapezoidal rule over the task's k intervals (k + 1 instants).
"""

from __future__ import annotations

import copy
import dataclasses
import functools

import numpy as np

from liftmj.body import Body
from liftmj.body.dynamics import InverseDynamics
from liftmj.body.mjcf import paper_to_qpos
from liftmj.motion.trajectory import Planner, Samples
from liftmj.records import Evaluation, Kinetics
from liftmj.task import Balance, Objective, Penalties, Task

#: Penalty (constraint) types, in reporting order.
CONSTRAINTS: tuple[str, ...] = ("range", "strength", "balance", "penetration", "floor")

#: Forward-difference step of the state in `Problem.jacobian`, rad (÷ T per time
#: derivative): about √eps, which balances truncation and rounding error.
_STATE_STEP = 1e-7


def jacobian_rows(n_joints: int) -> int:
    """Trajectories of one `Problem.jacobian` call: the state itself and a step in each of 3
    derivative orders of each joint."""
    return 3 * n_joints + 1


class Problem:
    """The optimisation problem of one task: genes -> J.

    Attributes:
        task: The task.
        body: The scaled subject and load (models, strength, foot, barriers).
        planner: Genes -> joint trajectories.
        dynamics: Batched inverse dynamics of the optimiser's cost (the ground-reaction
            variant when balance is judged by the centre of pressure, else fixed-foot).
        analysis_dynamics: Batched inverse dynamics of full evaluations (ground reaction
            and L5/S1 load), set up on first use.
        jacobian_rows: Cost evaluations one `jacobian` call is worth: the state and its
            perturbed trajectories, a step in each of 3 derivative orders of each joint.
    """

    def __init__(self, task: Task, *, body: Body | None = None, samples: int | None = None,
                 nthread: int | None = None):
        """Set up the trajectory matrices and the batched dynamics of a task.

        Args:
            task: The task.
            body: Its body (default `Body.for_task(task)`, shared and cached).
            samples: Integration intervals k (default `task.samples`).
            nthread: Threads for the batched dynamics (default the CPUs this process may
                use).
        """
        self.task = task
        self.body = Body.for_task(task) if body is None else body
        self.planner = Planner(task, samples=samples)
        self._nthread = nthread
        # The optimiser's cost needs the ground reaction only for the centre of pressure, and
        # only while its penalty is on; full evaluations add the L5/S1 joints too. Every
        # variant is without drawing elements, and the extra joints are held at zero motion.
        self._penalty_weights = dataclasses.asdict(task.penalties)
        self._on = {name: weight > 0 for name, weight in self._penalty_weights.items()}
        cop = task.balance is Balance.COP and self._on["balance"]
        model = self.body.ground_model if cop else self.body.dynamics_model
        self.dynamics = InverseDynamics(model, joints=task.joints, nthread=nthread)
        self.jacobian_rows = jacobian_rows(len(task.joints))
        self._ranges = task.ranges_rad()
        self._weight_N = self.body.weight_N
        dt = np.diff(self.planner.time_s)
        self._weights = np.zeros(len(self.planner.time_s))  # trapezoidal rule
        self._weights[:-1] += 0.5 * dt
        self._weights[1:] += 0.5 * dt
        self._column_weights: dict[int, np.ndarray] = {}
        self.evaluations = 0
        self._states = 0

    @functools.cached_property
    def analysis_dynamics(self) -> InverseDynamics:
        """Batched inverse dynamics of full evaluations (ground reaction, L5/S1 load)."""
        return InverseDynamics(self.body.analysis_model, joints=self.task.joints,
                               nthread=self._nthread)

    def reweighted(self, penalties: Penalties) -> Problem:
        """The same problem with other penalty weights, its counters at zero.

        It shares this problem's trajectory matrices and batched dynamics (their thread pools
        and batches), so a penalty-continuation round costs no set-up; use the two in turn,
        not at once.
        """
        weights = dataclasses.asdict(penalties)
        on = {name: weight > 0 for name, weight in weights.items()}
        if on != self._on:  # the dynamics variant and the skipped work depend on it
            raise ValueError("reweighted: the same constraints must stay on and off "
                             f"(was {self._on}, asked {on}); build a new Problem instead")
        other = copy.copy(self)
        other.task = self.task.replace(penalties=penalties)
        other._penalty_weights = weights
        other.evaluations = 0
        other._states = 0
        return other

    @property
    def bounds(self) -> np.ndarray:
        """Gene bounds, (n_genes, 2), rad."""
        return self.planner.bounds

    @property
    def dynamics_samples(self) -> int:
        """Inverse-dynamics states evaluated so far by this problem (`cost`, `residuals`,
        `jacobian`, `evaluate`)."""
        return self._states

    @property
    def n_genes(self) -> int:
        """Number of genes."""
        return self.planner.n_genes

    def _kinetics(self, kin: Samples, *, analysis: bool = False) -> Kinetics:
        dyn = self.analysis_dynamics if analysis else self.dynamics
        self._states += kin.angle.size // kin.angle.shape[-1]
        return dyn(paper_to_qpos(kin.angle, self.task.joints), kin.velocity, kin.acceleration)

    def _violations(self, kin: Samples, k: Kinetics, mur: np.ndarray, *, every: bool
                    ) -> dict[str, np.ndarray]:
        """Per-instant violations, each (..., k+1, m) with m per-type columns, SI units.

        With ``every`` false (the optimiser's path) a constraint whose weight is zero is not
        computed: its violation is zero (one column), as its term is.
        """
        lo, hi = self._ranges[:, 0], self._ranges[:, 1]
        body = self.body
        off = np.zeros((*kin.angle.shape[:-1], 1))
        balance: np.ndarray
        if not (every or self._on["balance"]):
            balance = off[..., 0]
        elif self.task.balance is Balance.COP:
            fz, my = k.ground_force[..., 1], k.ground_moment
            balance = np.maximum(body.heel_x_m * fz + my, -my - body.toe_x_m * fz)
            np.maximum(balance, -fz, out=balance)
            np.maximum(balance, 0.0, out=balance)
            balance /= self._weight_N
        else:
            com_x = k.com[..., 0]
            balance = np.maximum(np.maximum(body.heel_x_m - com_x, com_x - body.toe_x_m), 0.0)
        if every or self._on["penetration"] or self._on["floor"]:
            penetration, floor = body.load_depths(k.points, inside_only=True)
        else:
            penetration, floor = off, off[..., 0]
        return {
            "range": np.maximum(np.maximum(lo - kin.angle, kin.angle - hi), 0.0),
            "strength": np.maximum(mur - 1.0, 0.0),
            "balance": balance[..., None],
            "penetration": penetration,
            "floor": floor[..., None],
        }

    def _integrate(self, per_instant: np.ndarray) -> np.ndarray:
        """∫ Σ_columns f dt for f of shape (..., k+1, m) -> (...): one product with the
        trapezoidal weights repeated per column."""
        m = per_instant.shape[-1]
        weights = self._column_weights.get(m)
        if weights is None:
            weights = self._column_weights[m] = np.repeat(self._weights, m)
        return np.reshape(per_instant, (*per_instant.shape[:-2], -1)) @ weights

    def _instant(self, kin: Samples, k: Kinetics, *, every: bool = False
                 ) -> tuple[np.ndarray, np.ndarray, dict]:
        """Per instant: the effort's parts (M/S or M, (..., k+1, n)), strength, violations
        (``every``: also of the constraints that are off, as full evaluations report them).

        The parts are signed (M/S, not the MUR |M|/S): the same squares, but no kink where a
        moment changes sign, which a Gauss-Newton step would linearise wrongly.
        """
        strength = self.body.strength(kin.angle, kin.velocity, k.moment)
        mur = np.abs(k.moment) / strength
        effort = k.moment / strength if self.task.objective is Objective.MUR else k.moment
        return effort, strength, self._violations(kin, k, mur, every=every)

    def _terms(self, kin: Samples, k: Kinetics, *, every: bool = False
               ) -> tuple[dict, np.ndarray, dict]:
        effort, strength, viol = self._instant(kin, k, every=every)
        weights = self._penalty_weights
        terms = {"effort": self._integrate(effort * effort)}
        for name in CONSTRAINTS:
            cube = viol[name] * viol[name]  # (v * v * v: ** 3 calls pow, 25x slower)
            cube *= viol[name]
            terms[name] = weights[name] * self._integrate(cube)
        return terms, strength, viol

    def _residuals(self, kin: Samples) -> np.ndarray:
        """(..., k+1, m) residuals per instant: √w_t·effort, √(w_c·w_t)·v^1.5 per penalty."""
        effort, _, viol = self._instant(kin, self._kinetics(kin))
        root_w = np.sqrt(self._weights)[:, None]
        weights = self._penalty_weights
        parts = [root_w * effort] + [
            np.sqrt(weights[name]) * root_w * (viol[name] * np.sqrt(viol[name]))  # v^1.5
            for name in CONSTRAINTS if weights[name] > 0]
        return np.concatenate(parts, axis=-1)

    def _population(self, genes: np.ndarray) -> tuple[np.ndarray, bool]:
        """Genes as a population (n, n_genes), counted as n evaluations; and whether one
        gene vector (n_genes,) was given."""
        g = np.asarray(genes, dtype=float)
        self.evaluations += 1 if g.ndim == 1 else len(g)
        return (g[None], True) if g.ndim == 1 else (g, False)

    def residuals(self, genes: np.ndarray) -> np.ndarray:
        """Least-squares form of the cost: residuals r with Σ r² = J.

        Args:
            genes: (n, n_genes) gene vectors (or one, (n_genes,)).

        Returns:
            (n, m) residuals (or (m,)); m = (k+1) × (n_joints + the penalty columns with a
            non-zero weight), instant-major.
        """
        g2, single = self._population(genes)
        r = self._residuals(self.planner.sample(g2)).reshape(len(g2), -1)
        return r[0] if single else r

    def jacobian(self, genes: np.ndarray) -> np.ndarray:
        """∂r/∂genes of `residuals` at one gene vector, (m, n_genes).

        Every residual at an instant depends only on the state (θ, θ̇, θ̈) at that instant,
        and the state is linear in the genes. So the per-instant derivatives come from
        forward differences in each of the 3 × n_joints state variables (`jacobian_rows`
        trajectories, the unperturbed one included, in one batched call, whatever the gene
        count), chained with the planner's constant gene matrices. The error is O(step) where
        the residuals are smooth (the moment itself is linear in θ̈, but strength and
        penalties are not) plus rounding, ≲1e-6 relative (`tests/test_cost.py`), larger near
        a penalty's onset (v^1.5). Forward rather than central differences: half the rows,
        and Gauss-Newton steps need no more accuracy.
        """
        g = np.asarray(genes, dtype=float).reshape(1, -1)
        kin = self.planner.sample(g)
        state = np.stack([kin.angle[0], kin.velocity[0], kin.acceleration[0]])  # (3, k+1, n)
        n = state.shape[-1]
        step = _STATE_STEP / self.planner.duration_s ** np.arange(3)  # rad, rad/s, rad/s²
        probes = np.repeat(state[None], self.jacobian_rows, axis=0)  # (1 + 3 n, 3, k+1, n)
        moved = probes[1:].reshape(3, n, *state.shape)
        for order in range(3):
            for joint in range(n):
                moved[order, joint, order, :, joint] += step[order]
        # The steps actually taken (x + h - x differs from h by rounding), (3, n, k+1).
        taken = ((state + step[:, None, None]) - state).transpose(0, 2, 1)
        self.evaluations += self.jacobian_rows
        r = self._residuals(Samples(kin.time_s, probes[:, 0], probes[:, 1], probes[:, 2]))
        d = (r[1:] - r[0]).reshape(3, n, *r.shape[1:]) / taken[..., None]  # (3, n, k+1, m)
        jac = sum(np.einsum("jtm,tk->tmjk", d[order], matrix)
                  for order, matrix in enumerate(self.planner.gene_matrices))
        return jac.reshape(-1, g.shape[1])

    def cost(self, genes: np.ndarray) -> np.ndarray | float:
        """J of one gene vector (-> float) or of a population (n, n_genes) (-> (n,)).

        The whole population goes through MuJoCo in one batched call.
        """
        g2, single = self._population(genes)
        kin = self.planner.sample(g2)
        terms, _, _ = self._terms(kin, self._kinetics(kin))
        total = np.sum(np.stack(list(terms.values())), axis=0)
        total = np.where(np.isfinite(total), total, np.inf)
        return float(total[0]) if single else total

    def __call__(self, genes: np.ndarray) -> np.ndarray | float:
        """Same as `cost`."""
        return self.cost(genes)

    def evaluate(self, genes: np.ndarray) -> Evaluation:
        """Full time histories and the cost broken into its terms for one gene vector."""
        return self.evaluate_kinematics(self.planner.sample(np.asarray(genes, float).reshape(-1)))

    def evaluate_kinematics(self, kin: Samples) -> Evaluation:
        """The same analysis for any sampled motion (e.g. a measured lift).

        Args:
            kin: Angles, velocities and accelerations, (k+1, n_joints) each, at `kin.time_s`,
                which must be the problem's sample times (build the Problem with `samples=k`).
        """
        shape = (len(self.planner.time_s), len(self.task.joints))
        if kin.angle.shape != shape or not np.allclose(
            kin.time_s, self.planner.time_s
        ):
            raise ValueError(
                f"kinematics have {kin.angle.shape[0]} samples over {kin.time_s[-1]:g} s; this "
                f"problem integrates over {len(self.planner.time_s)} samples of "
                f"{self.planner.duration_s:g} s (build Problem(task, samples=k) to match)"
            )
        k = self._kinetics(kin, analysis=True)
        terms, strength, viol = self._terms(kin, k, every=True)
        pos, neg = self.body.strength.both_directions(kin.angle, kin.velocity)
        terms_f = {name: float(value) for name, value in terms.items()}
        return Evaluation(
            time_s=kin.time_s,
            angle=kin.angle,
            velocity=kin.velocity,
            acceleration=kin.acceleration,
            moment=k.moment,
            strength=strength,
            strength_positive=pos,
            strength_negative=neg,
            strength_edge=self.body.strength.edge_mask(kin.angle, kin.velocity, k.moment),
            mur=np.abs(k.moment) / strength,
            power=k.moment * kin.velocity,
            kinetics=k,
            terms=terms_f,
            violations={name: float(np.max(v)) for name, v in viol.items()},
            violation_times_s={name: float(kin.time_s[np.argmax(np.max(v, axis=-1))])
                               for name, v in viol.items()},
            J=float(sum(terms_f.values())) if all(map(np.isfinite, terms_f.values()))
            else float("inf"),  # as `cost` reports a non-finite J
        )


__all__ = ["CONSTRAINTS", "Problem", "jacobian_rows"]
