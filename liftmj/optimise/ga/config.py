"""GA settings: the validated, immutable `GAConfig` and its presets (`paper`, `default`)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any

import numpy as np

from liftmj._check import InputError, fail

MAX_BITS = 32
#: Largest population, generation budget (also the finish's iterations) and polish budget:
#: far above any useful setting (the default is 40 x 60 and 170), low enough that a typing
#: slip is refused, not run.
#: The machine's memory bounds the population further (`liftmj.optimise.solve.check_budget`).
MAX_POPULATION = 100_000
MAX_GENERATIONS = 100_000
MAX_POLISH_EVALUATIONS = 10_000_000
_BINARY_CROSSOVERS = ("single_point", "uniform")
_REAL_CROSSOVERS = ("sbx", "blx")
_BINARY_MUTATIONS = ("bitflip",)
_REAL_MUTATIONS = ("polynomial", "gaussian")
_POLISH_METHODS = ("nelder-mead", "powell", "l-bfgs-b", "least-squares")


def _bad(name: str, value: object, accepted: str) -> InputError:
    return fail(f"GAConfig.{name}", value, accepted)


def is_int(value: object) -> bool:
    return isinstance(value, Integral) and not isinstance(value, bool)


def is_real(value: object) -> bool:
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
        polish: ``None``, ``"nelder-mead"``, ``"powell"``, ``"l-bfgs-b"`` or
            ``"least-squares"``: refine the GA's
            best inside the bounds (:func:`scipy.optimize.minimize` or, for
            ``"least-squares"``, :func:`scipy.optimize.least_squares`). ``"l-bfgs-b"`` takes
            its gradient from central differences (step ``6e-6`` of each gene's range,
            one-sided at a bound) evaluated with the point in ONE batched cost call of
            ``2 d + 1`` rows, so it suits costs whose per-call overhead dominates; the
            cost should be smooth (C1) near the optimum. ``"least-squares"`` runs
            bounded trust-region Gauss-Newton (`scipy.optimize.least_squares`, trf) on a
            cost that is a sum of squares and offers ``residuals``, ``jacobian`` and
            ``jacobian_rows`` (see `liftmj.optimise.ga.LeastSquaresCost`); it suits many
            genes, since its Jacobian need not cost 2 d rows. The polished point (the best point
            seen, probes included) is returned only if it is strictly better than the GA's
            best.
        polish_evaluations: Hard cap on cost evaluations (rows) spent by the polish (>= 1);
            the ``"l-bfgs-b"`` polish stops before a call that would exceed it.
        finish_iterations: After the last least-squares level of a solve (`liftmj.solve`;
            not after a raw GA, `polish=None` on the task's basis, whose raw result is the
            lift), up to this many L-BFGS-B iterations (>= 1) on the cost with its gradient
            2 Jᵀr from the cost's Jacobian (`liftmj.optimise.ga.quasi_newton`); None
            (default): none. Trust-region least squares models the cost by its residuals' first
            derivatives only, so on a cost whose residuals stay large at the optimum (the
            pure-moment objective) it stops early, well above the optimum; the
            quasi-Newton finish learns the curvature it misses. A least-squares cost only.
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
    # Left out of results.json when None, so that results written before it read back
    # (`liftmj._schema.OMIT_IF_NONE`, spelt out: the GA imports nothing of the records).
    finish_iterations: int | None = dataclasses.field(default=None,
                                                      metadata={"omit_if_none": True})

    def __post_init__(self) -> None:
        """Validate every field; raise a one-line ValueError naming the offending field."""
        if not is_int(self.population) or not 2 <= self.population <= MAX_POPULATION:
            raise _bad("population", self.population, f"integer in [2, {MAX_POPULATION}]")
        if not is_int(self.generations) or not 0 <= self.generations <= MAX_GENERATIONS:
            raise _bad("generations", self.generations, f"integer in [0, {MAX_GENERATIONS}]")
        if self.encoding not in ("binary", "real"):
            raise _bad("encoding", self.encoding, "'binary' or 'real'")
        if not is_int(self.bits_per_gene) or not 1 <= self.bits_per_gene <= MAX_BITS:
            raise _bad("bits_per_gene", self.bits_per_gene, f"integer in [1, {MAX_BITS}]")
        if not isinstance(self.gray, bool | np.bool_):
            raise _bad("gray", self.gray, "True or False")
        if self.selection not in ("tournament", "roulette"):
            raise _bad("selection", self.selection, "'tournament' or 'roulette'")
        if not is_int(self.tournament_size) or self.tournament_size < 1:
            raise _bad("tournament_size", self.tournament_size, "integer >= 1")
        if self.scaling not in ("linear", "rank", "none"):
            raise _bad("scaling", self.scaling, "'linear', 'rank' or 'none'")
        if self.scaling == "rank":
            if not is_real(self.scaling_pressure) or not 1.0 <= self.scaling_pressure <= 2.0:
                raise _bad("scaling_pressure", self.scaling_pressure, "[1, 2] for rank scaling")
        elif not is_real(self.scaling_pressure) or self.scaling_pressure <= 1.0:
            raise _bad("scaling_pressure", self.scaling_pressure, "finite float > 1")
        crossovers = _BINARY_CROSSOVERS if self.encoding == "binary" else _REAL_CROSSOVERS
        if self.crossover is not None and self.crossover not in crossovers:
            raise _bad(
                "crossover",
                self.crossover,
                f"None or one of {crossovers} for encoding={self.encoding!r}",
            )
        if not is_real(self.crossover_prob) or not 0.0 <= self.crossover_prob <= 1.0:
            raise _bad("crossover_prob", self.crossover_prob, "float in [0, 1]")
        if not is_real(self.crossover_eta) or self.crossover_eta < 0.0:
            raise _bad("crossover_eta", self.crossover_eta, "finite float >= 0")
        if not is_real(self.blx_alpha) or self.blx_alpha < 0.0:
            raise _bad("blx_alpha", self.blx_alpha, "finite float >= 0")
        mutations = _BINARY_MUTATIONS if self.encoding == "binary" else _REAL_MUTATIONS
        if self.mutation is not None and self.mutation not in mutations:
            raise _bad(
                "mutation",
                self.mutation,
                f"None or one of {mutations} for encoding={self.encoding!r}",
            )
        if self.mutation_prob is not None and (
            not is_real(self.mutation_prob) or not 0.0 <= self.mutation_prob <= 1.0
        ):
            raise _bad("mutation_prob", self.mutation_prob, "None or float in [0, 1]")
        if not is_real(self.mutation_eta) or self.mutation_eta < 0.0:
            raise _bad("mutation_eta", self.mutation_eta, "finite float >= 0")
        if not is_real(self.mutation_sigma) or self.mutation_sigma <= 0.0:
            raise _bad("mutation_sigma", self.mutation_sigma, "finite float > 0")
        if not is_int(self.elite) or not 0 <= self.elite < self.population:
            raise _bad(
                "elite", self.elite, f"integer in [0, population - 1 = {self.population - 1}]"
            )
        if self.stall_generations is not None and (
            not is_int(self.stall_generations) or self.stall_generations < 1
        ):
            raise _bad("stall_generations", self.stall_generations, "None or integer >= 1")
        if not is_real(self.stall_rtol) or self.stall_rtol < 0.0:
            raise _bad("stall_rtol", self.stall_rtol, "finite float >= 0")
        if not is_real(self.stall_atol) or self.stall_atol < 0.0:
            raise _bad("stall_atol", self.stall_atol, "finite float >= 0")
        if self.target is not None and (
            not isinstance(self.target, Real)
            or isinstance(self.target, bool)
            or math.isnan(self.target)
        ):
            raise _bad("target", self.target, "None or a float (not nan)")
        if self.polish is not None and self.polish not in _POLISH_METHODS:
            raise _bad("polish", self.polish, f"None or one of {_POLISH_METHODS}")
        if (not is_int(self.polish_evaluations)
                or not 1 <= self.polish_evaluations <= MAX_POLISH_EVALUATIONS):
            raise _bad("polish_evaluations", self.polish_evaluations,
                       f"integer in [1, {MAX_POLISH_EVALUATIONS}]")
        if self.finish_iterations is not None and (
                not is_int(self.finish_iterations)
                or not 1 <= self.finish_iterations <= MAX_GENERATIONS):
            raise _bad("finish_iterations", self.finish_iterations,
                       f"None or an integer in [1, {MAX_GENERATIONS}]")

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
        """Tuned settings: a short binary GA, then a short least-squares polish of its best.

        GA: population 40 x up to 60 generations (<= 2400 evaluations with elite 2), binary
        16-bit Gray-coded genes (resolution 1.5e-5 of the range; Gray code avoids Hamming
        cliffs), tournament selection of size 3 (scale-free, robust to inf costs), uniform
        crossover with Pc = 0.9 (beat single-point), bit-flip mutation at 0.0125 per bit
        (2 flips per child for 10 genes x 16 bits), elitism 2, stall stop after 50
        generations without a relative improvement of 1e-6. Operators, selection and
        encoding were first chosen on sphere, Rastrigin, Rosenbrock and an ill-conditioned
        ellipsoid (10-D and 30-D, 10 seeds).

        Polish: ``"least-squares"`` with at most 170 evaluations (10 Gauss-Newton steps of one
        residual row and a 3 n + 1-row Jacobian for n joints: 16 rows for the paper's five,
        about 8 steps with the lumbar joint). `liftmj.solve` runs the GA and this polish on a
        coarse grid of `solve.GA_SAMPLES` intervals, then least squares on the task's grid
        (and the penalty continuation). On the sample lift (``scripts/bench.py``, 5 seeds)
        every seed ends within 0.077 % of the best-known J* = 1.51243 (the continuation's
        strength rounds give that up) at a median ``solve`` time of 0.34 s (0.34-0.36 s in
        two other runs on this shared 2-core machine, 0.42 s in one while it was busier);
        the previous default (the GA on the task's grid and a 2100-row L-BFGS-B polish) took
        1.0-1.1 s for 0.080 %. On 27
        penalty-dominated heavy factorial runs (``scripts/polish_study.py --against``) it ends
        higher than that previous default in 2 (worst +2.9 %: the seeds of either land in
        minima a few per cent apart) and lower in 4, and no case's median over its seeds is
        higher. The 2100-row L-BFGS-B polish on the coarse grid instead: higher in 2 and lower
        in 6, but 0.48-0.50 s on the sample (over the 0.4 s goal). At about the previous
        default's evaluations the GA alone left a median gap of 36 %, a real-coded GA 387 %,
        scipy's differential_evolution 1.2 % (0.02 % with its own polish, at 1.9 s); Powell
        and Nelder-Mead polishes reached the same J at 1.1-1.2 s. The paper's preset stalls
        far from the optimum (see `paper`).

        Args:
            **changes: Field overrides applied on top of the preset.

        Returns:
            The preset configuration.
        """
        preset = cls(generations=60, mutation_prob=0.0125, stall_generations=50,
                     polish="least-squares", polish_evaluations=170)
        return preset.replace(**changes) if changes else preset

    def keeps_raw_result(self, levels: int) -> bool:
        """Whether a solve of this many basis sizes (`liftmj.optimise.solve.stages`) ends with
        the GA's raw result: no polish and the GA on the task's basis alone, so no least
        squares and no finish follow."""
        return self.polish is None and levels == 1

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
