"""Local polish of the GA's best inside the bounds: `scipy.optimize.minimize` (Nelder-Mead or
Powell on single rows, or L-BFGS-B with batched central-difference gradients), or bounded
trust-region least squares (`scipy.optimize.least_squares`) on a cost that offers its
residuals and their Jacobian; and the quasi-Newton finish of such a cost (`quasi_newton`:
L-BFGS-B on its gradient 2 Jᵀr)."""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from scipy import linalg, optimize

from liftmj._threads import single_threaded_blas
from liftmj.optimise.ga.config import GAConfig
from liftmj.optimise.ga.operators import CostFunction, evaluate

#: Central-difference step of the "l-bfgs-b" polish, as a fraction of each gene's range
#: (about eps**(1/3), the step that balances truncation and rounding error).
_FD_STEP = 6e-6

#: Genes from which `least_squares` hands scipy its problem compressed to d + 1 residuals
#: (`compress`). scipy's exact trust-region step takes an SVD of the (m + d) x d Jacobian
#: every iteration; compressed it is (2 d + 1) x d, after a d x d Gram matrix and its
#: Cholesky factor (one thread here, m residuals: 4.0x faster at d = 160, m = 2580; 1.4x at
#: d = 160, m = 645; 3.7x at d = 40, m = 1220, but 2.2 against 0.6 ms). But each trial
#: point then needs its Jacobian, also when trf rejects the step. On whole solves
#: (`scripts/bench_lsq.py`, CPU time, compressed against not): 1.3-1.7x less at 120 genes
#: (bspline n = 24, either objective) and 1.6-1.7x at 160 (n = 32); none at 80 (n = 16:
#: 0.95-1.02x) and a loss at 40 (poly n = 8 on the MUR objective: 3.0 against 2.5 s). Smaller
#: problems (the default's GA polish and levels among them) keep scipy's own path, bit for
#: bit what they were.
COMPRESS_GENES = 100

#: Called by a polish after each cost call as progress(evaluations used, best cost so far).
PolishProgress = Callable[[int, float], None]


@dataclass
class _PolishState:
    """Mutable book-keeping of the polish objective (evaluations used, best point seen)."""

    n: int
    x: np.ndarray
    f: float

    def tell(self, progress: PolishProgress | None) -> None:
        """Report the evaluations used and the best cost, if anyone listens."""
        if progress is not None:
            progress(self.n, self.f)


class _PolishBudgetError(Exception):
    """Raised inside the polish objective when its evaluation budget is spent."""


@runtime_checkable
class LeastSquaresCost(Protocol):
    """A cost J(x) = Σ r(x)² that offers r and ∂r/∂x (as `liftmj.cost.Problem` does).

    Attributes:
        jacobian_rows: Cost evaluations (rows) one `jacobian` call is worth.
    """

    jacobian_rows: int

    def __call__(self, x: np.ndarray, /) -> Any: ...

    def residuals(self, x: np.ndarray, /) -> np.ndarray:
        """(m,) residuals at one point x (d,)."""
        ...

    def jacobian(self, x: np.ndarray, /) -> np.ndarray:
        """(m, d) Jacobian of the residuals at one point x (d,)."""
        ...


def require_least_squares(cost: CostFunction) -> LeastSquaresCost:
    """The cost, if it can be polished by least squares; TypeError otherwise."""
    if not isinstance(cost, LeastSquaresCost):
        raise TypeError("polish='least-squares' needs a cost with residuals(x), "
                        "jacobian(x) and jacobian_rows (liftmj.cost.Problem has them); "
                        "use polish='l-bfgs-b' for a plain cost")
    return cost


