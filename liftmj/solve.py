"""Solve a lifting task: the genetic algorithm on the task's cost, and the result it gives.

`solve(task)` runs the GA (`liftmj.ga`) on `Problem(task).cost`, one batched call per
generation, and returns a `Result`: the best genes, J and its terms, the optimiser's
history and counts, and the full time histories of the optimum on a fine report grid.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Callable

import numpy as np

from liftmj import ga
from liftmj.cost import Evaluation, Problem
from liftmj.task import Task

#: Rows per second of lift in the reported time histories (timeseries.csv).
REPORT_RATE_HZ = 200.0


@dataclasses.dataclass(frozen=True)
class Result:
    """The optimal lift of a task.

    Attributes:
        task: The task solved.
        genes: (n_genes,) best knot angles, rad.
        J: Cost at the task's own integration samples (what the optimiser minimised).
        terms: J's parts: effort and each penalty.
        violations: Largest violation of each constraint type (SI units), on the report
            grid (finer than the optimiser's, so that nothing slips between its samples).
        history: Per generation: best, mean, worst J and cumulative evaluations.
        evaluations: Cost evaluations (trajectories) in all.
        dynamics_samples: Inverse-dynamics states evaluated in all.
        wall_s: Wall time of the optimisation, s.
        seed: Seed of the random generator.
        config: GA settings (None for a measured motion).
        stop_reason: Why the GA stopped (`generations`, `stalled` or `target`), or `measured`.
        report: The optimum evaluated on the report grid (REPORT_RATE_HZ rows per second);
            for a measured motion, the measured samples themselves.
        source: `predicted` (solved by the GA) or `measured` (`liftmj.measured`: no GA, empty
            genes and history, the angles kept in `report`).
    """

    task: Task
    genes: np.ndarray
    J: float
    terms: dict[str, float]
    violations: dict[str, float]
    history: tuple[ga.Generation, ...]
    evaluations: int
    dynamics_samples: int
    wall_s: float
    seed: int
    config: ga.GAConfig | None
    stop_reason: str
    report: Evaluation
    source: str = "predicted"

    def write(self, out_dir: str | os.PathLike[str]) -> None:
        """Write the result files (see `liftmj.results`)."""
        from liftmj import results  # results imports this module's Result

        results.write(self, out_dir)

    @classmethod
    def read(cls, out_dir: str | os.PathLike[str]) -> Result:
        """Load a result folder written by `write`."""
        from liftmj import results

        return results.read(out_dir)


def report_problem(task: Task, *, nthread: int | None = None) -> Problem:
    """The task's problem on the fine report grid (≥ REPORT_RATE_HZ samples per second)."""
    samples = max(task.samples, math.ceil(REPORT_RATE_HZ * task.duration_s))
    return Problem(task, samples=samples, nthread=nthread)


def solve(
    task: Task,
    *,
    seed: int = 0,
    ga_config: ga.GAConfig | None = None,
    progress: Callable[[int, float], None] | None = None,
    nthread: int | None = None,
) -> Result:
    """Find the optimal lift of a task.

    Args:
        task: The task.
        seed: Seed of the one `numpy.random.Generator` behind every random draw.
        ga_config: GA settings (default `GAConfig.default()`).
        progress: Called as progress(generation, best J) after every generation.
        nthread: Threads of the batched dynamics (default all CPUs; use 1 per worker when
            running cases in parallel).

    Returns:
        The result; the same seed and settings give the same result, bit for bit.
    """
    config = ga_config or ga.GAConfig.default()
    problem = Problem(task, nthread=nthread)
    rng = np.random.default_rng(seed)
    start = time.perf_counter()
    out = ga.minimize(problem.cost, problem.bounds, config=config, rng=rng, progress=progress,
                      initial=problem.planner.initial_genes()[None])
    wall = time.perf_counter() - start
    best = problem.evaluate(out.x)
    report = report_problem(task, nthread=nthread).evaluate(out.x)
    return Result(
        task=task,
        genes=out.x,
        J=best.J,
        terms=best.terms,
        violations=report.violations,  # on the fine grid: nothing slips between samples
        history=out.history,
        evaluations=problem.evaluations,
        dynamics_samples=problem.dynamics_samples,
        wall_s=wall,
        seed=seed,
        config=config,
        stop_reason=out.stop_reason,
        report=report,
    )
