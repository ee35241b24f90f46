"""The generational loop: `minimize`, with its per-generation statistics and result."""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from liftmj._threads import single_threaded_blas
from liftmj.optimise.ga.coding import Decoder, as_bounds, encode
from liftmj.optimise.ga.config import GAConfig
from liftmj.optimise.ga.operators import (
    CostFunction,
    crossover_binary,
    crossover_real,
    evaluate,
    mutate_binary,
    mutate_real,
    select,
)
from liftmj.optimise.ga.polish import (
    LeastSquaresCost,
    PolishProgress,
    polish_best,
    require_least_squares,
)


class StopReason(enum.StrEnum):
    """Why the GA stopped."""

    GENERATIONS = "generations"  # the generation budget is spent
    STALLED = "stalled"  # no improvement over `stall_generations` generations
    TARGET = "target"  # the best cost reached the target


@dataclass(frozen=True)
class Generation:
    """Statistics of one generation (generation 0 is the initial population).

    Attributes:
        index: Generation number.
        best: Lowest cost in the population (+inf if every individual is infeasible).
        mean: Mean over the finite costs only (+inf if none is finite).
        worst: Highest finite cost (+inf if none is finite).
        evaluations: Cumulative number of cost evaluations (rows) so far.
        invalid: Number of individuals whose cost was non-finite (treated as +inf).
    """

    index: int
    best: float
    mean: float
    worst: float
    evaluations: int
    invalid: int = 0


@dataclass(frozen=True)
class GAResult:
    """Outcome of :func:`minimize`.

    Attributes:
        x: Best point found, shape (d,) (after polish, if enabled and better).
        f: Its cost (+inf if nothing feasible was found).
        history: Per-generation statistics, generation 0 first. ``history[-1].best`` is the
            GA's best before any polish.
        evaluations: Total cost evaluations (rows), GA plus polish.
        generations: Number of generations run after the initial population.
        stop_reason: Why the generational loop stopped.
    """

    x: np.ndarray
    f: float
    history: tuple[Generation, ...]
    evaluations: int
    generations: int
    stop_reason: StopReason


def _stats(index: int, f: np.ndarray, evaluations: int) -> Generation:
    finite = f[np.isfinite(f)]
    if finite.size:
        mean, worst = float(finite.mean()), float(finite.max())
    else:
        mean = worst = math.inf
    return Generation(
        index=index,
        best=float(f.min()),
        mean=mean,
        worst=worst,
        evaluations=evaluations,
        invalid=int(f.size - finite.size),
    )


#: The polish budget of `minimize`'s default for a cost without residuals (what
#: `GAConfig.default` had before its polish became least squares).
PLAIN_COST_POLISH_EVALUATIONS = 2100


