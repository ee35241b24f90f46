"""Tests of ``liftmj.solve``: a small GA run of the sample task, its history and counts, and
the coarse-to-fine solve of a rich (bspline) basis.

Independent references: the level plan is worked out by hand from its rule (halve, rounding
up, until the GA's level has at most 20 genes); a cubic B-spline with 8 control points per
joint can represent motions the paper's 7th-order polynomial cannot, so its optimum must be
below the polynomial's best-known J* = 1.51243 (a 40-start search, see POLY7_BEST_J).
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from liftmj.optimise import ga
from liftmj.optimise.cost import Problem
from liftmj.optimise.solve import (
    GA_SAMPLES,
    REPORT_RATE_HZ,
    levels,
    report_problem,
    solve,
    stages,
)
from liftmj.progress import Step
from liftmj.records import Level, Lift
from liftmj.task import Penalties, Task

#: A small GA budget: the whole module runs in about a second.
TINY = ga.GAConfig.default().replace(population=12, generations=4, polish=None)
#: The optimiser's J and the reported J come from the same cost, through batches of
#: different size; batching is per-sample exact.
SAME_COST_RTOL = 1e-12
#: The coarse-to-fine runs: a short GA with its default polish (about a second each).
SHORT = ga.GAConfig.default(generations=20)
#: Best-known J of the paper's sample with the paper's 7th-order polynomial basis: the
#: 40-start L-BFGS-B + Powell search of `scripts/bench.py` (`search_best_known`; 29 of 40
#: starts reached it, J* = 1.5124283) with the sources' own strength surfaces (strength form
#: "anderson") on the body split at L5/S1 with the box load. It was 1.48740 before the split
#: and 1.59348 with the earlier Eq. 2 strength fit. Re-run with
#: `python -c "import sys; sys.path.insert(0, 'scripts'); import bench, liftmj;
#: print(bench.best_known(liftmj.Task.sample(), refresh=True, quick=False, log=print)['J'])"`.
POLY7_BEST_J = 1.51243
#: The bspline(8) optimum must beat that by at least this share (it does by ~7 %).
BSPLINE_GAIN = 0.03


@pytest.fixture(scope="module")
def result(sample_task: Task) -> Lift:
    return solve(sample_task, seed=0, ga_config=TINY)


@pytest.fixture(scope="module")
def again(sample_task: Task) -> Lift:
    return solve(sample_task, seed=0, ga_config=TINY)


def test_solve_beats_the_initial_population(result: Lift) -> None:
    best = [g.best for g in result.run.history]
    assert len(result.run.history) == TINY.generations + 1
    assert [g.index for g in result.run.history] == list(range(TINY.generations + 1))
    # Elitism: the best never gets worse ...
    assert all(b1 <= b0 for b0, b1 in itertools.pairwise(best))
    # ... and after a few generations it is strictly better than the initial population.
    final = result.J
    assert final < best[0]
    assert final == pytest.approx(best[-1], rel=SAME_COST_RTOL)
    assert result.run.stop_reason == "generations"


def test_history_statistics_are_ordered(result: Lift) -> None:
    for g in result.run.history:
        assert g.best <= g.mean <= g.worst
        assert g.invalid == 0


def test_result_is_the_cost_of_its_genes(sample_task: Task, result: Lift) -> None:
    ev = Problem(sample_task).evaluate(result.run.genes)
    reevaluated = ev.J
    assert reevaluated == pytest.approx(result.J, rel=SAME_COST_RTOL)
    assert ev.terms == pytest.approx(result.terms, rel=SAME_COST_RTOL)
    # Violations are reported on the fine report grid.
    fine = report_problem(sample_task).evaluate(result.run.genes)
    assert fine.violations == pytest.approx(result.violations, rel=SAME_COST_RTOL)
    lo, hi = Problem(sample_task).bounds.T
    assert np.all((lo <= result.run.genes) & (result.run.genes <= hi))


def test_same_seed_is_bit_for_bit_identical(result: Lift, again: Lift) -> None:
    np.testing.assert_array_equal(result.run.genes, again.run.genes)
    assert result.run.history == again.run.history  # dataclass equality of every float
    assert result.J == again.J
    assert result.run.evaluations == again.run.evaluations
    np.testing.assert_array_equal(result.report.moment, again.report.moment)


def test_another_seed_searches_differently(sample_task: Task, result: Lift) -> None:
    other = solve(sample_task, seed=1, ga_config=TINY)
    assert not np.array_equal(other.run.genes, result.run.genes)
    assert other.run.history != result.run.history


def test_evaluation_and_dynamics_counts_are_consistent(sample_task: Task, result: Lift) -> None:
    per_trajectory = sample_task.samples + 1
    assert result.run.evaluations == result.run.history[-1].evaluations
    assert result.run.history[0].evaluations == TINY.population
    # Elites are carried over, not re-evaluated: at most `population` new rows a generation.
    steps = np.diff([g.evaluations for g in result.run.history])
    assert np.all((steps > 0) & (steps <= TINY.population))
    # Every evaluation runs k + 1 inverse-dynamics states; the optimum's evaluation adds one
    # more trajectory (the report grid has its own problem and is not counted).
    assert result.run.dynamics_samples >= result.run.evaluations * per_trajectory
    assert result.run.dynamics_samples <= (result.run.evaluations + 1) * per_trajectory
    assert result.run.dynamics_samples % per_trajectory == 0


def test_report_is_on_the_fine_grid(sample_task: Task, result: Lift) -> None:
    t = result.report.time_s
    assert t[0] == 0.0 and t[-1] == pytest.approx(sample_task.duration_s, abs=1e-12)
    assert len(t) - 1 == max(sample_task.samples, int(np.ceil(REPORT_RATE_HZ * 1.5)))
    assert len(report_problem(sample_task).planner.time_s) == len(t)
    # The report is the same lift: at the cost grid's instants it equals the cost evaluation.
    coarse = Problem(sample_task).evaluate(result.run.genes)
    stride = (len(t) - 1) // sample_task.samples
    np.testing.assert_allclose(result.report.angle[::stride], coarse.angle, atol=1e-12)
    np.testing.assert_allclose(result.report.moment[::stride], coarse.moment, rtol=1e-9,
                               atol=1e-9)


def test_progress_is_called_every_generation(sample_task: Task) -> None:
    steps: list[Step] = []
    config = dataclasses.replace(TINY, generations=2)
    out = solve(sample_task, seed=0, ga_config=config, progress=steps.append)
    ga_steps = [s for s in steps if s.phase == "GA"]
    assert [s.done for s in ga_steps] == [0, 1, 2]
    assert all(s.total == 2 and s.unit == "generation" for s in ga_steps)
    assert [s.J for s in ga_steps] == [g.best for g in out.run.history]
    # No polish (TINY), so no polish phase; the last step is the lift's own J.
    assert [s.phase for s in steps] == ["GA"] * 3 + ["solved"]
    assert steps[-1].J == out.J and steps[-1].done == steps[-1].total == 1


# -- coarse to fine ----------------------------------------------------------------------------


def _bspline(size: int, **changes: object) -> Task:
    return Task.sample().replace(basis="bspline", basis_size=size,
                                 samples=max(60, 2 * (size + 6)), **changes)


@pytest.mark.parametrize(("task", "expected"), [
    (Task.sample(), (2,)),
    (Task.sample().replace(basis_size=4), (4,)),  # 20 genes: the GA's limit
    (Task.sample().replace(basis_size=5), (3, 5)),
    (Task.sample().replace(basis_size=12), (3, 6, 12)),
    (_bspline(8), (4, 8)),
    (_bspline(30), (4, 8, 15, 30)),
    (_bspline(100), (4, 7, 13, 25, 50, 100)),
    (_bspline(1, free_end_acceleration=True), (1,)),
])
def test_levels_halve_until_the_ga_has_at_most_20_genes(task: Task, expected: tuple) -> None:
    assert levels(task) == expected


@pytest.mark.parametrize("sizes", [(), (4,), (4, 6), (0, 8), (-1, 8)])
def test_bad_sizes_are_refused_before_any_work(sizes: tuple) -> None:
    with pytest.raises(ValueError, match=r"sizes = .*basis_size 8") as info:
        solve(_bspline(8), seed=0, ga_config=TINY, sizes=sizes)
    assert "\n" not in str(info.value)


@pytest.fixture(scope="module")
def fine_run() -> tuple[Lift, list[Step]]:
    """The coarse-to-fine bspline(8) solve and the progress steps it reported."""
    steps: list[Step] = []
    return solve(_bspline(8), seed=0, ga_config=SHORT, progress=steps.append), steps


@pytest.fixture(scope="module")
def fine(fine_run: tuple[Lift, list[Step]]) -> Lift:
    return fine_run[0]


def test_every_phase_of_a_coarse_to_fine_solve_reports_progress(
        fine_run: tuple[Lift, list[Step]]) -> None:
    lift, steps = fine_run
    run = lift.run
    phases = list(dict.fromkeys(s.phase for s in steps))  # in order of first appearance
    rounds = [f"continuation {i}" for i in range(1, len(run.levels) - 1)]
    assert phases == ["GA", "polish", "level 2/2", *rounds, "solved"]

    final = {s.phase: s for s in steps}  # each phase's last step

    # Each phase's last J is what that stage ended with, on its own level.
    assert run.history[-1].best == final["GA"].J
    assert final["GA"].done == len(run.history) - 1
    assert final["polish"].J == run.levels[0].J
    assert final["level 2/2"].J == run.levels[1].J
    for name, level in zip(rounds, run.levels[2:], strict=True):
        assert final[name].J == level.J
        assert (f"penalties x{level.penalty_scale:g}" in final[name].note
                and f"strength x{level.strength_scale:g}" in final[name].note), final[name].note
    # Evaluations count up within a phase; the final step is the lift's J.
    for phase in phases[1:-1]:
        done = [s.done for s in steps if s.phase == phase]
        assert done == sorted(done) and done[0] >= 1
    assert final["level 2/2"].done <= run.levels[1].evaluations
    assert steps[-1].phase == "solved" and steps[-1].J == lift.J


@pytest.fixture(scope="module")
def poly7() -> Lift:
    return solve(Task.sample(), seed=0, ga_config=SHORT)


def test_coarse_to_fine_bspline_beats_the_paper_polynomial(fine: Lift, poly7: Lift) -> None:
    assert fine.run.genes.shape == (5 * 8,)
    assert poly7.run.genes.shape == (5 * 2,)
    # The same task, cost and grid: only the motion family differs.
    assert fine.task == Task.sample().replace(basis="bspline", basis_size=8)
    j_fine, j_poly = fine.J, poly7.J
    assert j_poly >= POLY7_BEST_J * (1 - 1e-4)  # nothing beats the polynomial's optimum ...
    assert j_fine < (1 - BSPLINE_GAIN) * min(j_poly, POLY7_BEST_J)  # ... the spline does
    # And it is a proper optimum of the cost, not a penalty loophole: effort dominated.
    assert fine.terms["effort"] >= 0.9 * fine.J
    lo, hi = Problem(fine.task).bounds.T
    assert np.all((lo <= fine.run.genes) & (fine.run.genes <= hi))


def _base_levels(lift: Lift) -> list[Level]:
    """The coarse-to-fine levels (the task's own weights), without continuation rounds."""
    return [lv for lv in lift.run.levels if lv.penalty_scale == lv.strength_scale == 1.0]


def test_coarse_to_fine_levels_are_consistent(fine: Lift) -> None:
    base = _base_levels(fine)
    assert tuple(level.basis_size for level in base) == levels(fine.task) == (4, 8)
    assert all(isinstance(level, Level) for level in fine.run.levels)
    # Penalty-continuation rounds (if any) follow, at the task's basis size.
    rounds = fine.run.levels[len(base):]
    assert all(lv.basis_size == 8 and max(lv.penalty_scale, lv.strength_scale) > 1
               for lv in rounds)
    # Without continuation the last level is the result: its J is the result's J.
    j_result = fine.J
    if not rounds:
        j_last = base[-1].J
        assert j_last == pytest.approx(j_result, rel=SAME_COST_RTOL)
    assert j_result == pytest.approx(Problem(fine.task).cost(fine.run.genes), rel=SAME_COST_RTOL)
    # The GA ran on the coarsest level: its history is there, at 4 × 5 genes.
    assert fine.run.history[0].evaluations == SHORT.population
    assert fine.run.levels[0].evaluations >= fine.run.history[-1].evaluations
    assert all(level.evaluations > 0 and level.wall_s > 0 for level in fine.run.levels)
    assert sum(level.wall_s for level in fine.run.levels) <= fine.run.wall_s
    # The least-squares level improves on the coarse GA optimum (here by about 10 %).
    assert base[-1].J < base[0].J


def test_the_finish_continues_the_last_level() -> None:
    """The pure-moment problem (the effort only, joint ranges): the quasi-Newton finish
    starts from the last level's least-squares optimum and lowers it (here a little:
    trust-region least squares nearly converged at this small basis); it is counted in
    that level, reports as phase ``finish`` and is in the settings. A raw GA (no polish,
    the task's basis) is the lift as it is: no finish."""
    task = Task.sample().replace(
        objective="moment", penalties=Penalties(strength=0.0, balance=0.0, penetration=0.0,
                                                floor=0.0),
        basis="bspline", basis_size=8, free_end_acceleration=True)
    plain = solve(task, seed=0, ga_config=SHORT)
    steps: list[Step] = []
    done = solve(task, seed=0, ga_config=SHORT.replace(finish_iterations=30),
                 progress=steps.append)
    before, after = _base_levels(plain), _base_levels(done)
    assert [(lv.J, lv.evaluations) for lv in after[:-1]] == [
        (lv.J, lv.evaluations) for lv in before[:-1]]  # the same solve up to the finish
    assert after[-1].J < before[-1].J
    assert len(after) == len(done.run.levels)  # no continuation round: the finish is the lift
    j_lift = done.J
    assert j_lift == pytest.approx(after[-1].J, rel=SAME_COST_RTOL)
    assert after[-1].evaluations > before[-1].evaluations
    finish = [s for s in steps if s.phase == "finish"]
    assert finish and finish[-1].J == after[-1].J
    assert finish[-1].done == after[-1].evaluations - before[-1].evaluations
    assert sum(level.evaluations for level in done.run.levels) == done.run.evaluations
    cost = Problem(task).cost(done.run.genes)
    assert cost == pytest.approx(done.J, rel=SAME_COST_RTOL)
    assert done.run.config.finish_iterations == 30
    raw = TINY.replace(finish_iterations=30)
    steps.clear()
    lift = solve(task.replace(basis="poly", basis_size=2), seed=0, ga_config=raw,
                 progress=steps.append)
    assert len(lift.run.levels) == 1 and "finish" not in {s.phase for s in steps}


@pytest.mark.parametrize("which", ["fine", "poly7"])
def test_level_evaluations_sum_to_the_result_evaluations(
        which: str, request: pytest.FixtureRequest) -> None:
    result: Lift = request.getfixturevalue(which)
    assert sum(level.evaluations for level in result.run.levels) == result.run.evaluations


def test_the_ga_on_the_task_basis_is_polished_on_the_task_grid(poly7: Lift) -> None:
    """The GA searches a coarse grid; least squares on the same basis and the task's grid
    follows, from the GA's genes as they are."""
    ga_level, task_level = _base_levels(poly7)
    assert (ga_level.basis_size, ga_level.samples) == (2, GA_SAMPLES)
    assert (task_level.basis_size, task_level.samples) == (2, poly7.task.samples)
    assert task_level.J < ga_level.J * (1 + 1e-3)
    rounds = poly7.run.levels[2:]
    if not rounds:  # no penalty continuation: the task's level is the result
        j_level = task_level.J
        assert j_level == pytest.approx(poly7.J, rel=SAME_COST_RTOL)
    assert sum(lv.evaluations for lv in poly7.run.levels) == poly7.run.evaluations


@pytest.mark.parametrize(("task", "config", "expected"), [
    (Task.sample(), SHORT, ((2, 20), (2, 60))),
    (Task.sample(), TINY, ((2, 60),)),  # no polish: the raw GA on the task's grid
    (Task.sample().replace(samples=12), SHORT, ((2, 12),)),  # never more than the task's
    (Task.sample().replace(samples=90, basis_size=12), TINY, ((3, 20), (6, 60), (12, 90))),
    (_bspline(8), SHORT, ((4, 20), (8, 60))),
    # Two samples per knot span at least: 53 spans at 50 control points.
    (_bspline(100).replace(samples=300), SHORT,
     ((4, 20), (7, 60), (13, 60), (25, 60), (50, 106), (100, 300))),
])
def test_stages_worked_by_hand(task: Task, config: ga.GAConfig, expected: tuple) -> None:
    assert stages(task, config) == expected


def test_coarse_to_fine_is_deterministic(fine: Lift) -> None:
    again = solve(_bspline(8), seed=0, ga_config=SHORT)
    assert again.run.genes.tobytes() == fine.run.genes.tobytes()
    assert again.J == fine.J
    assert again.run.history == fine.run.history
    assert [(lv.basis_size, lv.J, lv.evaluations) for lv in again.run.levels] == [
        (lv.basis_size, lv.J, lv.evaluations) for lv in fine.run.levels]


def test_sizes_override_the_plan(sample_task: Task) -> None:
    """`sizes=(task.basis_size,)` solves the task's basis directly (here the paper's)."""
    out = solve(sample_task, seed=0, ga_config=TINY, sizes=(2,))
    ref = solve(sample_task, seed=0, ga_config=TINY)
    assert [lv.basis_size for lv in out.run.levels] == [2]
    assert out.run.genes.tobytes() == ref.run.genes.tobytes()
