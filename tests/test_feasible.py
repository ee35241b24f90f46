"""Solved lifts keep the body valid: the centre of pressure on the foot, the box above the
floor and out of the body (the default sample and a heavy, fast lift), and the summary and
results say so plainly when a lift breaks a constraint.

Independent references: the centre of pressure from the ground reaction (x = −M_y / F_z),
the box's bottom from the grip height and the box's height, and the heel and toe sites.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from liftmj.analysis.assess import feasibility
from liftmj.body.posture import fit_sample_postures
from liftmj.optimise.cost import Problem
from liftmj.optimise.ga import GAConfig
from liftmj.optimise.solve import CONTINUATION_FACTOR, HARD_CONSTRAINTS, solve, stages
from liftmj.records import Lift
from liftmj.task import Task, feasibility_tolerances

#: The issue's acceptance limits, m.
FLOOR_M = 0.005
PENETRATION_M = 0.005


def _heavy_fast() -> Task:
    """20 kg in 1.0 s from the sample's postures, as `liftmj lift --load 20 --duration 1`
    runs it: with 20 kg at arm's length the sample's start is off balance (the centre of
    pressure at rest is the centre of mass, past the toes), so the sample's start posture is
    moved to the nearest balanced one (`fit_sample_postures`)."""
    base = Task.sample()
    task = base.replace(load=dataclasses.replace(base.load, mass_kg=20.0), duration_s=1.0)
    fitted, notes = fit_sample_postures(task)
    assert notes  # the start posture did move
    return fitted


@pytest.fixture(scope="module", params=["sample", "heavy fast"])
def lift(request: pytest.FixtureRequest) -> Lift:
    task = Task.sample() if request.param == "sample" else _heavy_fast()
    return solve(task, seed=0)


def test_centre_of_pressure_stays_on_the_foot(lift: Lift) -> None:
    ev = lift.report
    k = ev.kinetics
    problem = Problem(lift.task)
    heel, toe = problem.body.heel_x_m, problem.body.toe_x_m
    fz = k.ground_force[:, 1]
    assert np.all(fz > 0)  # the foot always presses on the floor
    cop = -k.ground_moment / fz
    np.testing.assert_allclose(cop, k.cop_x, rtol=1e-12, atol=1e-12)
    tol = feasibility_tolerances()["balance"]
    assert cop.min() >= heel - tol and cop.max() <= toe + tol, (cop.min(), cop.max())


def test_box_stays_above_the_floor_and_out_of_the_body(lift: Lift) -> None:
    ev = lift.report
    bottom = ev.kinetics.load[:, 1] - 0.5 * lift.task.load.height_m
    assert bottom.min() >= -FLOOR_M
    body = Problem(lift.task).body
    penetration, _ = body.load_depths(ev.kinetics.points)
    assert penetration.max() <= PENETRATION_M, dict(
        zip([b.name for b in body.barriers], penetration.max(axis=0), strict=True))


def test_feasibility_section_reports_each_constraint(lift: Lift) -> None:
    f = feasibility(lift.report)
    assert set(f.constraints) == {"range", "strength", "balance", "penetration", "floor"}
    for name in HARD_CONSTRAINTS:
        assert f.constraints[name].ok, (name, f.constraints[name])
    assert f.feasible == all(c.ok for c in f.constraints.values())
    assert f.failed == tuple(n for n, c in f.constraints.items() if not c.ok)


def test_continuation_raises_the_broken_constraints_weights() -> None:
    """A lift whose first optimum lets the box into the body is polished again under raised
    weights (levels with penalty_scale > 1) until the box stays out; its J is still under
    the task's own weights."""
    base = Task.sample()
    task = base.replace(load=dataclasses.replace(base.load, mass_kg=10.0))
    lift = solve(task, seed=0)
    scales = [level.penalty_scale for level in lift.run.levels]
    n = len(stages(task, GAConfig.default()))  # the GA's level and the task's grid
    assert scales[:n] == [1.0] * n and len(scales) > n and scales[n] == CONTINUATION_FACTOR
    # Each round raises a group's weights tenfold or leaves them.
    for levels in ([lv.penalty_scale for lv in lift.run.levels],
                   [lv.strength_scale for lv in lift.run.levels]):
        assert all(b / a in (1.0, CONTINUATION_FACTOR) for a, b in itertools.pairwise(levels))
    problem = Problem(task)
    assert pytest.approx(problem.evaluate(lift.run.genes).J, rel=1e-12) == lift.run.J
    violations = problem.evaluate(lift.run.genes).violations
    tolerance = feasibility_tolerances()
    assert all(violations[n] <= tolerance[n] for n in HARD_CONSTRAINTS), violations


def test_a_constraint_switched_off_starts_no_continuation_round() -> None:
    """The same lift with the penetration weight at zero: the box may enter the body (it did
    above), and no round raises a weight that would stay zero."""
    base = Task.sample()
    task = base.replace(load=dataclasses.replace(base.load, mass_kg=10.0),
                        penalties=dataclasses.replace(base.penalties, penetration=0.0,
                                                      strength=0.0))
    lift = solve(task, seed=0)
    violations = Problem(task).evaluate(lift.run.genes).violations
    tolerance = feasibility_tolerances()
    judged = [n for n in HARD_CONSTRAINTS if getattr(task.penalties, n) > 0]
    assert all(violations[n] <= tolerance[n] for n in judged), violations
    assert len(lift.run.levels) == len(stages(task, GAConfig.default())), [
        lv.penalty_scale for lv in lift.run.levels]