def polish_best(
    cost: CostFunction,
    x0: np.ndarray,
    f0: float,
    bounds: np.ndarray,
    config: GAConfig,
    *,
    progress: PolishProgress | None = None,
) -> tuple[np.ndarray, float, int]:
    """Locally refine ``x0``; return (best x, best f, evaluations used)."""
    method = config.polish
    if method == "l-bfgs-b":
        return _polish_lbfgsb(cost, x0, f0, bounds, config.polish_evaluations, progress)
    if method == "least-squares":
        return least_squares(require_least_squares(cost), x0, bounds,
                             max_evaluations=config.polish_evaluations, f0=f0,
                             progress=progress)
    lo, hi = bounds[:, 0], bounds[:, 1]
    budget = config.polish_evaluations
    state = _PolishState(n=0, x=x0.copy(), f=f0)

    def fun(z: np.ndarray) -> float:
        if state.n >= budget:
            raise _PolishBudgetError
        z = np.clip(np.asarray(z, dtype=float), lo, hi)
        state.n += 1
        val = float(evaluate(cost, z[None, :])[0])
        if val < state.f:
            state.x, state.f = z.copy(), val
        state.tell(progress)
        return val

    scipy_bounds = optimize.Bounds(lo, hi)
    options: dict[str, Any] = {"maxfev": budget}
    if config.polish == "nelder-mead":
        # Initial simplex scaled to the box (scipy's default 5 % of |x0| ignores the bounds).
        span = hi - lo
        step = 0.05 * span
        simplex = np.repeat(x0[None, :], x0.size + 1, axis=0)
        idx = np.arange(x0.size)
        up = x0 + step <= hi
        simplex[idx + 1, idx] = np.where(up, x0 + step, x0 - step)
        options.update(initial_simplex=np.clip(simplex, lo, hi), xatol=1e-12, fatol=0.0)
        method = "Nelder-Mead"
    else:
        options.update(xtol=1e-10, ftol=1e-14)
        method = "Powell"
    with contextlib.suppress(_PolishBudgetError):
        optimize.minimize(fun, x0, method=method, bounds=scipy_bounds, options=options)
    return state.x, state.f, state.n


def _polish_lbfgsb(
    cost: CostFunction, x0: np.ndarray, f0: float, bounds: np.ndarray, budget: int,
    progress: PolishProgress | None,
) -> tuple[np.ndarray, float, int]:
    """L-BFGS-B from ``x0`` with batched central-difference gradients.

    Every function-and-gradient evaluation is one cost call with ``2 d + 1`` rows: the point
    and its ``x +- h e_i`` probes (clipped to the box, so one-sided at a bound). A non-finite
    value makes the point infeasible for the line search (``f = inf``) and a probe pair
    with a non-finite value gives a zero partial derivative.
    """
    lo, hi = bounds[:, 0], bounds[:, 1]
    d = x0.size
    rows = 2 * d + 1
    h = _FD_STEP * (hi - lo)
    eye = np.eye(d)
    state = _PolishState(n=0, x=x0.copy(), f=f0)

    def fun(z: np.ndarray) -> tuple[float, np.ndarray]:
        if state.n + rows > budget:
            raise _PolishBudgetError
        z = np.clip(np.asarray(z, dtype=float), lo, hi)
        probes = np.concatenate([z[None, :], z + h * eye, z - h * eye])
        probes[1:] = np.clip(probes[1:], lo, hi)
        f = evaluate(cost, probes)
        state.n += rows
        i = int(np.argmin(f))
        if f[i] < state.f:
            state.x, state.f = probes[i].copy(), float(f[i])
        state.tell(progress)
        delta = probes[1 : d + 1].diagonal() - probes[d + 1 :].diagonal()
        with np.errstate(invalid="ignore", divide="ignore"):
            grad = (f[1 : d + 1] - f[d + 1 :]) / delta
        grad = np.where(np.isfinite(grad) & (delta > 0), grad, 0.0)
        return float(f[0]), grad

    if rows <= budget:
        with contextlib.suppress(_PolishBudgetError):
            optimize.minimize(
                fun,
                x0,
                jac=True,
                method="L-BFGS-B",
                bounds=optimize.Bounds(lo, hi),
                options={"maxfun": budget // rows, "maxiter": budget, "ftol": 1e-15,
                         "gtol": 1e-12},
            )
    return state.x, state.f, state.n


