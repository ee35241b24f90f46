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
optional local polish of the best individual with :func:`scipy.optimize.minimize`, or, for a
cost that offers its residuals and their Jacobian, :func:`scipy.optimize.least_squares`.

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

Layout: `config` (GAConfig and its presets), `coding` (binary / Gray chromosomes), `operators`
(evaluation, selection, scaling, crossover, mutation), `polish` (the local refinements) and
`loop` (`minimize`, the generational loop, and its result types).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from liftmj.optimise.ga.coding import decode, encode
from liftmj.optimise.ga.config import GAConfig

if TYPE_CHECKING:  # the lazy names, for type checkers
    from liftmj.optimise.ga.loop import GAResult, Generation, StopReason, minimize
    from liftmj.optimise.ga.polish import LeastSquaresCost, least_squares, quasi_newton

#: Names imported on first use: the loop and the polishes import scipy, which the command
#: line's parser (it shows `GAConfig.default()` in --help) should not pay for.
_LAZY = {"GAResult": "loop", "Generation": "loop", "StopReason": "loop", "minimize": "loop",
         "LeastSquaresCost": "polish", "least_squares": "polish", "quasi_newton": "polish"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "GAConfig", "GAResult", "Generation", "LeastSquaresCost", "StopReason", "decode", "encode",
    "least_squares", "minimize", "quasi_newton",
]
