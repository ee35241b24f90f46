"""Tests of ``liftmj.cost``: J = effort + cubic penalties, each term checked independently.

Independent references: trapezoid integrals by ``numpy.trapezoid`` of quantities taken from
`Problem.evaluate` (angles, moments, strength, ground reaction, centre of mass, joint
points); the box's depth in the body comes from `Body.load_depths`, whose geometry
``tests/test_barriers.py`` checks against brute force. The
least-squares form (`residuals`, `jacobian`) is checked against the cost itself (Σ r² = J),
against the trapezoid weights and per-term integrals, and the Jacobian against central
differences of the residuals in each gene.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from liftmj.body.barriers import box_depths
from liftmj.optimise.cost import CONSTRAINTS, Problem
from liftmj.optimise.solve import solve
from liftmj.task import JOINTS, Penalties, Task

#: Agreement of the batched and the single-vector cost (batching is per-sample exact).
BATCH_RTOL = 1e-12
#: Agreement of a term with its independent re-computation (same rule, other code).
TERM_RTOL = 1e-9
#: Integration convergence required by the issue: J(k) within 0.5 % of J(10 k).
CONVERGENCE_RTOL = 0.005
#: A gene vector is "effort dominated" if effort is at least this share of J.
EFFORT_SHARE = 0.9
#: Load of the lift whose unconstrained optimum runs through the legs, kg (the constrained
#: one needs no penalty continuation).
HEAVY_KG = 8.0
#: Penetration (m) that counts as "the load runs through the legs" (a fifth of the shank
#: radius, ~5 cm, and far above the constrained optimum's contact depth).
THROUGH_LEGS_M = 0.01
#: Largest penetration (m) accepted at the constrained optimum: the cubic penalty lets the box
#: touch the thigh by millimetres, never by centimetres.
CONSTRAINED_CONTACT_M = 0.005

#: Σ r² of the least-squares residuals against the cost (same numbers, summed differently).
RESIDUAL_RTOL = 1e-12
#: A residual block against its re-computation from `evaluate` (other model variant, same
#: moments to rounding).
RESIDUAL_BLOCK_RTOL = 1e-9
#: Central-difference step in each gene (rad) for checking `jacobian`, and the agreement
#: required relative to the largest entry of the block compared. The residuals are smooth
#: (v^1.5 is C1, |M|/S is smooth away from M = 0); the FD error observed is ~1e-8.
JACOBIAN_FD_STEP = 1e-5
JACOBIAN_RTOL = 1e-6
#: Residual columns per instant: effort (5 joints), range (5), strength (5), balance (1),
#: penetration (shank, thigh, pelvis, thorax: 4), floor (1).
COLUMNS = {"effort": 5, "range": 5, "strength": 5, "balance": 1, "penetration": 4, "floor": 1}


def _depth(problem: Problem, points: np.ndarray) -> np.ndarray:
    """(k+1, 4) depth of the load box inside shank, thigh, pelvis, thorax (m; > 0 inside)."""
    return problem.body.load_depths(points)[0]


def _cubic_integral(viol: np.ndarray, t: np.ndarray) -> float:
    """∫ Σ max(0, v)³ dt over the last axis's columns."""
    return float(np.trapezoid(np.sum(np.maximum(viol, 0.0) ** 3, axis=-1), t))


@pytest.fixture(scope="module")
def problem(sample_task: Task) -> Problem:
    return Problem(sample_task)


@pytest.fixture(scope="module")
def initial(problem: Problem) -> np.ndarray:
    return problem.planner.initial_genes()


@pytest.fixture(scope="module")
def optimum(sample_task: Task) -> np.ndarray:
    """The sample's optimum (a full, deterministic `solve`)."""
    return solve(sample_task, seed=0).run.genes


@pytest.fixture(scope="module")
def heavy() -> tuple[Problem, np.ndarray, Problem, np.ndarray]:
    """A heavier load: its optimum, and its optimum without the load-penetration penalty.

    (With the sample's 5 kg the unconstrained optimum happens to keep the box clear.)
    """
    task = Task.sample().replace(load=dataclasses.replace(Task.sample().load, mass_kg=HEAVY_KG))
    free = task.replace(penalties=dataclasses.replace(task.penalties, penetration=0.0))
    return (Problem(task), solve(task, seed=0).run.genes,
            Problem(free), solve(free, seed=0).run.genes)


