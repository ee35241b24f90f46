"""Solve a lifting task: the genetic algorithm on the task's cost, and the lift it gives.

`solve(task)` runs the GA (`liftmj.optimise.ga`) on the task's cost (`Problem`), one batched
call per generation, polishes its best by least squares, and returns a predicted `Lift`: the
optimum's full time histories on a fine report grid and its `OptimiserRun` (the best genes,
J and its terms, the GA's history and counts).

A GA only searches well in a few dimensions (the paper's 10 genes; at 30–40 it no longer
converges). A richer basis is therefore solved coarse to fine: the GA (and its polish)
runs on the same family with about GA_MAX_GENES genes, and each finer level, up to the
task's basis size, starts from the previous motion fitted onto it and is polished by
trust-region least squares with the cost's own Jacobian (`Problem.jacobian`). The GA only
has to find the optimum's basin, so it searches a coarse time grid (GA_SAMPLES intervals,
a third of the default's states); when its basis is the task's, a least-squares level on the
task's grid follows (`stages`). With `GAConfig.finish_iterations` set, L-BFGS-B on the
cost's gradient finishes the last level (`ga.quasi_newton`): least squares stops early on a
cost whose residuals stay large at the optimum, such as the pure-moment objective.

The penalties are soft: under a heavy load the optimum can buy effort with a box a couple of
centimetres inside the thighs, or with a peak 2 % above the subject's strength that a
slightly different motion would avoid. So when the optimum breaks a constraint by more than
its feasibility tolerance (`feasibility_tolerances`), that group of penalties' weights is
raised tenfold and the motion polished again, up to CONTINUATION_ROUNDS times (penalty
continuation; skipped by a GA run without polish, `GAConfig.polish = None`, whose result is
the raw GA's). The groups are the geometric constraints (joint range, balance, penetration,
floor), which a valid motion must keep, and strength, whose weight is raised only while that
reduces the excess by at least STRENGTH_PROGRESS: a lift beyond the subject's strength ends
with the motion found, reported as exceeding it, not with the effort term drowned out. A
constraint whose weight is zero is off, and its violations start no round.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Sequence

import numpy as np

from liftmj._check import fail, whole
from liftmj._threads import single_threaded_blas
from liftmj.body import Body
from liftmj.body.posture import check_postures
from liftmj.optimise import ga
from liftmj.optimise.cost import Problem, jacobian_rows
from liftmj.progress import ProgressCallback, counter
from liftmj.progress import report as report_step
from liftmj.records import Evaluation, Level, Lift, OptimiserRun, Source
from liftmj.task import BasisKind, Task, feasibility_tolerances

#: Rows per second of lift in the reported time histories (timeseries.csv).
REPORT_RATE_HZ = 200.0

#: Most genes the GA searches directly; richer bases are solved coarse to fine.
GA_MAX_GENES = 20

#: Time intervals of the GA's grid (at least two per knot span of a B-spline, at most the
#: task's). On the sample lift and the heavy factorial cases of `scripts/polish_study.py` the
#: GA on 20 intervals and least squares on the task's 60 end in the same minima as the GA on
#: 60, at a third of the GA's cost.
GA_SAMPLES = 20

#: Gauss-Newton iterations of the least-squares polish of each finer level (its evaluation
#: budget is this times one residual row plus one Jacobian).
LEVEL_ITERATIONS = 300
#: Its ftol, xtol and gtol (scipy's): J converged to about this relative change, far
#: below the optimiser's goal of 0.1 % (a tighter 1e-8 costs a third more evaluations).
LEVEL_TOLERANCE = 1e-6

#: Geometric constraints whose penalty weights the continuation raises.
HARD_CONSTRAINTS: tuple[str, ...] = ("range", "balance", "penetration", "floor")
#: Most continuation rounds, and the factor each raises the weights by.
CONTINUATION_ROUNDS = 6
CONTINUATION_FACTOR = 10.0
#: A strength round must cut the strength excess (MUR above 1) by this share to go on.
STRENGTH_PROGRESS = 0.1


#: Seeds: what `numpy.random.default_rng` takes as one whole number, kept to 64 bits.
SEED_BOUNDS = (0, 2**64 - 1)

#: Memory one state of a batched cost call needs, bytes (measured: about 2 KB with the
#: temporaries of `Problem.cost`; doubled for safety).
BYTES_PER_STATE = 4096


def max_batch_states() -> int:
    """Most states one batched cost call may hold: a quarter of this machine's memory."""
    try:
        memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # not a POSIX system
        memory = 8 << 30
    return max(100_000, memory // 4 // BYTES_PER_STATE)


def check_budget(task: Task, config: ga.GAConfig, seed: int) -> None:
    """Refuse, before anything runs, a seed or a GA budget this machine cannot hold.

    The largest batched cost call has max(population, the polish's 2 d + 1 rows, the
    least-squares Jacobian's rows) trajectories of samples + 1 states each.

    Raises:
        InputError: naming the value and the bound.
    """
    whole("seed", seed, SEED_BOUNDS)
    genes = min(levels(task)) * len(task.joints)
    rows = max(config.population, 2 * genes + 1, jacobian_rows(len(task.joints)))
    states = rows * (task.samples + 1)
    limit = max_batch_states()
    if states > limit:
        raise fail("population x (samples + 1)", f"{rows} x {task.samples + 1} = {states}",
                   f"at most {limit} states in one batched cost call on this machine (a "
                   f"quarter of its memory at {BYTES_PER_STATE} bytes a state): lower "
                   "--population or --samples")


def report_problem(task: Task, *, body: Body | None = None,
                   nthread: int | None = None) -> Problem:
    """The task's problem on the fine report grid (≥ REPORT_RATE_HZ samples per second)."""
    samples = max(task.samples, math.ceil(REPORT_RATE_HZ * task.duration_s))
    return Problem(task, body=body, samples=samples, nthread=nthread)


def predicted(task: Task, run: OptimiserRun, *, nthread: int | None = None) -> Lift:
    """The predicted lift of a run: its genes evaluated on the task's report grid."""
    report = report_problem(task, nthread=nthread)
    return Lift(task=task, source=Source.PREDICTED, report=report.evaluate(run.genes), run=run)


def levels(task: Task) -> tuple[int, ...]:
    """Basis sizes solved in turn for a task, coarsest first, ending at its basis size.

    The size halves (rounding up) from the task's until the GA's level has at most
    GA_MAX_GENES genes; e.g. 30 -> (4, 8, 15, 30), and the paper's 2 -> (2,).
    """
    sizes = [task.basis_size]
    while sizes[-1] * len(task.joints) > GA_MAX_GENES:
        sizes.append(math.ceil(sizes[-1] / 2))
    return tuple(reversed(sizes))


def stages(task: Task, config: ga.GAConfig, sizes: Sequence[int] | None = None
           ) -> tuple[tuple[int, int], ...]:
    """(basis size, samples) of each level of a solve, the GA's first.

    The basis sizes are `sizes` (default `levels(task)`). The GA's level has GA_SAMPLES
    intervals, each finer level the task's samples but no more than the default 60 below
    the task's basis, and never fewer than two per knot span of a B-spline; a least-squares
    level on the task's grid follows a GA on the task's basis. A GA without polish
    (`GAConfig.polish = None`) on the task's basis runs on the task's grid: its raw result
    is the lift.
    """
    plan = tuple(levels(task) if sizes is None else sizes)
    if not plan or plan[-1] != task.basis_size or min(plan) < 1:
        raise fail("sizes", plan, f"basis sizes >= 1 ending at the task's basis_size "
                   f"{task.basis_size}")

    def samples(size: int, most: int) -> int:
        least = 2 * task.replace(basis_size=size).bspline_spans if (
            task.basis is BasisKind.BSPLINE) else 0
        return min(task.samples, max(most, least))

    raw = config.keeps_raw_result(len(plan))
    out = [(plan[0], task.samples if raw else samples(plan[0], GA_SAMPLES))]
    out += [(size, samples(size, Task().samples)) for size in plan[1:-1]]
    if out[-1] != (plan[-1], task.samples):
        out.append((plan[-1], task.samples))
    return tuple(out)


def _continuation(problem: Problem, report: Problem, genes: np.ndarray, *,
                  progress: ProgressCallback | None
                  ) -> tuple[np.ndarray, list[Problem], list[Level], Evaluation]:
    """Penalty continuation (module docstring) of a task's problem from its genes: the genes
    after it, each round's problem and level (none when the genes already keep every
    constraint) and the report grid's evaluation of the final genes; each round reports its
    evaluations as phase ``continuation i``. Violations are judged where the feasibility
    section judges them: on the report grid (`report`)."""
    task = problem.task
    tolerance = feasibility_tolerances()
    evaluation = report.evaluate(genes)
    violations = evaluation.violations
    hard_scale = strength_scale = 1.0
    problems: list[Problem] = []
    done: list[Level] = []
    # A zero weight turns a constraint off (e.g. the pure-moment problem of the basis study):
    # raising it would change nothing, so its violations do not start a round.
    judged = [name for name in HARD_CONSTRAINTS if getattr(task.penalties, name) > 0]
    strength_on = task.penalties.strength > 0
    for _ in range(CONTINUATION_ROUNDS):
        hard = any(violations[name] > tolerance[name] for name in judged)
        strength = strength_on and violations["strength"] > tolerance["strength"]
        if not (hard or strength):
            break
        clock = time.perf_counter()
        hard_scale *= CONTINUATION_FACTOR if hard else 1.0
        strength_scale *= CONTINUATION_FACTOR if strength else 1.0
        weights = {name: hard_scale * getattr(task.penalties, name) for name in HARD_CONSTRAINTS}
        weights["strength"] = strength_scale * task.penalties.strength
        stage = problem.reweighted(dataclasses.replace(task.penalties, **weights))
        budget = LEVEL_ITERATIONS * (1 + stage.jacobian_rows)
        phase = f"continuation {len(done) + 1}"
        note = f"raised weights: penalties x{hard_scale:g}, strength x{strength_scale:g}"
        genes, j, _ = ga.least_squares(
            stage, genes, stage.bounds, max_evaluations=budget, tolerance=LEVEL_TOLERANCE,
            progress=counter(progress, phase, unit="evaluation", note=note))
        evaluation = report.evaluate(genes)
        before, violations = violations, evaluation.violations
        if strength and violations["strength"] > (1 - STRENGTH_PROGRESS) * before["strength"]:
            strength_on = False  # a higher weight no longer buys strength: leave it there
        problems.append(stage)
        done.append(Level(basis_size=task.basis_size, samples=task.samples, J=j,
                          evaluations=stage.evaluations,
                          wall_s=time.perf_counter() - clock, penalty_scale=hard_scale,
                          strength_scale=strength_scale))
    return genes, problems, done, evaluation


@single_threaded_blas()
def solve(
    task: Task,
    *,
    seed: int = 0,
    ga_config: ga.GAConfig | None = None,
    progress: ProgressCallback | None = None,
    nthread: int | None = None,
    sizes: Sequence[int] | None = None,
) -> Lift:
    """Find the optimal lift of a task.

    Args:
        task: The task.
        seed: Seed of the one `numpy.random.Generator` behind every random draw.
        ga_config: GA settings of the first level (default `GAConfig.default()`).
        progress: Called with a `liftmj.progress.Step` after every GA generation (phase
            ``GA``), every evaluation of the GA's polish (``polish``), of each finer level
            (``level i/n``), of the finish (``finish``, `GAConfig.finish_iterations`) and of
            each continuation round (``continuation i``), and once
            with the final J (``solved``). Each phase's J is on its own level's basis,
            samples and weights; only ``solved`` gives the lift's J.
        nthread: Threads of the batched dynamics (default the CPUs this process may use;
            workers running cases in parallel split them). BLAS and OpenMP pools run
            single-threaded throughout (`liftmj._threads`).
        sizes: Basis sizes to solve in turn, ending at the task's (default `levels(task)`);
            `(task.basis_size,)` runs the GA on the task's basis directly.

    Returns:
        The predicted lift; the same seed and settings give the same lift, bit for bit.

    Raises:
        InputError: the start or end posture puts the load box into the floor or the body.
    """
    check_postures(task)
    config = ga_config or ga.GAConfig.default()
    check_budget(task, config, seed)
    plan = stages(task, config, sizes)
    rng = np.random.default_rng(seed)
    start = time.perf_counter()
    done: list[Level] = []
    genes: np.ndarray | None = None
    problems: list[Problem] = []
    for size, samples in plan:
        clock = time.perf_counter()
        problem = Problem(task.replace(basis_size=size, samples=samples), nthread=nthread)
        note = f"basis {size}: {problem.n_genes} genes, {samples} samples"
        if not problems:
            out = ga.minimize(
                problem, problem.bounds, config=config, rng=rng,
                progress=counter(progress, "GA", config.generations, unit="generation",
                                 note=note),
                polish_progress=counter(progress, "polish", unit="evaluation",
                                        note=f"{config.polish}, {note}"),
                initial=problem.planner.initial_genes()[None])
            genes, j, history, stop_reason = out.x, out.f, out.history, out.stop_reason
        else:
            assert genes is not None
            previous = problems[-1]
            if size != previous.task.basis_size:  # the same basis keeps its genes
                genes = problem.planner.fit(
                    previous.planner.sample(genes, time_s=problem.planner.time_s).angle)
            budget = LEVEL_ITERATIONS * (1 + problem.jacobian_rows)
            phase = f"level {len(problems) + 1}/{len(plan)}"
            genes, j, _ = ga.least_squares(
                problem, genes, problem.bounds, max_evaluations=budget,
                tolerance=LEVEL_TOLERANCE,
                progress=counter(progress, phase, unit="evaluation",
                                 note=f"least squares, {note}"))
        problems.append(problem)
        done.append(Level(basis_size=size, samples=samples, J=j,
                          evaluations=problem.evaluations, wall_s=time.perf_counter() - clock))
    assert genes is not None
    final = problems[-1]  # the task's own problem: the last level is the task's basis and grid
    # The finish is part of the last level; a raw GA's result is the lift as it is.
    if config.finish_iterations is not None and not config.keeps_raw_result(len(plan)):
        clock = time.perf_counter()
        genes, j, _ = ga.quasi_newton(
            final, genes, final.bounds, iterations=config.finish_iterations, f0=j,
            progress=counter(progress, "finish", unit="evaluation",
                             note=f"L-BFGS-B, basis {task.basis_size}"))
        done[-1] = dataclasses.replace(done[-1], J=j, evaluations=final.evaluations,
                                       wall_s=done[-1].wall_s + time.perf_counter() - clock)
    report = report_problem(task, body=final.body, nthread=nthread)
    evaluation = None  # the report grid's, when the continuation has it already
    if config.polish is not None:
        genes, more, rounds, evaluation = _continuation(final, report, genes,
                                                        progress=progress)
        problems += more
        done += rounds
    wall = time.perf_counter() - start
    best = final.evaluate(genes)
    report_step(progress, "solved", 1, 1, J=best.J,
                note=f"the lift's J, at the task's {task.samples} samples and weights")
    run = OptimiserRun(
        genes=genes, J=best.J, terms=best.terms, history=history, levels=tuple(done),
        evaluations=sum(p.evaluations for p in problems),
        dynamics_samples=sum(p.dynamics_samples for p in problems),
        wall_s=wall, seed=seed, config=config, stop_reason=stop_reason,
    )
    if evaluation is None:
        evaluation = report.evaluate(genes)
    return Lift(task=task, source=Source.PREDICTED, report=evaluation, run=run)
