"""Genetic-algorithm minimiser for vectorised, bounded cost functions.

This module knows nothing about biomechanics: it minimises any cost
``cost(x: ndarray (n, d)) -> ndarray (n,)`` over a box ``bounds (d, 2)``.

Two encodings share one configuration object, :class:`GAConfig`:

* ``encoding="binary"`` -- Goldberg's simple GA (Goldberg 1989, *Genetic Algorithms in Search,
  Optimization and Machine Learning*): every gene is a fixed-point number of ``bits_per_gene``
  bits (optionally Gray coded) mapped linearly onto its bounds; single-point or uniform
  crossover; independent bit-flip mutation with probability ``mutation_prob`` *per bit*.
* ``encoding="real"`` -- genes are floats inside the bounds; SBX or BLX-alpha crossover;
  polynomial or Gaussian mutation with probability ``mutation_prob`` *per gene*.

Common to both: a fixed population size; tournament or fitness-proportional selection
(stochastic universal sampling) with linear (Goldberg) or rank scaling; elitism (the ``elite``
best individuals are copied unchanged into the next generation and are not re-evaluated);
stopping on a generation budget, on stalled improvement or on reaching a target cost; and an
optional local polish of the best individual with :func:`scipy.optimize.minimize`.

Cost-function contract:

* The population is evaluated in ONE call per generation. Generation 0 evaluates all
  ``population`` individuals; every later generation evaluates the ``population - elite``
  offspring (the elite keep their known cost; the cost is assumed deterministic). The
  optional ``"nelder-mead"`` / ``"powell"`` polish calls the cost with ``(1, d)`` arrays; the
  ``"l-bfgs-b"`` polish with ``(2 d + 1, d)`` arrays (a point and its central-difference
  probes, one batched call per function-and-gradient evaluation).
* Any non-finite cost (nan, +inf, -inf) is treated as +inf, i.e. as an infeasible individual.

Reproducibility: every random draw comes from the single :class:`numpy.random.Generator` given
to :func:`minimize`, so the same seed gives bit-for-bit identical results.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy import optimize

__all__ = ["GAConfig", "GAResult", "Generation", "decode", "encode", "minimize"]

CostFunction = Callable[[np.ndarray], ArrayLike]

_MAX_BITS = 32
_BINARY_CROSSOVERS = ("single_point", "uniform")
_REAL_CROSSOVERS = ("sbx", "blx")
_BINARY_MUTATIONS = ("bitflip",)
_REAL_MUTATIONS = ("polynomial", "gaussian")
_POLISH_METHODS = ("nelder-mead", "powell", "l-bfgs-b")
#: Central-difference step of the "l-bfgs-b" polish, as a fraction of each gene's range
#: (about eps**(1/3), the step that balances truncation and rounding error).
_FD_STEP = 6e-6


# --------------------------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------------------------


def _bad(name: str, value: object, accepted: str) -> ValueError:
    return ValueError(f"GAConfig.{name}={value!r} is invalid; accepted: {accepted}")


def _is_int(value: object) -> bool:
    return isinstance(value, Integral) and not isinstance(value, bool)


def _is_real(value: object) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)


@dataclass(frozen=True)
class GAConfig:
    """All GA settings (immutable, validated on construction).

    Attributes:
        population: Fixed population size n (>= 2).
        generations: Generation budget (>= 0); generation 0 is the random initial population,
            so at most ``population + generations * (population - elite)`` GA evaluations.
        encoding: ``"binary"`` (Goldberg simple GA) or ``"real"`` (real-coded GA).
        bits_per_gene: Bits per gene for the binary encoding (1..32). The chromosome length is
            ``L = d * bits_per_gene``; a gene's quantisation step is ``(hi - lo) / (2**bits - 1)``.
        gray: Gray-code the binary genes (adjacent values differ by one bit).
        selection: ``"tournament"`` (size ``tournament_size``, with replacement) or
            ``"roulette"`` (fitness-proportional, stochastic universal sampling).
        tournament_size: Individuals per tournament (>= 1). Only used by tournament selection.
        scaling: Fitness scaling for roulette selection: ``"linear"`` (Goldberg's linear
            scaling, max scaled fitness = ``scaling_pressure`` x mean), ``"rank"`` (linear
            ranking, best gets ``scaling_pressure`` / n) or ``"none"``. Raw fitness for
            minimisation is ``J_worst - J`` (worst finite cost in the population); infeasible
            individuals get fitness 0. Ignored by tournament selection.
        scaling_pressure: Goldberg's C_mult (> 1) for linear scaling; selection pressure s in
            [1, 2] for rank scaling.
        crossover: ``"single_point"`` / ``"uniform"`` (binary) or ``"sbx"`` / ``"blx"`` (real).
            ``None`` selects ``"uniform"`` for binary and ``"blx"`` for real.
        crossover_prob: Probability that a mating pair is crossed (else the parents are copied).
        crossover_eta: SBX distribution index (>= 0; larger = children closer to parents).
        blx_alpha: BLX-alpha extension factor (>= 0).
        mutation: ``"bitflip"`` (binary) or ``"polynomial"`` / ``"gaussian"`` (real). ``None``
            selects ``"bitflip"`` for binary and ``"polynomial"`` for real.
        mutation_prob: Mutation probability per bit (binary) or per gene (real) in [0, 1].
            ``None`` means ``1 / L`` (binary) or ``1 / d`` (real), i.e. one mutation per child
            on average.
        mutation_eta: Polynomial-mutation distribution index (>= 0).
        mutation_sigma: Gaussian-mutation standard deviation as a fraction of ``hi - lo``.
        elite: Number of best individuals copied unchanged to the next generation
            (0 <= elite < population). With ``elite >= 1`` the best cost never increases.
        stall_generations: Stop with ``"stalled"`` after this many consecutive generations
            without a significant improvement of the best cost; ``None`` disables.
        stall_rtol: Relative tolerance of a significant improvement: the best must drop below
            the reference best by more than ``stall_rtol * |ref| + stall_atol``; the reference
            is the best at the last significant improvement (so slow creep accumulates).
        stall_atol: Absolute part of the stall tolerance (>= 0).
        target: Stop with ``"target"`` as soon as the best cost is <= target; ``None`` disables.
        polish: ``None``, ``"nelder-mead"``, ``"powell"`` or ``"l-bfgs-b"``: refine the GA's
            best with :func:`scipy.optimize.minimize` inside the bounds. ``"l-bfgs-b"`` takes
            its gradient from central differences (step ``6e-6`` of each gene's range,
            one-sided at a bound) evaluated with the point in ONE batched cost call of
            ``2 d + 1`` rows, so it suits costs whose per-call overhead dominates; the
            cost should be smooth (C1) near the optimum. The polished point (the best point
            seen, probes included) is returned only if it is strictly better than the GA's
            best.
        polish_evaluations: Hard cap on cost evaluations (rows) spent by the polish (>= 1);
            the ``"l-bfgs-b"`` polish stops before a call that would exceed it.
    """

    population: int = 40
    generations: int = 100
    encoding: str = "binary"
    bits_per_gene: int = 16
    gray: bool = True
    selection: str = "tournament"
    tournament_size: int = 3
    scaling: str = "linear"
    scaling_pressure: float = 2.0
    crossover: str | None = None
    crossover_prob: float = 0.9
    crossover_eta: float = 15.0
    blx_alpha: float = 0.3
    mutation: str | None = None
    mutation_prob: float | None = None
    mutation_eta: float = 20.0
    mutation_sigma: float = 0.1
    elite: int = 2
    stall_generations: int | None = 25
    stall_rtol: float = 1e-6
    stall_atol: float = 0.0
    target: float | None = None
    polish: str | None = None
    polish_evaluations: int = 200

    def __post_init__(self) -> None:
        """Validate every field; raise a one-line ValueError naming the offending field."""
        if not _is_int(self.population) or self.population < 2:
            raise _bad("population", self.population, "integer >= 2")
        if not _is_int(self.generations) or self.generations < 0:
            raise _bad("generations", self.generations, "integer >= 0")
        if self.encoding not in ("binary", "real"):
            raise _bad("encoding", self.encoding, "'binary' or 'real'")
        if not _is_int(self.bits_per_gene) or not 1 <= self.bits_per_gene <= _MAX_BITS:
            raise _bad("bits_per_gene", self.bits_per_gene, f"integer in [1, {_MAX_BITS}]")
        if not isinstance(self.gray, bool | np.bool_):
            raise _bad("gray", self.gray, "True or False")
        if self.selection not in ("tournament", "roulette"):
            raise _bad("selection", self.selection, "'tournament' or 'roulette'")
        if not _is_int(self.tournament_size) or self.tournament_size < 1:
            raise _bad("tournament_size", self.tournament_size, "integer >= 1")
        if self.scaling not in ("linear", "rank", "none"):
            raise _bad("scaling", self.scaling, "'linear', 'rank' or 'none'")
        if self.scaling == "rank":
            if not _is_real(self.scaling_pressure) or not 1.0 <= self.scaling_pressure <= 2.0:
                raise _bad("scaling_pressure", self.scaling_pressure, "[1, 2] for rank scaling")
        elif not _is_real(self.scaling_pressure) or self.scaling_pressure <= 1.0:
            raise _bad("scaling_pressure", self.scaling_pressure, "finite float > 1")
        crossovers = _BINARY_CROSSOVERS if self.encoding == "binary" else _REAL_CROSSOVERS
        if self.crossover is not None and self.crossover not in crossovers:
            raise _bad(
                "crossover",
                self.crossover,
                f"None or one of {crossovers} for encoding={self.encoding!r}",
            )
        if not _is_real(self.crossover_prob) or not 0.0 <= self.crossover_prob <= 1.0:
            raise _bad("crossover_prob", self.crossover_prob, "float in [0, 1]")
        if not _is_real(self.crossover_eta) or self.crossover_eta < 0.0:
            raise _bad("crossover_eta", self.crossover_eta, "finite float >= 0")
        if not _is_real(self.blx_alpha) or self.blx_alpha < 0.0:
            raise _bad("blx_alpha", self.blx_alpha, "finite float >= 0")
        mutations = _BINARY_MUTATIONS if self.encoding == "binary" else _REAL_MUTATIONS
        if self.mutation is not None and self.mutation not in mutations:
            raise _bad(
                "mutation",
                self.mutation,
                f"None or one of {mutations} for encoding={self.encoding!r}",
            )
        if self.mutation_prob is not None and (
            not _is_real(self.mutation_prob) or not 0.0 <= self.mutation_prob <= 1.0
        ):
            raise _bad("mutation_prob", self.mutation_prob, "None or float in [0, 1]")
        if not _is_real(self.mutation_eta) or self.mutation_eta < 0.0:
            raise _bad("mutation_eta", self.mutation_eta, "finite float >= 0")
        if not _is_real(self.mutation_sigma) or self.mutation_sigma <= 0.0:
            raise _bad("mutation_sigma", self.mutation_sigma, "finite float > 0")
        if not _is_int(self.elite) or not 0 <= self.elite < self.population:
            raise _bad(
                "elite", self.elite, f"integer in [0, population - 1 = {self.population - 1}]"
            )
        if self.stall_generations is not None and (
            not _is_int(self.stall_generations) or self.stall_generations < 1
        ):
            raise _bad("stall_generations", self.stall_generations, "None or integer >= 1")
        if not _is_real(self.stall_rtol) or self.stall_rtol < 0.0:
            raise _bad("stall_rtol", self.stall_rtol, "finite float >= 0")
        if not _is_real(self.stall_atol) or self.stall_atol < 0.0:
            raise _bad("stall_atol", self.stall_atol, "finite float >= 0")
        if self.target is not None and (
            not isinstance(self.target, Real)
            or isinstance(self.target, bool)
            or math.isnan(self.target)
        ):
            raise _bad("target", self.target, "None or a float (not nan)")
        if self.polish is not None and self.polish not in _POLISH_METHODS:
            raise _bad("polish", self.polish, f"None or one of {_POLISH_METHODS}")
        if not _is_int(self.polish_evaluations) or self.polish_evaluations < 1:
            raise _bad("polish_evaluations", self.polish_evaluations, "integer >= 1")

    # -- presets -------------------------------------------------------------------------------

    @classmethod
    def paper(cls, **changes: Any) -> GAConfig:
        """Settings as stated in the 2005 paper: Goldberg's simple GA, Pc = 0.001, Pm = 0.002.

        "String length of 30" is read as **30 bits per gene** (chromosome length ``30 d``): 30
        bits per gene give the fine resolution a continuous motion parameter needs, whereas 30
        bits per chromosome would leave only 3 bits (8 levels) per gene for 10 genes. The rest
        is Goldberg's SGA: plain binary (no Gray code), roulette-wheel (SUS) selection with
        linear scaling, single-point crossover, bit-flip mutation, no elitism. The paper does
        not state population or generation counts; 50 x 80 is assumed here, with no stall stop.

        What these rates do in practice: with Pc = 0.001 essentially no pair is ever crossed
        (about one crossover in 40 generations of 50), so the search is selection plus very
        rare mutation (Pm is per bit: 0.002 x 300 bits = 0.6 flipped bits per child for 10
        genes, most of them in low-order bits that barely move the phenotype). The population
        quickly fills with copies of a few early good individuals and converges prematurely;
        without elitism the best can even be lost. Use it to reproduce the paper, not to
        optimise.

        Args:
            **changes: Field overrides applied on top of the preset.

        Returns:
            The preset configuration.
        """
        preset = cls(
            population=50,
            generations=80,
            encoding="binary",
            bits_per_gene=30,
            gray=False,
            selection="roulette",
            scaling="linear",
            scaling_pressure=2.0,
            crossover="single_point",
            crossover_prob=0.001,
            mutation="bitflip",
            mutation_prob=0.002,
            elite=0,
            stall_generations=None,
        )
        return preset.replace(**changes) if changes else preset

    @classmethod
    def default(cls, **changes: Any) -> GAConfig:
        """Tuned settings: a short binary GA, then a batched L-BFGS-B polish of its best.

        GA: population 40 x up to 60 generations (<= 2400 evaluations with elite 2), binary
        16-bit Gray-coded genes (resolution 1.5e-5 of the range; Gray code avoids Hamming
        cliffs), tournament selection of size 3 (scale-free, robust to inf costs), uniform
        crossover with Pc = 0.9 (beat single-point), bit-flip mutation at 0.0125 per bit
        (2 flips per child for 10 genes x 16 bits), elitism 2, stall stop after 50
        generations without a relative improvement of 1e-6. Operators, selection and
        encoding were first chosen on sphere, Rastrigin, Rosenbrock and an ill-conditioned
        ellipsoid (10-D and 30-D, 10 seeds).

        Polish: ``"l-bfgs-b"`` with at most 2100 evaluations (the GA's best refined by
        L-BFGS-B with batched central differences, 21-row calls). ``scripts/bench.py`` on
        liftmj's sample lift (gap to the best-known J* = 1.59348 from a 40-start L-BFGS-B
        search, 5 seeds, same run): this default put every seed within 0.006 % of J* at a
        median ``solve`` time of 0.9 s; the plain GA at equal wall time (300 generations)
        left median gaps of 1.8 % (worst 4.2 %); Powell (1.7 %) and Nelder-Mead (0.1 %)
        polishes with single-row calls did worse per second; a real-coded GA alone 17 %;
        scipy's differential_evolution (vectorised) reached 0.001 % at 2.4 s. The paper's
        preset stalls far from the optimum (see `paper`).

        Args:
            **changes: Field overrides applied on top of the preset.

        Returns:
            The preset configuration.
        """
        preset = cls(generations=60, mutation_prob=0.0125, stall_generations=50,
                     polish="l-bfgs-b", polish_evaluations=2100)
        return preset.replace(**changes) if changes else preset

    def replace(self, **changes: Any) -> GAConfig:
        """Return a copy with some fields changed (validated again).

        Args:
            **changes: Field overrides.

        Returns:
            The new configuration.
        """
        return dataclasses.replace(self, **changes)

    @property
    def crossover_operator(self) -> str:
        """The crossover actually used (``crossover`` with ``None`` resolved)."""
        if self.crossover is not None:
            return self.crossover
        return "uniform" if self.encoding == "binary" else "blx"

    @property
    def mutation_operator(self) -> str:
        """The mutation actually used (``mutation`` with ``None`` resolved)."""
        if self.mutation is not None:
            return self.mutation
        return "bitflip" if self.encoding == "binary" else "polynomial"


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------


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
        stop_reason: ``"generations"``, ``"stalled"`` or ``"target"``.
    """

    x: np.ndarray
    f: float
    history: tuple[Generation, ...]
    evaluations: int
    generations: int
    stop_reason: str


