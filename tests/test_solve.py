"""Tests of ``liftmj.solve``: a small GA run of the sample task, its history and counts."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from liftmj import ga
from liftmj.cost import Problem
from liftmj.solve import REPORT_RATE_HZ, Result, report_problem, solve
from liftmj.task import Task

#: A small GA budget: the whole module runs in about a second.
TINY = ga.GAConfig.default().replace(population=12, generations=4, polish=None)
#: The optimiser's J and the reported J come from the same cost, through batches of
#: different size; batching is per-sample exact.
SAME_COST_RTOL = 1e-12


@pytest.fixture(scope="module")
def result(sample_task: Task) -> Result:
    return solve(sample_task, seed=0, ga_config=TINY)


@pytest.fixture(scope="module")
def again(sample_task: Task) -> Result:
    return solve(sample_task, seed=0, ga_config=TINY)


def test_solve_beats_the_initial_population(result: Result) -> None:
    best = [g.best for g in result.history]
    assert len(result.history) == TINY.generations + 1
    assert [g.index for g in result.history] == list(range(TINY.generations + 1))
    # Elitism: the best never gets worse ...
    assert all(b1 <= b0 for b0, b1 in itertools.pairwise(best))
    # ... and after a few generations it is strictly better than the initial population.
    final = result.J
    assert final < best[0]
    assert final == pytest.approx(best[-1], rel=SAME_COST_RTOL)
    assert result.stop_reason == "generations"


def test_history_statistics_are_ordered(result: Result) -> None:
    for g in result.history:
        assert g.best <= g.mean <= g.worst
        assert g.invalid == 0


def test_result_is_the_cost_of_its_genes(sample_task: Task, result: Result) -> None:
    ev = Problem(sample_task).evaluate(result.genes)
    reevaluated = ev.J
    assert reevaluated == pytest.approx(result.J, rel=SAME_COST_RTOL)
    assert ev.terms == pytest.approx(result.terms, rel=SAME_COST_RTOL)
    # Violations are reported on the fine report grid.
    fine = report_problem(sample_task).evaluate(result.genes)
    assert fine.violations == pytest.approx(result.violations, rel=SAME_COST_RTOL)
    lo, hi = Problem(sample_task).bounds.T
    assert np.all((lo <= result.genes) & (result.genes <= hi))


def test_same_seed_is_bit_for_bit_identical(result: Result, again: Result) -> None:
    np.testing.assert_array_equal(result.genes, again.genes)
    assert result.history == again.history  # dataclass equality of every float
    assert result.J == again.J
    assert result.evaluations == again.evaluations
    np.testing.assert_array_equal(result.report.moment, again.report.moment)


def test_another_seed_searches_differently(sample_task: Task, result: Result) -> None:
    other = solve(sample_task, seed=1, ga_config=TINY)
    assert not np.array_equal(other.genes, result.genes)
    assert other.history != result.history


def test_evaluation_and_dynamics_counts_are_consistent(sample_task: Task, result: Result) -> None:
    per_trajectory = sample_task.samples + 1
    assert result.evaluations == result.history[-1].evaluations
    assert result.history[0].evaluations == TINY.population
    # Elites are carried over, not re-evaluated: at most `population` new rows a generation.
    steps = np.diff([g.evaluations for g in result.history])
    assert np.all((steps > 0) & (steps <= TINY.population))
    # Every evaluation runs k + 1 inverse-dynamics states; the optimum's evaluation adds one
    # more trajectory (the report grid has its own problem and is not counted).
    assert result.dynamics_samples >= result.evaluations * per_trajectory
    assert result.dynamics_samples <= (result.evaluations + 1) * per_trajectory
    assert result.dynamics_samples % per_trajectory == 0


def test_report_is_on_the_fine_grid(sample_task: Task, result: Result) -> None:
    t = result.report.time_s
    assert t[0] == 0.0 and t[-1] == pytest.approx(sample_task.duration_s, abs=1e-12)
    assert len(t) - 1 == max(sample_task.samples, int(np.ceil(REPORT_RATE_HZ * 1.5)))
    assert len(report_problem(sample_task).planner.time_s) == len(t)
    # The report is the same lift: at the cost grid's instants it equals the cost evaluation.
    coarse = Problem(sample_task).evaluate(result.genes)
    stride = (len(t) - 1) // sample_task.samples
    np.testing.assert_allclose(result.report.angle[::stride], coarse.angle, atol=1e-12)
    np.testing.assert_allclose(result.report.moment[::stride], coarse.moment, rtol=1e-9,
                               atol=1e-9)


def test_progress_is_called_every_generation(sample_task: Task) -> None:
    calls: list[tuple[int, float]] = []
    config = dataclasses.replace(TINY, generations=2)
    out = solve(sample_task, seed=0, ga_config=config, progress=lambda g, j: calls.append((g, j)))
    assert [g for g, _ in calls][-1] == 2
    assert calls[-1][1] == pytest.approx(out.history[-1].best)
