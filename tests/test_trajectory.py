"""Tests of the polynomial joint trajectories ``liftmj.trajectory``.

The independent answer for the polynomial is its power series in t, solved here from the
conditions (start/end derivatives, knot angles) in exact rational arithmetic.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from numpy.polynomial import polynomial as npoly

from liftmj.task import Task
from liftmj.trajectory import Basis, Planner

# Named tolerances -----------------------------------------------------------------------------
ATOL_ANGLE = 1e-12  # rad: boundary and knot angles
ATOL_VELOCITY = 1e-11  # rad/s: boundary velocities (|θ̇| up to a few rad/s)
ATOL_ACCELERATION = 1e-10  # rad/s²: boundary accelerations (|θ̈| up to tens of rad/s²)
FD_STEP_S = 1e-4  # central-difference step
# Central differences err by h²/6·|d³θ/dt³| (velocity) and h²/12·|d⁴θ/dt⁴| (acceleration),
# plus rounding of order eps·|θ|/h and eps·|θ|/h². At h = 1e-4 s the observed error equals
# that truncation term to within a few per cent, so the test allows it plus a margin:
FD_TRUNCATION_MARGIN = 0.1  # allowed excess over the truncation bound (10 %)
FD_ROUNDING_FACTOR = 16.0  # rounding allowance, in units of eps·max|θ|/h (or /h²)
RTOL_POWER_SERIES = 1e-12  # coefficients() vs the exact power series, rel. to the largest
RTOL_SERIES_EVAL = 1e-14  # Σ a_j t^j vs samples, relative to max|a_j|·Σ t^j (rounding scale)
EPS = np.finfo(float).eps

SIZES = (1, 2, 4, 6, 8)


def lively_task(basis_size: int = 2, free_end_acceleration: bool = False) -> Task:
    """The sample with non-zero end velocities and accelerations, so that every condition
    is distinguishable from zero."""
    return Task.sample().replace(
        start_velocity_deg_s=(10.0, -20.0, 30.0, -15.0, 5.0),
        end_velocity_deg_s=(-5.0, 8.0, -12.0, 20.0, -30.0),
        start_acceleration_deg_s2=(100.0, -50.0, 75.0, 20.0, -40.0),
        end_acceleration_deg_s2=(-60.0, 90.0, -30.0, 45.0, 10.0),
        basis_size=basis_size,
        free_end_acceleration=free_end_acceleration,
        duration_s=1.3,
    )


def random_genes(planner: Planner, seed: int, n: int | None = None) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo, hi = planner.bounds.T
    shape = (planner.n_genes,) if n is None else (n, planner.n_genes)
    return rng.uniform(lo, hi, size=shape)


def exact_power_series(task: Task, genes: np.ndarray) -> np.ndarray:
    """θ_j(t) = Σ a_jk t^k from the conditions, solved in exact rational arithmetic (the
    float inputs taken exactly) and rounded once at the end; (5, degree + 1)."""
    orders = (0, 1) if task.free_end_acceleration else (0, 1, 2)
    size = task.basis_size
    degree = 2 * len(orders) + size - 1
    duration = Fraction(task.duration_s)

    def row(t: Fraction, r: int) -> list[Fraction]:
        return [Fraction(math.perm(k, r)) * t ** (k - r) if k >= r else Fraction(0)
                for k in range(degree + 1)]

    bc = task.boundary_rad()
    g = np.asarray(genes).reshape(5, size)
    rows: list[list[Fraction]] = []
    for t, offset in ((Fraction(0), 0), (duration, 3)):
        for r in orders:
            rows.append(row(t, r) + [Fraction(x) for x in bc[offset + r]])
    for i in range(size):
        t = Fraction(i + 1, size + 1) * duration
        rows.append(row(t, 0) + [Fraction(x) for x in g[:, i]])
    n = len(rows)
    for c in range(n):  # Gauss–Jordan elimination, exact
        pivot = next(i for i in range(c, n) if rows[i][c] != 0)
        rows[c], rows[pivot] = rows[pivot], rows[c]
        rows[c] = [x / rows[c][c] for x in rows[c]]
        for i in range(n):
            if i != c and rows[i][c] != 0:
                f = rows[i][c]
                rows[i] = [a - f * b for a, b in zip(rows[i], rows[c], strict=True)]
    return np.array([[float(rows[i][n + j]) for i in range(n)] for j in range(5)])


# Boundary conditions and knots ----------------------------------------------------------------


@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize("free", [False, True])
def test_boundary_conditions_met_exactly(size: int, free: bool):
    task = lively_task(size, free)
    planner = Planner(task)
    genes = random_genes(planner, seed=size)
    s = planner.sample(genes)
    bc = task.boundary_rad()
    assert s.time_s[0] == 0.0 and s.time_s[-1] == pytest.approx(task.duration_s, abs=1e-15)
    for end, offset in ((0, 0), (-1, 3)):
        np.testing.assert_allclose(s.angle[end], bc[offset], rtol=0, atol=ATOL_ANGLE)
        np.testing.assert_allclose(s.velocity[end], bc[offset + 1], rtol=0, atol=ATOL_VELOCITY)
        if not free:
            np.testing.assert_allclose(s.acceleration[end], bc[offset + 2], rtol=0,
                                       atol=ATOL_ACCELERATION)
    if free:
        # Freed end accelerations are not forced to the task's values (here generally not).
        assert not np.allclose(s.acceleration[0], bc[2], atol=1e-3)


def test_sample_task_starts_and_ends_at_rest():
    task = Task.sample()
    planner = Planner(task)
    s = planner.sample(random_genes(planner, seed=0))
    np.testing.assert_allclose(np.degrees(s.angle[0]), [50, 5, 15, 40, 145], atol=1e-10)
    np.testing.assert_allclose(np.degrees(s.angle[-1]), [90, 180, 180, 10, 180], atol=1e-10)
    for a in (s.velocity, s.acceleration):
        np.testing.assert_allclose(a[[0, -1]], 0.0, atol=ATOL_ACCELERATION)


@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize("free", [False, True])
def test_knot_interpolation(size: int, free: bool):
    task = lively_task(size, free)
    planner = Planner(task)
    genes = random_genes(planner, seed=10 + size)
    knots_s = np.arange(1, size + 1) / (size + 1)
    np.testing.assert_allclose(planner.basis.knots, knots_s, rtol=0, atol=1e-15)
    s = planner.sample(genes, time_s=knots_s * task.duration_s)
    # Gene j*size + k is joint j's angle at knot k.
    np.testing.assert_allclose(s.angle.T, genes.reshape(5, size), rtol=0, atol=ATOL_ANGLE)


def test_paper_knots_at_thirds():
    planner = Planner(Task.sample())
    assert planner.n_genes == 10
    np.testing.assert_allclose(planner.basis.knots, [1 / 3, 2 / 3], atol=1e-15)


def test_initial_genes_on_straight_line():
    task = Task.sample()
    planner = Planner(task)
    g = planner.initial_genes().reshape(5, 2)
    start, end = np.radians(task.start_deg), np.radians(task.end_deg)
    np.testing.assert_allclose(g[:, 0], start + (end - start) / 3, atol=1e-15)
    np.testing.assert_allclose(g[:, 1], start + 2 * (end - start) / 3, atol=1e-15)


def test_bounds_are_joint_ranges_per_gene():
    task = lively_task(4)
    planner = Planner(task)
    np.testing.assert_array_equal(planner.bounds, np.repeat(task.ranges_rad(), 4, axis=0))


# Derivatives ---------------------------------------------------------------------------------


@pytest.mark.parametrize("size", [2, 6])
@pytest.mark.parametrize("free", [False, True])
def test_velocity_and_acceleration_match_central_differences(size: int, free: bool):
    task = lively_task(size, free)
    planner = Planner(task)
    genes = random_genes(planner, seed=20 + size)
    h = FD_STEP_S
    t = np.linspace(h, task.duration_s - h, 101)
    mid = planner.sample(genes, time_s=t)
    plus = planner.sample(genes, time_s=t + h).angle
    minus = planner.sample(genes, time_s=t - h).angle
    fd_velocity = (plus - minus) / (2 * h)
    fd_acceleration = (plus - 2 * mid.angle + minus) / h**2
    # Truncation bounds from the exact polynomial's third and fourth derivatives.
    a = exact_power_series(task, genes)
    fine = np.linspace(0.0, task.duration_s, 4001)
    d3 = np.array([np.max(np.abs(npoly.polyval(fine, npoly.polyder(a[j], 3)))) for j in range(5)])
    d4 = np.array([np.max(np.abs(npoly.polyval(fine, npoly.polyder(a[j], 4)))) for j in range(5)])
    theta_max = np.max(np.abs(mid.angle), axis=0)
    v_bound = ((1 + FD_TRUNCATION_MARGIN) * h**2 / 6 * d3
               + FD_ROUNDING_FACTOR * EPS * theta_max / h)
    a_bound = ((1 + FD_TRUNCATION_MARGIN) * h**2 / 12 * d4
               + FD_ROUNDING_FACTOR * EPS * theta_max / h**2)
    assert np.all(np.abs(fd_velocity - mid.velocity) <= v_bound)
    assert np.all(np.abs(fd_acceleration - mid.acceleration) <= a_bound)
    # The bounds are small against the signals: the check has teeth.
    assert np.all(v_bound < 1e-5 * np.max(np.abs(mid.velocity), axis=0))
    assert np.all(a_bound < 1e-4 * np.max(np.abs(mid.acceleration), axis=0))


# Power series --------------------------------------------------------------------------------


@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize("free", [False, True])
def test_coefficients_equal_exact_power_series(size: int, free: bool):
    task = lively_task(size, free)
    planner = Planner(task)
    genes = random_genes(planner, seed=30 + size)
    a = planner.coefficients(genes)
    expected = exact_power_series(task, genes)
    assert a.shape == expected.shape == (5, planner.basis.degree + 1)
    scale = np.max(np.abs(expected), axis=1, keepdims=True)
    assert np.all(np.abs(a - expected) <= RTOL_POWER_SERIES * scale)


@pytest.mark.parametrize("size", SIZES)
def test_coefficients_reproduce_samples(size: int):
    task = lively_task(size)
    planner = Planner(task, samples=50)
    genes = random_genes(planner, seed=40 + size)
    a = planner.coefficients(genes)
    s = planner.sample(genes)
    t = s.time_s
    k = np.arange(a.shape[1])
    powers = t[:, None] ** k
    d_powers = np.where(k > 0, k * t[:, None] ** np.maximum(k - 1, 0), 0.0)
    angle, velocity = powers @ a.T, d_powers @ a.T
    # A power series of high degree is ill-conditioned: its coefficients carry errors of order
    # eps·max|a| (test above), each multiplied by t^j. Allow for that, per joint.
    a_max = np.max(np.abs(a), axis=1)
    assert np.all(np.abs(angle - s.angle) <= RTOL_SERIES_EVAL * powers.sum(1)[:, None] * a_max)
    assert np.all(np.abs(velocity - s.velocity)
                  <= RTOL_SERIES_EVAL * d_powers.sum(1)[:, None] * a_max)


def test_paper_basis_is_seventh_order():
    planner = Planner(Task.sample())
    assert planner.basis.degree == 7
    genes = random_genes(planner, seed=50)
    a = planner.coefficients(genes)
    assert a.shape == (5, 8)
    # At rest at both ends: a1 = a2 = 0 and a0 = start angle (θ = Σ a_j t^j).
    np.testing.assert_allclose(a[:, 0], np.radians(Task.sample().start_deg), atol=1e-12)
    np.testing.assert_allclose(a[:, 1:3], 0.0, atol=1e-9)
    # A genuine 7th-order term for random knots.
    assert np.all(np.abs(a[:, 7]) > 1e-6)


def test_degree_of_each_basis():
    assert Basis(2, False).degree == 7
    assert Basis(2, True).degree == 5
    assert Basis(8, False).degree == 13
    assert Basis(1, True).degree == 4


# Shapes and errors ---------------------------------------------------------------------------


def test_population_batch_matches_single_trajectories():
    planner = Planner(lively_task(4))
    genes = random_genes(planner, seed=60, n=6).reshape(2, 3, -1)
    s = planner.sample(genes)
    assert s.angle.shape == s.velocity.shape == s.acceleration.shape == (2, 3, 61, 5)
    one = planner.sample(genes[1, 2])
    np.testing.assert_allclose(s.angle[1, 2], one.angle, rtol=0, atol=1e-14)
    np.testing.assert_allclose(s.acceleration[1, 2], one.acceleration, rtol=1e-13, atol=1e-12)


def test_samples_override():
    planner = Planner(Task.sample(), samples=17)
    assert planner.time_s.shape == (18,)
    assert planner.sample(planner.initial_genes()).angle.shape == (18, 5)


@pytest.mark.parametrize("n", [0, 9, 11, 20])
def test_wrong_gene_count_raises(n: int):
    planner = Planner(Task.sample())
    with pytest.raises(ValueError, match="10"):
        planner.sample(np.zeros(n))
    with pytest.raises(ValueError, match="10"):
        planner.coefficients(np.zeros(n))