# -- cost() contract ---------------------------------------------------------------------------


def test_batched_cost_equals_single_costs(problem: Problem, initial: np.ndarray) -> None:
    rng = np.random.default_rng(1)
    genes = initial + 0.2 * rng.standard_normal((7, problem.n_genes))
    batched = problem.cost(genes)
    assert isinstance(batched, np.ndarray) and batched.shape == (7,)
    single = np.array([problem.cost(g) for g in genes])
    assert all(isinstance(problem.cost(g), float) for g in genes[:2])
    np.testing.assert_allclose(batched, single, rtol=BATCH_RTOL)
    assert len(np.unique(single)) == 7  # the genes matter


def test_cost_counts_evaluations(sample_task: Task, initial: np.ndarray) -> None:
    p = Problem(sample_task)
    p.cost(initial)
    p.cost(np.stack([initial] * 5))
    assert p.evaluations == 6


def test_evaluate_j_equals_cost_and_sum_of_terms(problem: Problem, initial: np.ndarray,
                                                  optimum: np.ndarray) -> None:
    for genes in (initial, optimum):
        ev = problem.evaluate(genes)
        total = ev.J
        assert set(ev.terms) == {"effort", *CONSTRAINTS}
        assert total == pytest.approx(problem.cost(genes), rel=BATCH_RTOL)
        assert total == pytest.approx(sum(ev.terms.values()), rel=BATCH_RTOL)
        assert all(v >= 0.0 for v in ev.terms.values())


def test_mur_effort_is_integral_of_squared_mur(problem: Problem, optimum: np.ndarray) -> None:
    ev = problem.evaluate(optimum)
    mur = np.abs(ev.moment) / ev.strength
    np.testing.assert_allclose(ev.mur, mur, rtol=1e-12)
    expected = np.trapezoid(np.sum(mur**2, axis=1), ev.time_s)
    assert ev.terms["effort"] == pytest.approx(expected, rel=TERM_RTOL)


def test_moment_objective_is_integral_of_squared_moment(sample_task: Task,
                                                         optimum: np.ndarray) -> None:
    p = Problem(sample_task.replace(objective="moment"))
    ev = p.evaluate(optimum)
    expected = np.trapezoid(np.sum(ev.moment**2, axis=1), ev.time_s)
    assert ev.terms["effort"] == pytest.approx(expected, rel=TERM_RTOL)
    # N²m²s, not the dimensionless MUR²·s of the default objective.
    assert ev.terms["effort"] > 1e3


def test_strength_is_that_of_the_moment_direction(problem: Problem, initial: np.ndarray) -> None:
    ev = problem.evaluate(initial)
    positive = ev.moment > 0
    np.testing.assert_array_equal(ev.strength[positive], ev.strength_positive[positive])
    np.testing.assert_array_equal(ev.strength[ev.moment < 0], ev.strength_negative[ev.moment < 0])
    assert np.all(ev.strength > 0)


# -- integration convergence -------------------------------------------------------------------


def test_optimum_is_effort_dominated(problem: Problem, optimum: np.ndarray) -> None:
    ev = problem.evaluate(optimum)
    assert ev.terms["effort"] >= EFFORT_SHARE * ev.J
    assert ev.J < 0.01 * problem.evaluate(problem.planner.initial_genes()).J


@pytest.mark.parametrize("which", ["optimum", "initial"])
def test_integration_is_converged(sample_task: Task, problem: Problem, which: str,
                                  request: pytest.FixtureRequest) -> None:
    genes = request.getfixturevalue(which)
    fine = Problem(sample_task, samples=10 * sample_task.samples)
    coarse_J, fine_J = problem.evaluate(genes).J, fine.evaluate(genes).J
    assert coarse_J == pytest.approx(fine_J, rel=CONVERGENCE_RTOL)


# -- penalties: each the cubic of its violation -------------------------------------------------