@single_threaded_blas()
def minimize(
    cost: CostFunction,
    bounds: ArrayLike,
    *,
    config: GAConfig | None = None,
    rng: np.random.Generator,
    progress: Callable[[int, float], None] | None = None,
    polish_progress: PolishProgress | None = None,
    initial: ArrayLike | None = None,
) -> GAResult:
    """Minimise a vectorised cost over a box with a genetic algorithm.

    Args:
        cost: ``cost(x) -> f`` with ``x`` of shape (n, d) and ``f`` of shape (n,). Called once
            per generation with all new individuals; non-finite values mean "infeasible".
        bounds: Box, shape (d, 2) as ``[lo, hi]`` rows (finite, lo <= hi), any d >= 1.
        config: GA settings; ``None`` means :meth:`GAConfig.default` (a least-squares
            polish) for a cost with residuals and a Jacobian (`LeastSquaresCost`), and the
            same with a batched ``"l-bfgs-b"`` polish of PLAIN_COST_POLISH_EVALUATIONS
            for any other cost.
        rng: The only source of randomness (same seed -> identical result).
        progress: Optional callback ``progress(generation_index, best_cost)``, called after
            every generation including generation 0.
        polish_progress: Optional callback ``polish_progress(evaluations, best_cost)`` of the
            polish, called after each of its cost calls (evaluations: the polish's own).
        initial: Optional seed points, shape (m, d) with m <= population (or (d,)); they are
            clipped to the bounds (and quantised for the binary encoding) and replace the first
            m random individuals of generation 0.

    BLAS and OpenMP pools run single-threaded meanwhile (`liftmj._threads`).

    Returns:
        The :class:`GAResult`.

    Raises:
        ValueError: If bounds, initial or the cost's output shape are invalid.
    """
    if config is not None:
        cfg = config
    elif isinstance(cost, LeastSquaresCost):
        cfg = GAConfig.default()
    else:
        cfg = GAConfig.default(polish="l-bfgs-b",
                               polish_evaluations=PLAIN_COST_POLISH_EVALUATIONS)
    if cfg.polish == "least-squares":
        require_least_squares(cost)  # before the GA's work, not after it
    b = as_bounds(bounds)
    d = b.shape[0]
    lo, hi = b[:, 0], b[:, 1]
    n, elite = cfg.population, cfg.elite
    binary = cfg.encoding == "binary"
    length = d * cfg.bits_per_gene if binary else d
    pm = (1.0 / length) if cfg.mutation_prob is None else float(cfg.mutation_prob)

    # ---- generation 0 ------------------------------------------------------------------------
    if binary:
        decoder = Decoder(b, cfg.bits_per_gene, cfg.gray)
        genome = rng.integers(0, 2, size=(n, length), dtype=np.uint8)
    else:
        genome = lo + (hi - lo) * rng.random((n, d))
    if initial is not None:
        seeds = np.atleast_2d(np.asarray(initial, dtype=float))
        if seeds.ndim != 2 or seeds.shape[1] != d or seeds.shape[0] > n:
            raise ValueError(
                f"initial must have shape (m, {d}) with m <= population={n}, got {seeds.shape}"
            )
        if not np.all(np.isfinite(seeds)):
            raise ValueError("initial must be finite")
        seeds = np.clip(seeds, lo, hi)
        m = seeds.shape[0]
        genome[:m] = encode(seeds, b, cfg.bits_per_gene, cfg.gray) if binary else seeds
    x = decoder(genome) if binary else genome
    f = evaluate(cost, x)
    evaluations = n
    history = [_stats(0, f, evaluations)]
    if progress is not None:
        progress(0, history[-1].best)

    n_children = n - elite
    n_pairs = (n_children + 1) // 2
    ref_best = history[-1].best
    since_improvement = 0
    index = 0

    def _stop() -> StopReason | None:
        best = history[-1].best
        if cfg.target is not None and best <= cfg.target:
            return StopReason.TARGET
        if cfg.stall_generations is not None and since_improvement >= cfg.stall_generations:
            return StopReason.STALLED
        if index >= cfg.generations:
            return StopReason.GENERATIONS
        return None

    reason = _stop()
    while reason is None:
        index += 1
        order = np.argsort(f, kind="stable")
        elite_idx = order[:elite]
        parents = select(f, 2 * n_pairs, cfg, rng)
        p1, p2 = genome[parents[0::2]], genome[parents[1::2]]
        if binary:
            c1, c2 = crossover_binary(p1, p2, cfg, rng)
            children = np.concatenate([c1, c2])[:n_children]
            children = mutate_binary(children, pm, rng)
            child_x = decoder(children)
        else:
            c1, c2 = crossover_real(p1, p2, lo, hi, cfg, rng)
            children = np.concatenate([c1, c2])[:n_children]
            children = mutate_real(children, lo, hi, pm, cfg, rng)
            child_x = children
        child_f = evaluate(cost, child_x)
        evaluations += n_children
        genome = np.concatenate([genome[elite_idx], children])
        x = np.concatenate([x[elite_idx], child_x])
        f = np.concatenate([f[elite_idx], child_f])
        history.append(_stats(index, f, evaluations))
        best = history[-1].best
        if progress is not None:
            progress(index, best)
        if math.isinf(ref_best):
            improved = best < ref_best
        else:
            improved = ref_best - best > cfg.stall_rtol * abs(ref_best) + cfg.stall_atol
        if improved:
            ref_best, since_improvement = best, 0
        else:
            since_improvement += 1
        reason = _stop()

    i_best = int(np.argmin(f))
    best_x, best_f = x[i_best].astype(float, copy=True), float(f[i_best])
    if cfg.polish is not None and math.isfinite(best_f):
        px, pf, used = polish_best(cost, best_x, best_f, b, cfg, progress=polish_progress)
        evaluations += used
        if pf < best_f:
            best_x, best_f = px, pf
    return GAResult(
        x=best_x,
        f=best_f,
        history=tuple(history),
        evaluations=evaluations,
        generations=index,
        stop_reason=reason,
    )
