"""Joint-angle trajectories: polynomials through interior angle knots (pure numpy).

Each joint angle is one polynomial in normalised time s = t / T on [0, 1]. Its coefficients
are fixed by the boundary conditions (start and end angle, velocity and, unless freed, the
acceleration) and by the angles at n interior knots s_k = k / (n + 1). Those knot angles are
the optimiser's genes: well scaled (radians), bounded by the joint ranges, and mapped
one-to-one onto the free coefficients. With n = 2 and fixed end accelerations this is the
paper's 7th-order polynomial with two free coefficients per joint (knots at T/3 and 2T/3).

Everything is linear in the boundary values and the genes, so the angles, velocities and
accelerations at the sample instants are a constant matrix times [boundary; genes],
precomputed once per task; a whole population is then one matrix product.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.polynomial import chebyshev as cheb
from numpy.polynomial import polynomial as poly

from liftmj.task import JOINTS, Task


def _chebyshev_rows(s: np.ndarray, degree: int, order: int) -> np.ndarray:
    """Rows of d^order/ds^order of the Chebyshev basis T_0..T_degree at x = 2s - 1."""
    x = 2.0 * np.asarray(s, dtype=float) - 1.0
    eye = np.eye(degree + 1)
    rows = [cheb.chebval(x, cheb.chebder(eye[i], order) * 2.0**order) for i in range(degree + 1)]
    return np.stack(rows, axis=-1)


@dataclasses.dataclass(frozen=True)
class Basis:
    """A polynomial trajectory family.

    Attributes:
        size: Free parameters (interior knots) per joint.
        free_end_acceleration: Leave start and end accelerations free (only angles and
            velocities fixed at the ends).
    """

    size: int = 2
    free_end_acceleration: bool = False

    @property
    def boundary_orders(self) -> tuple[int, ...]:
        """Derivative orders fixed at each end."""
        return (0, 1) if self.free_end_acceleration else (0, 1, 2)

    @property
    def degree(self) -> int:
        """Polynomial degree (7 for the paper's basis)."""
        return 2 * len(self.boundary_orders) + self.size - 1

    @property
    def knots(self) -> np.ndarray:
        """Interior knot positions in normalised time, (size,)."""
        return np.arange(1, self.size + 1) / (self.size + 1)

    def solve_matrix(self) -> np.ndarray:
        """Chebyshev coefficients per unit [boundary; knot] value, (degree+1, n_conditions).

        The boundary values are in normalised time: d^r θ / ds^r = T^r d^r θ / dt^r.
        Conditions are ordered start orders, end orders, then knots.
        """
        rows = [_chebyshev_rows(np.array([end]), self.degree, r)[0]
                for end in (0.0, 1.0) for r in self.boundary_orders]
        rows.extend(_chebyshev_rows(self.knots, self.degree, 0))
        return np.linalg.inv(np.array(rows))


@dataclasses.dataclass(frozen=True)
class Samples:
    """Joint kinematics at the sample instants.

    Attributes:
        time_s: (k+1,) sample times, s.
        angle: (..., k+1, 5) paper angles, rad.
        velocity: (..., k+1, 5) rad/s.
        acceleration: (..., k+1, 5) rad/s².
    """

    time_s: np.ndarray
    angle: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


class Planner:
    """Maps genes (knot angles) to joint trajectories for one task.

    Genes are joint-major: gene `j * size + k` is joint j's angle (rad) at knot k.
    """

    def __init__(self, task: Task, *, samples: int | None = None) -> None:
        """Precompute the sample matrices.

        Args:
            task: Duration, boundary conditions, ranges and basis.
            samples: Number of intervals k (default `task.samples`); k + 1 instants
                including both ends.
        """
        self.basis = Basis(task.basis_size, task.free_end_acceleration)
        self.duration_s = task.duration_s
        bc = task.boundary_rad()  # (6, 5): start θ, θ̇, θ̈, end θ, θ̇, θ̈
        orders = self.basis.boundary_orders
        scale = self.duration_s ** np.array(orders, dtype=float)
        start = bc[list(orders)] * scale[:, None]
        end = bc[[3 + r for r in orders]] * scale[:, None]
        self._boundary = np.concatenate([start, end])  # (n_bc, 5), normalised time
        self._ranges = task.ranges_rad()
        self._solve = self.basis.solve_matrix()
        self._start_end = np.radians(np.array([task.start_deg, task.end_deg]))
        self.time_s = np.linspace(0.0, self.duration_s, (samples or task.samples) + 1)
        self._mats = self._sample_matrices(self.time_s / self.duration_s)

    @property
    def n_genes(self) -> int:
        """Number of genes (5 × basis size)."""
        return len(JOINTS) * self.basis.size

    @property
    def bounds(self) -> np.ndarray:
        """Gene bounds, (n_genes, 2), rad: each knot angle within its joint's range."""
        return np.repeat(self._ranges, self.basis.size, axis=0)

    def _sample_matrices(self, s: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        n_bc = len(self._boundary)
        mats = []
        for order in range(3):
            values = _chebyshev_rows(s, self.basis.degree, order) @ self._solve / (
                self.duration_s**order
            )
            base = values[:, :n_bc] @ self._boundary  # (k+1, 5)
            mats.append((base, values[:, n_bc:]))  # (k+1, 5), (k+1, size)
        return mats

    def initial_genes(self) -> np.ndarray:
        """Knot angles on the straight line from start to end angles, (n_genes,) rad."""
        s = self.basis.knots
        start, end = self._start_end
        return (start[:, None] + (end - start)[:, None] * s[None, :]).ravel()

    def _shape(self, genes: np.ndarray) -> np.ndarray:
        g = np.asarray(genes, dtype=float)
        if g.shape[-1] != self.n_genes:
            raise ValueError(
                f"genes have {g.shape[-1]} values per trajectory; this task's basis needs "
                f"{self.n_genes} (5 joints x {self.basis.size})"
            )
        return g.reshape(*g.shape[:-1], len(JOINTS), self.basis.size)

    def sample(self, genes: np.ndarray, *, time_s: np.ndarray | None = None) -> Samples:
        """Angles, velocities and accelerations at the sample instants.

        Args:
            genes: (..., n_genes) knot angles, rad.
            time_s: Optional other instants (m,) in [0, T]; default the task's samples.

        Returns:
            Kinematics with arrays of shape (..., k+1, 5) (or (..., m, 5)).
        """
        g = self._shape(genes)
        mats = self._mats if time_s is None else self._sample_matrices(
            np.asarray(time_s, dtype=float) / self.duration_s
        )
        out = [base + np.einsum("tk,...jk->...tj", free, g) for base, free in mats]
        t = self.time_s if time_s is None else np.asarray(time_s, dtype=float)
        return Samples(time_s=t, angle=out[0], velocity=out[1], acceleration=out[2])

    def coefficients(self, genes: np.ndarray) -> np.ndarray:
        """Power-series coefficients a_ij of θ_i(t) = Σ_j a_ij t^j (t in s), (5, degree+1).

        This is the paper's Eq. 3 form; the angles are in rad.
        """
        g = self._shape(np.asarray(genes, dtype=float).reshape(-1))
        values = np.concatenate([self._boundary, g.T])  # (n_conditions, 5)
        cheb_coef = self._solve @ values  # (degree+1, 5) in x = 2s - 1
        out = np.empty((len(JOINTS), self.basis.degree + 1))
        # x = 2 t / T - 1: compose the Chebyshev series with that affine map.
        affine = np.array([-1.0, 2.0 / self.duration_s])
        for j in range(len(JOINTS)):
            power_x = cheb.cheb2poly(cheb_coef[:, j])
            acc = np.zeros(1)
            for c in power_x[::-1]:  # Horner in the polynomial ring
                acc = poly.polyadd(poly.polymul(acc, affine), [c])
            out[j] = np.pad(acc, (0, self.basis.degree + 1 - len(acc)))
        return out