def test_range_penalty_is_cubic_of_range_violation(sample_task: Task, problem: Problem,
                                                    initial: np.ndarray) -> None:
    genes = initial.copy()
    knee = JOINTS.index("knee") * sample_task.basis_size
    genes[knee:knee + 2] = np.radians(200.0)  # knee range is [0, 180] degrees
    ev = problem.evaluate(genes)
    lo, hi = np.radians(np.array([sample_task.ranges_deg[j] for j in JOINTS])).T
    viol = np.maximum(np.maximum(lo - ev.angle, ev.angle - hi), 0.0)
    assert viol[:, JOINTS.index("knee")].max() > np.radians(5.0)
    expected = sample_task.penalties.range * _cubic_integral(viol, ev.time_s)
    assert ev.terms["range"] == pytest.approx(expected, rel=TERM_RTOL)
    assert ev.violations["range"] == pytest.approx(viol.max(), rel=TERM_RTOL)
    # Cubic: doubling the weight doubles the term; the within-range lift pays (almost) nothing.
    double = Problem(sample_task.replace(penalties=Penalties(range=2 * Penalties().range)))
    assert double.evaluate(genes).terms["range"] == pytest.approx(2 * ev.terms["range"])
    assert problem.evaluate(initial).terms["range"] < 1e-20


def test_strength_penalty_is_cubic_of_mur_excess(sample_task: Task, problem: Problem,
                                                  initial: np.ndarray) -> None:
    ev = problem.evaluate(initial)
    excess = np.maximum(np.abs(ev.moment) / ev.strength - 1.0, 0.0)
    assert excess.max() > 0.1  # the straight-line lift is far too strong for this man
    expected = sample_task.penalties.strength * _cubic_integral(excess, ev.time_s)
    assert ev.terms["strength"] == pytest.approx(expected, rel=TERM_RTOL)
    assert ev.violations["strength"] == pytest.approx(excess.max(), rel=TERM_RTOL)


def test_balance_penalty_is_cubic_of_cop_outside_the_foot(sample_task: Task, problem: Problem,
                                                         fixed_model, initial: np.ndarray) -> None:
    # The base of support is the model's heel and toe sites.
    assert problem.body.heel_x_m == pytest.approx(fixed_model.site("heel").pos[0], abs=1e-12)
    assert problem.body.toe_x_m == pytest.approx(fixed_model.site("toe").pos[0], abs=1e-12)
    assert problem.body.heel_x_m < 0.0 < problem.body.toe_x_m
    assert sample_task.balance == "cop"
    ev = problem.evaluate(initial)
    k = ev.kinetics
    fz = k.ground_force[:, 1]
    assert np.all(fz > 0)  # the straight-line lift never pulls on the floor
    # Metres of centre of pressure outside the foot, scaled by the share of the weight on it.
    cop = k.cop_x
    outside = np.maximum(np.maximum(problem.body.heel_x_m - cop, cop - problem.body.toe_x_m), 0)
    viol = (outside * fz / problem.body.weight_N)[:, None]
    assert viol.max() > 0.01  # the straight-line lift's CoP is > 1 cm outside the feet
    expected = sample_task.penalties.balance * _cubic_integral(viol, ev.time_s)
    assert ev.terms["balance"] == pytest.approx(expected, rel=TERM_RTOL)
    assert ev.violations["balance"] == pytest.approx(viol.max(), rel=TERM_RTOL)


def test_com_balance_penalty_uses_com_against_heel_and_toe(sample_task: Task,
                                                          initial: np.ndarray) -> None:
    problem = Problem(sample_task.replace(balance="com"))
    ev = problem.evaluate(initial)
    x = ev.kinetics.com[:, 0]
    viol = np.maximum(np.maximum(problem.body.heel_x_m - x, x - problem.body.toe_x_m), 0.0)[:, None]
    assert viol.max() > 0.01  # the straight-line lift leans > 1 cm outside the feet
    expected = sample_task.penalties.balance * _cubic_integral(viol, ev.time_s)
    assert ev.terms["balance"] == pytest.approx(expected, rel=TERM_RTOL)


def test_floor_penalty_is_cubic_of_box_below_floor(sample_task: Task, problem: Problem,
                                                  initial: np.ndarray) -> None:
    genes = initial.copy()
    ev = problem.evaluate(genes)
    bottom = ev.kinetics.points[:, -1, 1] - 0.5 * sample_task.load.height_m
    viol = np.maximum(-bottom, 0.0)[:, None]
    expected = sample_task.penalties.floor * _cubic_integral(viol, ev.time_s)
    assert ev.terms["floor"] == pytest.approx(expected, rel=TERM_RTOL, abs=1e-300)
    assert ev.violations["floor"] == pytest.approx(max(viol.max(), 0.0), abs=1e-12)
    # Lowering the grip (shoulder flexed less, arms hanging lower) drives the box into the floor.
    s = JOINTS.index("shoulder") * sample_task.basis_size
    low = genes.copy()
    low[s:s + 2] = np.radians(0.0)
    low_ev = problem.evaluate(low)
    low_bottom = low_ev.kinetics.points[:, -1, 1] - 0.5 * sample_task.load.height_m
    assert low_bottom.min() < bottom.min()


