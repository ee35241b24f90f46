"""Solve a lifting task: the genetic algorithm on the task's cost, and the result it gives.

`solve(task)` runs the GA (`liftmj.ga`) on `Problem(task).cost`, one batched call per
generation, and returns a `Result`: the best genes, J and its terms, the optimiser's
history and counts, and the full time histories of the optimum on a fine report grid.

A GA only searches well in a few dimensions (the paper's 10 genes; at 30–40 it no longer
converges). A richer basis is therefore solved coarse to fine: the GA (and its polish)
runs on the same family with about GA_MAX_GENES genes, and each finer level, up to the
task's basis size, starts from the previous motion fitted onto it and is polished by
trust-region least squares with the cost's own Jacobian (`Problem.jacobian`).
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Callable, Sequence

import numpy as np

from liftmj import ga
from liftmj.cost import Evaluation, Problem
from liftmj.task import JOINTS, Task

#: Rows per second of lift in the reported time histories (timeseries.csv).
REPORT_RATE_HZ = 200.0

#: Most genes the GA searches directly; richer bases are solved coarse to fine.
GA_MAX_GENES = 20

#: Evaluation budget (rows, Jacobians included) of the least-squares polish of each finer
#: level: about 300 Gauss-Newton iterations.
LEVEL_EVALUATIONS = 300 * (1 + Problem.jacobian_rows)


@dataclasses.dataclass(frozen=True)
class Level:
    """One level of a coarse-to-fine solve.

    Attributes:
        basis_size: Genes per joint at this level.
        J: Cost after the level, on its own samples (coarse levels: the task's, but no
            more than the default 60 unless a bspline's knot spans need more).
        evaluations: Cost evaluations (rows) the level used.
        wall_s: Wall time of the level, s.
    """

    basis_size: int
    J: float
    evaluations: int
    wall_s: float


@dataclasses.dataclass(frozen=True)
class Result:
    """The optimal lift of a task.

    Attributes:
        task: The task solved.
        genes: (n_genes,) best genes (knot angles or control points), rad.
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
        levels: The coarse-to-fine levels, coarsest (the GA's) first; a single level when
            the GA solved the task's basis directly.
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
    levels: tuple[Level, ...] = ()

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


def levels(task: Task) -> tuple[int, ...]:
    """Basis sizes solved in turn for a task, coarsest first, ending at its basis size.

    The size halves (rounding up) from the task's until the GA's level has at most
    GA_MAX_GENES genes; e.g. 30 -> (4, 8, 15, 30), and the paper's 2 -> (2,).
    """
    sizes = [task.basis_size]
    while sizes[-1] * len(JOINTS) > GA_MAX_GENES:
        sizes.append(math.ceil(sizes[-1] / 2))
    return tuple(reversed(sizes))


def solve(
    task: Task,
    *,
    seed: int = 0,
    ga_config: ga.GAConfig | None = None,
    progress: Callable[[int, float], None] | None = None,
    nthread: int | None = None,
    sizes: Sequence[int] | None = None,
) -> Result:
    """Find the optimal lift of a task.

    Args:
        task: The task.
        seed: Seed of the one `numpy.random.Generator` behind every random draw.
        ga_config: GA settings of the first level (default `GAConfig.default()`).
        progress: Called as progress(generation, best J) after every GA generation.
        nthread: Threads of the batched dynamics (default all CPUs; use 1 per worker when
            running cases in parallel).
        sizes: Basis sizes to solve in turn, ending at the task's (default `levels(task)`);
            `(task.basis_size,)` runs the GA on the task's basis directly.

    Returns:
        The result; the same seed and settings give the same result, bit for bit.
    """
    config = ga_config or ga.GAConfig.default()
    plan = tuple(levels(task) if sizes is None else sizes)
    if not plan or plan[-1] != task.basis_size or min(plan) < 1:
        raise ValueError(f"sizes={plan!r} must be basis sizes >= 1 ending at the task's "
                         f"basis_size={task.basis_size}")
    rng = np.random.default_rng(seed)
    start = time.perf_counter()
    done: list[Level] = []
    genes: np.ndarray | None = None
    problems: list[Problem] = []
    for size in plan:
        clock = time.perf_counter()
        level = task.replace(basis_size=size)
        if size != plan[-1]:  # coarse levels need no more samples than the default grid
            least = 2 * level.bspline_spans if task.basis == "bspline" else 0
            level = level.replace(samples=min(task.samples, max(Task().samples, least)))
        problem = Problem(level, nthread=nthread)
        if not problems:
            out = ga.minimize(problem, problem.bounds, config=config, rng=rng,
                              progress=progress, initial=problem.planner.initial_genes()[None])
            genes, j, history, stop_reason = out.x, out.f, out.history, out.stop_reason
        else:
            assert genes is not None
            previous = problems[-1]
            fitted = problem.planner.fit(
                previous.planner.sample(genes, time_s=problem.planner.time_s).angle)
            genes, j, _ = ga.least_squares(problem, fitted, problem.bounds,
                                           max_evaluations=LEVEL_EVALUATIONS)
        problems.append(problem)
        done.append(Level(basis_size=size, J=j, evaluations=problem.evaluations,
                          wall_s=time.perf_counter() - clock))
    wall = time.perf_counter() - start
    assert genes is not None
    best = problems[-1].evaluate(genes)
    report = report_problem(task, nthread=nthread).evaluate(genes)
    evaluations = sum(p.evaluations for p in problems)
    dynamics_samples = sum(p.dynamics_samples for p in problems)
    return Result(
        task=task,
        genes=genes,
        J=best.J,
        terms=best.terms,
        violations=report.violations,  # on the fine grid: nothing slips between samples
        history=history,
        evaluations=evaluations,
        dynamics_samples=dynamics_samples,
        wall_s=wall,
        seed=seed,
        config=config,
        stop_reason=stop_reason,
        report=report,
        levels=tuple(done),
    )