def compress(r: np.ndarray, jac: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The same least-squares model in d + 1 residuals: (r̃, J̃) with r̃·r̃ = r·r,
    J̃ᵀJ̃ = JᵀJ and J̃ᵀr̃ = Jᵀr, which is all a Gauss-Newton trust-region step uses.

    J̃ = [R; 0] with RᵀR = JᵀJ, r̃ = [R⁻ᵀJᵀr; the rest of |r|]: r's part in J's column space
    in R's coordinates (Qᵀr of J = QR), and the norm of the remainder. R is the Cholesky
    factor of the Gram matrix of J's columns scaled to unit norm, scaled back (so that, like
    scipy's x_scale="jac", it does not depend on the genes' units); for a (nearly)
    rank-deficient J, the square root from the eigendecomposition, J's null space left out.
    The Gram matrix squares J's condition number: the model is the same to rounding while
    that stays well below 1/eps.

    Args:
        r: (m,) residuals.
        jac: (m, d) their Jacobian, finite.

    Returns:
        r̃ (d + 1,) and J̃ (d + 1, d).
    """
    d = jac.shape[1]
    norms = np.linalg.norm(jac, axis=0)
    norms[norms == 0.0] = 1.0
    unit = jac / norms
    gram, grad = unit.T @ unit, unit.T @ r  # the Gram matrix has a unit diagonal
    tiny = d * np.finfo(float).eps  # relative size of an eigenvalue lost to rounding
    try:
        root = linalg.cholesky(gram)  # upper: RᵀR = the Gram matrix
    except linalg.LinAlgError:  # not positive definite to rounding
        root = None
    if root is not None and np.min(np.diag(root)) ** 2 > tiny:
        part = linalg.solve_triangular(root, grad, trans="T")
    else:  # (nearly) rank-deficient: the eigen square root, J's null space left out
        lam, vec = np.linalg.eigh(gram)
        keep = lam > tiny * max(lam[-1], 0.0)
        scale = np.sqrt(np.where(keep, lam, 0.0))
        root = scale[:, None] * vec.T
        part = np.where(keep, vec.T @ grad / np.where(keep, scale, 1.0), 0.0)
    rest = math.sqrt(max(float(r @ r) - float(part @ part), 0.0))
    return np.append(part, rest), np.vstack([root * norms, np.zeros((1, d))])


@single_threaded_blas()
def least_squares(
    cost: LeastSquaresCost,
    x0: np.ndarray,
    bounds: np.ndarray,
    *,
    max_evaluations: int,
    f0: float = np.inf,
    tolerance: float = 1e-8,
    progress: PolishProgress | None = None,
) -> tuple[np.ndarray, float, int]:
    """Bounded trust-region least squares (scipy's `trf`) on the cost's residuals.

    Gauss-Newton steps use the cost's own Jacobian, so one iteration costs one residual row
    plus `cost.jacobian_rows`, whatever the dimension. From COMPRESS_GENES free genes on,
    scipy sees the problem compressed to d + 1 residuals (`compress`: for m ≥ d residuals
    the same steps, to rounding, at a fraction of the linear algebra), and each residual
    call brings its Jacobian along: a rejected step costs both, so the same budget buys a
    few per cent fewer iterations. BLAS and OpenMP pools run
    single-threaded meanwhile (`liftmj._threads`).

    Args:
        cost: The cost, with residuals and Jacobian.
        x0: (d,) start, clipped to the bounds.
        bounds: (d, 2) box.
        max_evaluations: Cap on evaluations (rows), Jacobians included.
        f0: Cost at x0 if known (the result is x0 unless something better is found).
        tolerance: scipy's ftol, xtol and gtol.
        progress: Called after every residual evaluation as progress(evaluations used,
            best cost so far).

    Returns:
        (best x, its cost Σ r², evaluations used).
    """
    lo, hi = bounds[:, 0], bounds[:, 1]
    x0 = np.clip(np.asarray(x0, dtype=float), lo, hi)
    state = _PolishState(n=0, x=x0.copy(), f=f0)
    free = lo < hi  # trf needs lo < hi: genes with equal bounds are held

    def full(z: np.ndarray) -> np.ndarray:
        x = x0.copy()
        x[free] = z
        return np.clip(x, lo, hi)

    def spend(rows: int) -> None:
        if state.n + rows > max_evaluations:
            raise _PolishBudgetError
        state.n += rows

    # Compressed (`compress`), each residual call brings its point's Jacobian along: the
    # compressed residuals are in the coordinates of that Jacobian's factor.
    squeeze = int(np.sum(free)) >= COMPRESS_GENES
    model: list[tuple[bytes, np.ndarray]] = []  # the compressed Jacobian at fun's last point

    def jacobian(z: np.ndarray) -> np.ndarray:
        spend(cost.jacobian_rows)
        return np.asarray(cost.jacobian(full(z)), dtype=float)[:, free]

    def fun(z: np.ndarray) -> np.ndarray:
        first = state.n == 0
        spend(1)
        x = full(z)
        r = np.asarray(cost.residuals(x), dtype=float)
        # At an infeasible point trf shrinks its trust region and tries a shorter step; it
        # cannot start from one.
        if not np.all(np.isfinite(r)):
            if first:
                raise _PolishBudgetError
            return np.full(len(z) + 1, np.inf) if squeeze else r
        f = float(r @ r)
        if f < state.f:
            state.x, state.f = x.copy(), f
        state.tell(progress)
        if not squeeze:
            return r
        jac_z = jacobian(z)
        if not np.all(np.isfinite(jac_z)):  # trf cannot step from here either
            if first:
                raise _PolishBudgetError
            return np.full(len(z) + 1, np.inf)
        small, small_jac = compress(r, jac_z)
        model[:] = [(z.tobytes(), small_jac)]
        return small

    def jac(z: np.ndarray) -> np.ndarray:
        if not squeeze:
            return jacobian(z)
        key, small_jac = model[0]
        if key != z.tobytes():  # trf asks for the Jacobian where it last evaluated
            raise AssertionError("least_squares: a Jacobian away from the last residuals")
        return small_jac

    if np.any(free):
        with contextlib.suppress(_PolishBudgetError):
            # trf needs a strictly interior start: nudge genes sitting on a bound inwards.
            span = hi[free] - lo[free]
            inner = np.clip(x0[free], lo[free] + 1e-10 * span, hi[free] - 1e-10 * span)
            optimize.least_squares(fun, inner, jac=jac, bounds=(lo[free], hi[free]),
                                   method="trf", x_scale="jac", ftol=tolerance,
                                   xtol=tolerance, gtol=tolerance, max_nfev=max_evaluations)
    return state.x, state.f, state.n


@single_threaded_blas()
def quasi_newton(
    cost: LeastSquaresCost,
    x0: np.ndarray,
    bounds: np.ndarray,
    *,
    iterations: int,
    f0: float = np.inf,
    progress: PolishProgress | None = None,
) -> tuple[np.ndarray, float, int]:
    """Bounded L-BFGS-B on a sum of squares Σ r², its gradient 2 Jᵀr from the cost's Jacobian.

    Each function-and-gradient evaluation costs one residual row plus `cost.jacobian_rows`.
    It stops after `iterations`, at convergence, after 2 × `iterations` evaluations, or when
    a line search fails; a point with a non-finite residual (f = inf) ends it too (scipy's
    L-BFGS-B does not backtrack from one), at the best point found.

    Args:
        cost: The cost, with residuals and Jacobian.
        x0: (d,) start, clipped to the bounds.
        bounds: (d, 2) box.
        iterations: Most L-BFGS-B iterations (>= 1); it stops sooner when converged.
        f0: Cost at x0 if known (the result is x0 unless something better is found).
        progress: Called after every evaluation as progress(evaluations used, best cost).

    Returns:
        (best x, its cost Σ r², evaluations used).
    """
    lo, hi = bounds[:, 0], bounds[:, 1]
    x0 = np.clip(np.asarray(x0, dtype=float), lo, hi)
    state = _PolishState(n=0, x=x0.copy(), f=f0)

    def fun(z: np.ndarray) -> tuple[float, np.ndarray]:
        z = np.clip(np.asarray(z, dtype=float), lo, hi)
        r = np.asarray(cost.residuals(z), dtype=float)
        state.n += 1
        if not np.all(np.isfinite(r)):
            state.tell(progress)
            return np.inf, np.zeros_like(z)
        f = float(r @ r)
        grad = 2.0 * (np.asarray(cost.jacobian(z), dtype=float).T @ r)
        state.n += cost.jacobian_rows
        if f < state.f:
            state.x, state.f = z.copy(), f
        state.tell(progress)
        return f, grad

    optimize.minimize(fun, x0, jac=True, method="L-BFGS-B", bounds=optimize.Bounds(lo, hi),
                      options={"maxiter": iterations, "maxfun": 2 * iterations,
                               "ftol": 1e-15, "gtol": 1e-12})
    return state.x, state.f, state.n