def test_penetration_penalty_zero_iff_box_outside_the_body(
        sample_task: Task, problem: Problem, initial: np.ndarray, optimum: np.ndarray,
        heavy: tuple[Problem, np.ndarray, Problem, np.ndarray]) -> None:
    arms_forward = initial.copy()
    s = JOINTS.index("shoulder") * sample_task.basis_size
    arms_forward[s:s + 2] = np.radians(90.0)  # hands held well in front of the knees
    cases = {"initial": initial, "optimum": optimum, "heavy free": heavy[3],
             "arms forward": arms_forward}
    inside = {}
    for name, genes in cases.items():
        ev = problem.evaluate(genes)
        depth = _depth(problem, ev.kinetics.points)
        expected = sample_task.penalties.penetration * _cubic_integral(depth, ev.time_s)
        assert ev.terms["penetration"] == pytest.approx(expected, rel=TERM_RTOL, abs=1e-300)
        assert (ev.terms["penetration"] > 0) == bool(np.any(depth > 0)), name
        inside[name] = bool(np.any(depth > 0))
    assert inside["heavy free"] and not inside["arms forward"]  # both cases occur


def test_without_penetration_penalty_the_load_path_runs_through_the_legs(
        heavy: tuple[Problem, np.ndarray, Problem, np.ndarray]) -> None:
    problem, optimum, free_problem, free = heavy
    with_depth = _depth(problem, problem.evaluate(optimum).kinetics.points)
    free_ev = free_problem.evaluate(free)
    free_depth = _depth(free_problem, free_ev.kinetics.points)
    # Without the constraint the box passes centimetres deep through shank or thigh ...
    legs = free_depth[:, :2]
    assert legs.max() > THROUGH_LEGS_M
    assert free_ev.violations["penetration"] == pytest.approx(free_depth.max(), rel=1e-9)
    # ... and that is cheaper, so the constraint binds at the constrained optimum,
    constrained, free_cost = problem.evaluate(optimum).J, free_ev.J
    assert free_cost < constrained
    # and under the default cost that path's penalty outweighs what it saves in effort.
    assert problem.evaluate(free).terms["penetration"] > constrained - free_cost
    # where the box only touches the body.
    assert with_depth.max() < CONSTRAINED_CONTACT_M


def test_a_load_behind_the_shank_is_deep_inside_not_free() -> None:
    # An upright shank from (0, 0) to (0, 0.4), radius 0.05: a point 0.2 m in front is
    # outside; 0.2 m behind, alongside, it has tunnelled through and counts 0.25 m deep
    # (with a plain capsule it would read as free again); far past the top it is a capsule.
    a, b = np.array([0.0, 0.0]), np.array([0.0, 0.4])
    r = 0.05
    pts = np.array([[0.2, 0.2], [-0.2, 0.2], [-0.2, 1.0]])

    def point_depth(front_only: bool) -> np.ndarray:  # a box of zero size at the points
        ends = np.moveaxis(np.repeat([np.stack([a, b])], len(pts), axis=0), 0, -1)
        return box_depths(pts.T, np.zeros(2), ends[:1], ends[1:], np.array([r]),
                          np.array([front_only]))[0]

    depth = point_depth(True)
    np.testing.assert_allclose(depth, [r - 0.2, r + 0.2, r - np.hypot(0.2, 0.6)], atol=1e-15)
    two_sided = point_depth(False)
    np.testing.assert_allclose(two_sided[:2], [r - 0.2, r - 0.2], atol=1e-15)


# -- least-squares form: residuals and Jacobian -------------------------------------------------


def _trapezoid_weights(t: np.ndarray) -> np.ndarray:
    """w with Σ w f = numpy.trapezoid(f, t)."""
    w = np.zeros_like(t)
    dt = np.diff(t)
    w[:-1] += dt / 2
    w[1:] += dt / 2
    np.testing.assert_allclose(w @ np.sin(t), np.trapezoid(np.sin(t), t), rtol=1e-14)
    return w