# --------------------------------------------------------------------------------------------
# Encoding
# --------------------------------------------------------------------------------------------


def _as_bounds(bounds: ArrayLike, d: int | None = None) -> np.ndarray:
    b = np.asarray(bounds, dtype=float)
    if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] < 1:
        raise ValueError(f"bounds must have shape (d, 2) with d >= 1, got {b.shape}")
    if d is not None and b.shape[0] != d:
        raise ValueError(f"bounds has {b.shape[0]} rows but the data has d={d} genes")
    if not np.all(np.isfinite(b)):
        raise ValueError("bounds must be finite")
    if np.any(b[:, 0] > b[:, 1]):
        raise ValueError("bounds must satisfy lo <= hi for every gene")
    return b


def _check_bits(bits: int) -> int:
    if not _is_int(bits) or not 1 <= bits <= _MAX_BITS:
        raise ValueError(f"bits={bits!r} is invalid; accepted: integer in [1, {_MAX_BITS}]")
    return int(bits)


def encode(x: ArrayLike, bounds: ArrayLike, bits: int, gray: bool) -> np.ndarray:
    """Encode points as fixed-point binary chromosomes (most significant bit first).

    Each gene is clipped to its bounds and rounded to the nearest of the ``2**bits`` levels
    ``lo + k * (hi - lo) / (2**bits - 1)``, so ``decode(encode(x))`` is within half a
    quantisation step of the clipped ``x``.

    Args:
        x: Points, shape (n, d) (or (d,), treated as (1, d)).
        bounds: Box, shape (d, 2) as ``[lo, hi]`` rows.
        bits: Bits per gene, 1..32.
        gray: Use reflected Gray code instead of plain binary.

    Returns:
        Chromosomes, shape (n, d * bits), dtype uint8 with values 0/1; gene j occupies
        columns ``j * bits : (j + 1) * bits``.
    """
    bits = _check_bits(bits)
    xa = np.atleast_2d(np.asarray(x, dtype=float))
    if xa.ndim != 2:
        raise ValueError(f"x must have shape (n, d), got {np.shape(x)}")
    b = _as_bounds(bounds, xa.shape[1])
    lo, span = b[:, 0], b[:, 1] - b[:, 0]
    levels = float(2**bits - 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(span > 0, (xa - lo) / np.where(span > 0, span, 1.0), 0.0)
    u = np.nan_to_num(u, nan=0.0)
    k = np.rint(np.clip(u, 0.0, 1.0) * levels).astype(np.uint64)
    if gray:
        k ^= k >> np.uint64(1)
    shifts = np.arange(bits - 1, -1, -1, dtype=np.uint64)
    out = ((k[:, :, None] >> shifts) & np.uint64(1)).astype(np.uint8)
    return out.reshape(xa.shape[0], xa.shape[1] * bits)


class _Decoder:
    """Precomputed, fast decoder for one (bounds, bits, gray) combination."""

    def __init__(self, bounds: np.ndarray, bits: int, gray: bool) -> None:
        self.d = bounds.shape[0]
        self.bits = bits
        self.gray = gray
        self.lo = bounds[:, 0].copy()
        self.scale = (bounds[:, 1] - bounds[:, 0]) / float(2**bits - 1)
        self.weights = 2.0 ** np.arange(bits - 1, -1, -1, dtype=float)

    def __call__(self, chrom: np.ndarray) -> np.ndarray:
        n = chrom.shape[0]
        g = chrom.reshape(n, self.d, self.bits)
        if self.gray:
            g = np.bitwise_xor.accumulate(g, axis=2)
        k = g @ self.weights  # exact: sum < 2**53
        return self.lo + k * self.scale


def decode(chromosomes: ArrayLike, bounds: ArrayLike, bits: int, gray: bool) -> np.ndarray:
    """Decode binary chromosomes produced by :func:`encode` back to points.

    Args:
        chromosomes: 0/1 array, shape (n, d * bits) (or (d * bits,), treated as (1, ...)).
        bounds: Box, shape (d, 2).
        bits: Bits per gene, 1..32.
        gray: Chromosomes are Gray coded.

    Returns:
        Points, shape (n, d), each gene ``lo + k * (hi - lo) / (2**bits - 1)``.
    """
    bits = _check_bits(bits)
    c = np.atleast_2d(np.asarray(chromosomes))
    b = _as_bounds(bounds)
    if c.ndim != 2 or c.shape[1] != b.shape[0] * bits:
        raise ValueError(
            f"chromosomes must have shape (n, d * bits) = (n, {b.shape[0] * bits}), got {c.shape}"
        )
    if not np.all((c == 0) | (c == 1)):
        raise ValueError("chromosomes must contain only 0 and 1")
    return _Decoder(b, bits, gray)(c.astype(np.uint8))


# --------------------------------------------------------------------------------------------
# GA operators (all vectorised over the population)
# --------------------------------------------------------------------------------------------


def _evaluate(cost: CostFunction, x: np.ndarray) -> np.ndarray:
    f = np.asarray(cost(x), dtype=float)
    if f.shape != (x.shape[0],):
        f = f.reshape(-1) if f.size == x.shape[0] else f
        if f.shape != (x.shape[0],):
            raise ValueError(
                f"cost must return shape ({x.shape[0]},) for input {x.shape}, got {f.shape}"
            )
    return np.where(np.isfinite(f), f, np.inf)


def _select(f: np.ndarray, count: int, config: GAConfig, rng: np.random.Generator) -> np.ndarray:
    """Return ``count`` parent indices (random order) selected from costs ``f`` (n,)."""
    n = f.shape[0]
    if config.selection == "tournament":
        entrants = rng.integers(0, n, size=(count, config.tournament_size))
        winners = np.argmin(f[entrants], axis=1)
        return entrants[np.arange(count), winners]
    p = _selection_probabilities(f, config)
    # Stochastic universal sampling: equally spaced pointers with one random offset.
    pointers = (rng.random() + np.arange(count)) / count
    cdf = np.cumsum(p)
    cdf[-1] = 1.0
    idx = np.minimum(np.searchsorted(cdf, pointers, side="right"), n - 1)
    return idx[rng.permutation(count)]


def _selection_probabilities(f: np.ndarray, config: GAConfig) -> np.ndarray:
    n = f.shape[0]
    finite = np.isfinite(f)
    if not finite.any():
        return np.full(n, 1.0 / n)
    if config.scaling == "rank":
        s = config.scaling_pressure
        order = np.argsort(f, kind="stable")  # best first, infeasible last
        rank = np.empty(n)
        rank[order] = np.arange(n - 1, -1, -1, dtype=float)  # best gets n - 1
        p = (2.0 - s) / n + 2.0 * rank * (s - 1.0) / (n * (n - 1))
        return p / p.sum()
    raw = np.zeros(n)
    raw[finite] = np.max(f[finite]) - f[finite]
    if config.scaling == "linear":
        raw[finite] = _linear_scale(raw[finite], config.scaling_pressure)
    total = raw.sum()
    if not total > 0.0:
        # All feasible individuals equally fit: choose uniformly among them.
        return finite / finite.sum()
    return raw / total


def _linear_scale(fit: np.ndarray, c_mult: float) -> np.ndarray:
    """Goldberg's linear scaling f' = a f + b (mean preserved, max -> c_mult * mean, f' >= 0)."""
    fmin, fmax, favg = fit.min(), fit.max(), fit.mean()
    if not fmax > favg:
        return fit
    if fmin > (c_mult * favg - fmax) / (c_mult - 1.0):
        delta = fmax - favg
        a = (c_mult - 1.0) * favg / delta
        b = favg * (fmax - c_mult * favg) / delta
    else:
        delta = favg - fmin
        a = favg / delta
        b = -fmin * favg / delta
    return np.maximum(a * fit + b, 0.0)


def _crossover_binary(
    p1: np.ndarray, p2: np.ndarray, config: GAConfig, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    m, length = p1.shape
    cross = np.asarray(rng.random(size=(m,)) < config.crossover_prob)
    if config.crossover_operator == "uniform":
        mask = rng.random((m, length)) < 0.5
    else:
        if length < 2:
            return p1.copy(), p2.copy()
        cut = np.asarray(rng.integers(1, length, size=m))
        mask = np.arange(length) >= cut[:, None]
    mask &= cross[:, None]
    return np.where(mask, p2, p1), np.where(mask, p1, p2)


def _mutate_binary(c: np.ndarray, pm: float, rng: np.random.Generator) -> np.ndarray:
    flips = rng.random(c.shape) < pm
    return c ^ flips.astype(np.uint8)


def _crossover_real(
    p1: np.ndarray,
    p2: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    config: GAConfig,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    m, d = p1.shape
    cross = np.asarray(rng.random(size=(m,)) < config.crossover_prob)
    if config.crossover_operator == "sbx":
        u = rng.random((m, d))
        active = (rng.random((m, d)) < 0.5) & cross[:, None]
        e = 1.0 / (config.crossover_eta + 1.0)
        beta = np.where(u <= 0.5, (2.0 * u) ** e, (0.5 / (1.0 - u)) ** e)
        beta = np.where(active, beta, 1.0)
        c1 = 0.5 * ((1.0 + beta) * p1 + (1.0 - beta) * p2)
        c2 = 0.5 * ((1.0 - beta) * p1 + (1.0 + beta) * p2)
    else:
        a = config.blx_alpha
        low, high = np.minimum(p1, p2), np.maximum(p1, p2)
        width = high - low
        u1, u2 = rng.random((m, d)), rng.random((m, d))
        c1 = low - a * width + u1 * (1.0 + 2.0 * a) * width
        c2 = low - a * width + u2 * (1.0 + 2.0 * a) * width
        c1 = np.where(cross[:, None], c1, p1)
        c2 = np.where(cross[:, None], c2, p2)
    return np.clip(c1, lo, hi), np.clip(c2, lo, hi)


def _mutate_real(
    x: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    pm: float,
    config: GAConfig,
    rng: np.random.Generator,
) -> np.ndarray:
    span = hi - lo
    mutate = rng.random(x.shape) < pm
    if config.mutation_operator == "gaussian":
        step = rng.standard_normal(x.shape) * (config.mutation_sigma * span)
        y = x + step
    else:
        # Bounded polynomial mutation (Deb & Goyal 1996; Deb 2001).
        u = rng.random(x.shape)
        eta1 = config.mutation_eta + 1.0
        safe = np.where(span > 0, span, 1.0)
        d1 = (x - lo) / safe
        d2 = (hi - x) / safe
        left = 2.0 * u + (1.0 - 2.0 * u) * (1.0 - d1) ** eta1
        right = 2.0 * (1.0 - u) + 2.0 * (u - 0.5) * (1.0 - d2) ** eta1
        with np.errstate(invalid="ignore"):
            dq = np.where(
                u < 0.5,
                np.maximum(left, 0.0) ** (1.0 / eta1) - 1.0,
                1.0 - np.maximum(right, 0.0) ** (1.0 / eta1),
            )
        y = x + dq * span
    return np.clip(np.where(mutate, y, x), lo, hi)


# --------------------------------------------------------------------------------------------
# Main loop
# --------------------------------------------------------------------------------------------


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


@dataclass
class _PolishState:
    """Mutable book-keeping of the polish objective (evaluations used, best point seen)."""

    n: int
    x: np.ndarray
    f: float


class _PolishBudgetError(Exception):
    """Raised inside the polish objective when its evaluation budget is spent."""


def _polish(
    cost: CostFunction,
    x0: np.ndarray,
    f0: float,
    bounds: np.ndarray,
    config: GAConfig,
) -> tuple[np.ndarray, float, int]:
    """Locally refine ``x0``; return (best x, best f, evaluations used)."""
    if config.polish == "l-bfgs-b":
        return _polish_lbfgsb(cost, x0, f0, bounds, config.polish_evaluations)
    lo, hi = bounds[:, 0], bounds[:, 1]
    budget = config.polish_evaluations
    state = _PolishState(n=0, x=x0.copy(), f=f0)

    def fun(z: np.ndarray) -> float:
        if state.n >= budget:
            raise _PolishBudgetError
        z = np.clip(np.asarray(z, dtype=float), lo, hi)
        state.n += 1
        val = float(_evaluate(cost, z[None, :])[0])
        if val < state.f:
            state.x, state.f = z.copy(), val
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
    cost: CostFunction, x0: np.ndarray, f0: float, bounds: np.ndarray, budget: int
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
        f = _evaluate(cost, probes)
        state.n += rows
        i = int(np.argmin(f))
        if f[i] < state.f:
            state.x, state.f = probes[i].copy(), float(f[i])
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


def minimize(
    cost: CostFunction,
    bounds: ArrayLike,
    *,
    config: GAConfig | None = None,
    rng: np.random.Generator,
    progress: Callable[[int, float], None] | None = None,
    initial: ArrayLike | None = None,
) -> GAResult:
    """Minimise a vectorised cost over a box with a genetic algorithm.

    Args:
        cost: ``cost(x) -> f`` with ``x`` of shape (n, d) and ``f`` of shape (n,). Called once
            per generation with all new individuals; non-finite values mean "infeasible".
        bounds: Box, shape (d, 2) as ``[lo, hi]`` rows (finite, lo <= hi), any d >= 1.
        config: GA settings; ``None`` means :meth:`GAConfig.default`.
        rng: The only source of randomness (same seed -> identical result).
        progress: Optional callback ``progress(generation_index, best_cost)``, called after
            every generation including generation 0.
        initial: Optional seed points, shape (m, d) with m <= population (or (d,)); they are
            clipped to the bounds (and quantised for the binary encoding) and replace the first
            m random individuals of generation 0.

    Returns:
        The :class:`GAResult`.

    Raises:
        ValueError: If bounds, initial or the cost's output shape are invalid.
    """
    cfg = GAConfig.default() if config is None else config
    b = _as_bounds(bounds)
    d = b.shape[0]
    lo, hi = b[:, 0], b[:, 1]
    n, elite = cfg.population, cfg.elite
    binary = cfg.encoding == "binary"
    length = d * cfg.bits_per_gene if binary else d
    pm = (1.0 / length) if cfg.mutation_prob is None else float(cfg.mutation_prob)

    # ---- generation 0 ------------------------------------------------------------------------
    if binary:
        decoder = _Decoder(b, cfg.bits_per_gene, cfg.gray)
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
    f = _evaluate(cost, x)
    evaluations = n
    history = [_stats(0, f, evaluations)]
    if progress is not None:
        progress(0, history[-1].best)

    n_children = n - elite
    n_pairs = (n_children + 1) // 2
    ref_best = history[-1].best
    since_improvement = 0
    index = 0
    stop_reason = "generations"

    def _stop() -> str | None:
        best = history[-1].best
        if cfg.target is not None and best <= cfg.target:
            return "target"
        if cfg.stall_generations is not None and since_improvement >= cfg.stall_generations:
            return "stalled"
        if index >= cfg.generations:
            return "generations"
        return None

    reason = _stop()
    while reason is None:
        index += 1
        order = np.argsort(f, kind="stable")
        elite_idx = order[:elite]
        parents = _select(f, 2 * n_pairs, cfg, rng)
        p1, p2 = genome[parents[0::2]], genome[parents[1::2]]
        if binary:
            c1, c2 = _crossover_binary(p1, p2, cfg, rng)
            children = np.concatenate([c1, c2])[:n_children]
            children = _mutate_binary(children, pm, rng)
            child_x = decoder(children)
        else:
            c1, c2 = _crossover_real(p1, p2, lo, hi, cfg, rng)
            children = np.concatenate([c1, c2])[:n_children]
            children = _mutate_real(children, lo, hi, pm, cfg, rng)
            child_x = children
        child_f = _evaluate(cost, child_x)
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
    stop_reason = reason

    i_best = int(np.argmin(f))
    best_x, best_f = x[i_best].astype(float, copy=True), float(f[i_best])
    if cfg.polish is not None and math.isfinite(best_f):
        px, pf, used = _polish(cost, best_x, best_f, b, cfg)
        evaluations += used
        if pf < best_f:
            best_x, best_f = px, pf
    return GAResult(
        x=best_x,
        f=best_f,
        history=tuple(history),
        evaluations=evaluations,
        generations=index,
        stop_reason=stop_reason,
    )