def _violating(task: Task, problem: Problem) -> np.ndarray:
    """Genes that break every constraint: the straight-line lift (too strong, off balance,
    load through the legs) with the knee bent past straight (out of range)."""
    genes = problem.planner.initial_genes().copy()
    knee = JOINTS.index("knee") * task.basis_size
    genes[knee:knee + task.basis_size] = np.radians(200.0)
    return genes


@pytest.fixture(scope="module")
def moment_problem(sample_task: Task) -> Problem:
    return Problem(sample_task.replace(objective="moment"))


@pytest.fixture(scope="module")
def bspline_problem(sample_task: Task) -> Problem:
    return Problem(sample_task.replace(basis="bspline", basis_size=6))


@pytest.fixture(scope="module")
def free_bspline_problem(sample_task: Task) -> Problem:
    return Problem(sample_task.replace(basis="bspline", basis_size=4, objective="moment",
                                       free_end_acceleration=True))


@pytest.mark.parametrize("which", ["problem", "moment_problem", "bspline_problem"])
def test_sum_of_squared_residuals_is_the_cost(which: str, request: pytest.FixtureRequest
                                              ) -> None:
    p: Problem = request.getfixturevalue(which)
    rng = np.random.default_rng(11)
    lo, hi = p.bounds.T
    genes = np.vstack([_violating(p.task, p), rng.uniform(lo, hi, (4, p.n_genes))])
    terms = p.evaluate(genes[0]).terms
    assert all(terms[name] > 0.0 for name in ("effort", *CONSTRAINTS)), terms  # all active
    batch = p.residuals(genes)
    costs = p.cost(genes)
    np.testing.assert_allclose(np.sum(batch**2, axis=1), costs, rtol=RESIDUAL_RTOL)
    for g, c in zip(genes, costs, strict=True):
        r = p.residuals(g)
        assert r @ r == pytest.approx(c, rel=RESIDUAL_RTOL)
    # The penalties weigh far above RESIDUAL_RTOL in J: the check covers them too.
    assert sum(terms[name] for name in CONSTRAINTS) > 0.1 * sum(terms.values())


@pytest.mark.parametrize("which", ["problem", "moment_problem"])
def test_residuals_are_weighted_effort_and_penalty_roots_per_instant(
        which: str, request: pytest.FixtureRequest) -> None:
    p: Problem = request.getfixturevalue(which)
    genes = _violating(p.task, p)
    ev = p.evaluate(genes)
    k1 = len(ev.time_s)
    r = p.residuals(genes)
    assert r.shape == (k1 * sum(COLUMNS.values()),)
    r = r.reshape(k1, -1)  # instant-major
    w = _trapezoid_weights(ev.time_s)
    # Signed M/S (same squares as the MUR, no kink where a moment changes sign).
    effort = ev.moment / ev.strength if p.task.objective == "mur" else ev.moment
    start = COLUMNS["effort"]
    np.testing.assert_allclose(r[:, :start], np.sqrt(w)[:, None] * effort,
                               rtol=RESIDUAL_BLOCK_RTOL, atol=1e-300)
    assert np.sum(r[:, :start] ** 2) == pytest.approx(ev.terms["effort"],
                                                      rel=RESIDUAL_BLOCK_RTOL)
    weights = dataclasses.asdict(p.task.penalties)
    for name in CONSTRAINTS:
        block = r[:, start:start + COLUMNS[name]]
        start += COLUMNS[name]
        assert np.all(block >= 0.0)
        assert np.sum(block**2) == pytest.approx(ev.terms[name], rel=RESIDUAL_BLOCK_RTOL)
        # Each is √(w_c w_t) v^1.5: its largest violation is the reported one.
        viol = (block / np.sqrt(weights[name] * w)[:, None]) ** (2 / 3)
        assert np.max(viol) == pytest.approx(ev.violations[name], rel=1e-6)
    assert start == r.shape[1]


def test_a_penalty_of_zero_weight_has_no_residual_columns(sample_task: Task) -> None:
    task = sample_task.replace(
        penalties=dataclasses.replace(sample_task.penalties, balance=0.0, range=0.0))
    p = Problem(task)
    genes = _violating(task, p)
    r = p.residuals(genes)
    per_instant = sum(COLUMNS.values()) - COLUMNS["balance"] - COLUMNS["range"]
    assert r.shape == ((task.samples + 1) * per_instant,)
    assert r @ r == pytest.approx(p.cost(genes), rel=RESIDUAL_RTOL)


def test_constraints_switched_off_are_skipped_in_the_cost_not_in_the_report(
        sample_task: Task) -> None:
    """With balance, penetration and floor at zero weight the optimiser's cost skips them
    (the fixed-foot model, no box depths) and still equals the full evaluation's J, which
    reports their violations; the same genes under the sample's weights see them."""
    off = dataclasses.replace(sample_task.penalties, balance=0.0, penetration=0.0, floor=0.0)
    p, full = Problem(sample_task.replace(penalties=off)), Problem(sample_task)
    assert p.dynamics.model.nv == len(sample_task.joints) < full.dynamics.model.nv
    genes = _violating(sample_task, full)
    evaluation = p.evaluate(genes)
    assert p.cost(genes) == pytest.approx(evaluation.J, rel=1e-12)
    assert evaluation.violations == full.evaluate(genes).violations
    assert max(evaluation.violations[n] for n in ("balance", "penetration", "floor")) > 0
    with pytest.raises(ValueError, match="stay on and off"):
        p.reweighted(sample_task.penalties)


def test_residuals_batch_and_single_shapes_and_counts(bspline_problem: Problem) -> None:
    p = bspline_problem
    rng = np.random.default_rng(12)
    lo, hi = p.bounds.T
    genes = rng.uniform(lo, hi, (3, p.n_genes))
    before = p.evaluations
    batch = p.residuals(genes)
    assert p.evaluations == before + 3
    m = (p.task.samples + 1) * sum(COLUMNS.values())
    assert batch.shape == (3, m)
    one = p.residuals(genes[1])
    assert one.shape == (m,)
    assert p.evaluations == before + 4
    np.testing.assert_allclose(batch[1], one, rtol=RESIDUAL_RTOL, atol=1e-300)


@pytest.mark.parametrize("which", ["problem", "moment_problem", "bspline_problem",
                                   "free_bspline_problem"])
def test_jacobian_equals_central_differences_of_residuals(
        which: str, request: pytest.FixtureRequest) -> None:
    p: Problem = request.getfixturevalue(which)
    rng = np.random.default_rng(13)
    lo, hi = p.bounds.T
    n = p.n_genes
    h = JACOBIAN_FD_STEP
    k1 = p.task.samples + 1
    for genes in (_violating(p.task, p), rng.uniform(lo, hi, n)):
        jac = p.jacobian(genes)
        m = p.residuals(genes).shape[0]
        assert jac.shape == (m, n)
        probes = np.concatenate([genes + h * np.eye(n), genes - h * np.eye(n)])
        r = p.residuals(probes)
        fd = (r[:n] - r[n:]).T / (2 * h)  # (m, n)
        scale = np.max(np.abs(jac))
        assert scale > 0.0
        np.testing.assert_allclose(jac, fd, rtol=0, atol=JACOBIAN_RTOL * scale)
        # The effort block on its own scale (the penalties dominate the largest entries).
        effort_j = jac.reshape(k1, -1, n)[:, :COLUMNS["effort"]]
        effort_fd = fd.reshape(k1, -1, n)[:, :COLUMNS["effort"]]
        np.testing.assert_allclose(effort_j, effort_fd, rtol=0,
                                   atol=JACOBIAN_RTOL * np.max(np.abs(effort_j)))
        # Every gene moves the residuals; the end instants, whose state is fixed, do not
        # (unless the end accelerations are free).
        assert np.all(np.max(np.abs(jac), axis=0) > 0.0)
        ends = np.abs(jac.reshape(k1, -1, n)[[0, -1]])
        if p.task.free_end_acceleration:
            assert np.max(ends) > 1e-3 * scale
        else:
            np.testing.assert_allclose(ends, 0.0, rtol=0, atol=1e-12 * scale)


def test_jacobian_costs_jacobian_rows_evaluations(bspline_problem: Problem) -> None:
    p = bspline_problem
    # The state and a step in each of angle, velocity and acceleration of each joint.
    assert p.jacobian_rows == 3 * len(JOINTS) + 1
    genes = p.planner.initial_genes()
    before = p.evaluations
    p.jacobian(genes)
    assert p.evaluations == before + p.jacobian_rows
    p.jacobian(genes)
    assert p.evaluations == before + 2 * p.jacobian_rows
