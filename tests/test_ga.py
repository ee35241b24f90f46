"""Tests of the genetic-algorithm minimiser ``liftmj.ga``.

Independent references: test functions with known minima (sphere, Rastrigin, and for the
least-squares polish the extended Rosenbrock function of Moré, Garbow & Hillstrom (1981) in
its residual form, whose minimum inside a box is worked out by hand).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from liftmj.optimise.ga import (
    GAConfig,
    GAResult,
    Generation,
    LeastSquaresCost,
    decode,
    encode,
    least_squares,
    minimize,
    polish,
    quasi_newton,
)
from liftmj.optimise.ga.loop import PLAIN_COST_POLISH_EVALUATIONS

# Named tolerances -----------------------------------------------------------------------------
SPHERE_F_TOL = 1e-5  # 10-D sphere, 300 generations: best cost must be below this
SPHERE_X_TOL = 5e-3  # ... and every coordinate within this of the optimum 0
RASTRIGIN_MARGIN = 2.0  # 5-D Rastrigin: within two unit-basins of the global minimum 0
POLISH_F_TOL = 1e-10  # sphere after a Powell polish of the GA's best
LSQ_X_TOL = 1e-6  # Rosenbrock after the least-squares polish: every coordinate this close
LSQ_F_TOL = 1e-10  # ... and J within this of the (hand-computed) box minimum
ROSENBROCK_JACOBIAN_ROWS = 7  # what one Jacobian "costs" in the test problem (any number)
QN_X_TOL = 1e-5  # Rosenbrock after the quasi-Newton finish: every coordinate this close
QN_F_TOL = 1e-9  # ... and J within this of the box minimum

SPHERE_BOUNDS_10 = np.tile([-5.12, 5.12], (10, 1))


def ga_only(**changes: object) -> GAConfig:
    """The default GA without its local polish: these tests check the GA itself."""
    return GAConfig.default(**{"polish": None, **changes})


def sphere(x: np.ndarray) -> np.ndarray:
    """Sum of squares, (n, d) -> (n,)."""
    return np.sum(x**2, axis=1)


def shifted_sphere(x: np.ndarray) -> np.ndarray:
    """Sum of squares about 0.3, (n, d) -> (n,)."""
    return np.sum((x - 0.3) ** 2, axis=1)


def rastrigin(x: np.ndarray) -> np.ndarray:
    """Rastrigin function, (n, d) -> (n,); global minimum 0 at x = 0."""
    return 10.0 * x.shape[1] + np.sum(x**2 - 10.0 * np.cos(2.0 * np.pi * x), axis=1)


class CountingCost:
    """Wraps a cost and records the shape of every call."""

    def __init__(self, fn):
        self.fn = fn
        self.shapes: list[tuple[int, ...]] = []

    def __call__(self, x: np.ndarray) -> np.ndarray:
        self.shapes.append(x.shape)
        return self.fn(x)


def rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


# Convergence ----------------------------------------------------------------------------------


def test_sphere_10d_reaches_minimum():
    cfg = ga_only(generations=300, stall_generations=None)
    res = minimize(sphere, SPHERE_BOUNDS_10, config=cfg, rng=rng(0))
    assert isinstance(res, GAResult)
    assert res.x.shape == (10,)
    assert res.f < SPHERE_F_TOL
    assert np.max(np.abs(res.x)) < SPHERE_X_TOL
    assert res.f == pytest.approx(sphere(res.x[None, :])[0], rel=0, abs=0)


def test_rastrigin_5d_within_margin():
    cfg = ga_only(population=60, generations=300, stall_generations=None)
    res = minimize(rastrigin, SPHERE_BOUNDS_10[:5], config=cfg, rng=rng(0))
    assert res.f <= RASTRIGIN_MARGIN
    assert res.f < res.history[0].best


def test_real_coded_variant_converges():
    for crossover, mutation in [("blx", "polynomial"), ("sbx", "gaussian"), (None, None)]:
        cfg = ga_only(encoding="real", crossover=crossover, mutation=mutation)
        res = minimize(sphere, SPHERE_BOUNDS_10, config=cfg, rng=rng(1))
        assert res.f < 0.1 * res.history[0].best
        assert np.all(res.x >= -5.12) and np.all(res.x <= 5.12)


@pytest.mark.parametrize("method", ["nelder-mead", "powell"])
@pytest.mark.parametrize("encoding", ["binary", "real"])
def test_polish_does_not_worsen_and_respects_budget(method, encoding):
    budget = 150
    base = ga_only(encoding=encoding, generations=30)
    plain = minimize(sphere, SPHERE_BOUNDS_10, config=base, rng=rng(2))
    cost = CountingCost(sphere)
    cfg = base.replace(polish=method, polish_evaluations=budget)
    res = minimize(cost, SPHERE_BOUNDS_10, config=cfg, rng=rng(2))
    # The GA part is unchanged by the polish (same seed), the polish only improves it.
    assert res.history == plain.history
    assert res.f <= plain.f
    assert res.f < plain.f  # sphere is easy to improve locally
    polish_calls = [s for s in cost.shapes[len(res.history) :]]
    assert all(s == (1, 10) for s in polish_calls)
    assert len(polish_calls) <= budget
    assert res.evaluations == plain.evaluations + len(polish_calls)
    assert np.all(res.x >= -5.12) and np.all(res.x <= 5.12)


def test_powell_polish_reaches_tight_tolerance():
    cfg = GAConfig.default(polish="powell", polish_evaluations=400)
    res = minimize(shifted_sphere, SPHERE_BOUNDS_10, config=cfg, rng=rng(0))
    assert res.f < POLISH_F_TOL


# Encoding -------------------------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(
    d=st.integers(1, 6),
    n=st.integers(1, 5),
    bits=st.integers(1, 32),
    gray=st.booleans(),
    lo=st.floats(-100, 100),
    width=st.floats(1e-3, 1e3),
    seed=st.integers(0, 2**32 - 1),
)
def test_encode_decode_round_trip(d, n, bits, gray, lo, width, seed):
    g = np.random.default_rng(seed)
    bounds = np.column_stack([np.full(d, lo), np.full(d, lo + width)])
    x = lo + width * g.random((n, d))
    b = encode(x, bounds, bits, gray)
    assert b.shape == (n, d * bits) and b.dtype == np.uint8
    step = width / (2**bits - 1)
    xr = decode(b, bounds, bits, gray)
    assert xr.shape == (n, d)
    assert np.all(np.abs(xr - x) <= 0.5 * step * (1 + 1e-6) + 1e-9 * (abs(lo) + width))
    # And the other way round: every chromosome survives decode -> encode.
    chrom = g.integers(0, 2, size=(n, d * bits), dtype=np.uint8)
    np.testing.assert_array_equal(
        encode(decode(chrom, bounds, bits, gray), bounds, bits, gray), chrom
    )


def test_gray_code_adjacent_levels_differ_by_one_bit():
    bounds = np.array([[0.0, 15.0]])
    levels = np.arange(16, dtype=float)[:, None]
    g = encode(levels, bounds, 4, gray=True)
    assert np.all(np.sum(g[1:] != g[:-1], axis=1) == 1)
    plain = encode(levels, bounds, 4, gray=False)
    np.testing.assert_array_equal(plain[5], [0, 1, 0, 1])
    np.testing.assert_array_equal(decode(g, bounds, 4, gray=True), levels)


def test_encode_clips_to_bounds_and_decode_hits_bounds():
    bounds = np.array([[-1.0, 1.0], [0.0, 2.0]])
    b = encode(np.array([[-5.0, 5.0]]), bounds, 8, gray=True)
    np.testing.assert_array_equal(decode(b, bounds, 8, gray=True), [[-1.0, 2.0]])


def test_decode_rejects_bad_shapes():
    with pytest.raises(ValueError, match="shape"):
        decode(np.zeros((2, 7), dtype=np.uint8), np.array([[0.0, 1.0]]), 8, gray=False)
    with pytest.raises(ValueError, match="bits"):
        encode(np.zeros((1, 1)), np.array([[0.0, 1.0]]), 0, gray=False)


# GA mechanics ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "cfg",
    [
        ga_only(generations=40),
        ga_only(generations=40, selection="roulette", scaling="linear"),
        ga_only(generations=40, selection="roulette", scaling="rank"),
        ga_only(generations=40, selection="roulette", scaling="none"),
        ga_only(generations=40, crossover="single_point", gray=False, elite=1),
        ga_only(generations=40, encoding="real", crossover="sbx"),
    ],
)
def test_elitism_keeps_best_non_increasing(cfg):
    res = minimize(rastrigin, SPHERE_BOUNDS_10, config=cfg, rng=rng(3))
    best = np.array([h.best for h in res.history])
    assert np.all(np.diff(best) <= 0.0)
    assert res.f == best[-1]
    for h in res.history:
        assert h.best <= h.mean <= h.worst


def test_same_seed_identical_different_seed_different():
    for cfg in (
        ga_only(generations=30),
        ga_only(encoding="real", generations=30),
    ):
        a = minimize(rastrigin, SPHERE_BOUNDS_10, config=cfg, rng=rng(7))
        b = minimize(rastrigin, SPHERE_BOUNDS_10, config=cfg, rng=rng(7))
        c = minimize(rastrigin, SPHERE_BOUNDS_10, config=cfg, rng=rng(8))
        assert a.history == b.history
        assert a.x.tobytes() == b.x.tobytes() and a.f == b.f
        assert a.history != c.history
        assert a.x.tobytes() != c.x.tobytes()


def test_paper_preset_runs_and_matches_paper_numbers():
    cfg = GAConfig.paper()
    assert (cfg.bits_per_gene, cfg.crossover_prob, cfg.mutation_prob) == (30, 0.001, 0.002)
    res = minimize(sphere, SPHERE_BOUNDS_10, config=cfg, rng=rng(0))
    assert res.stop_reason == "generations"
    assert res.generations == cfg.generations
    assert len(res.history) == cfg.generations + 1
    assert np.isfinite(res.f) and res.f <= res.history[0].best
    # Premature convergence: the tuned default does much better on the same budget.
    tuned = minimize(sphere, SPHERE_BOUNDS_10, config=ga_only(), rng=rng(0))
    assert tuned.f < res.f


def test_cost_called_once_per_generation_with_whole_population():
    cfg = ga_only(population=31, elite=3, generations=12, stall_generations=None)
    cost = CountingCost(sphere)
    res = minimize(cost, SPHERE_BOUNDS_10[:7], config=cfg, rng=rng(0))
    assert len(cost.shapes) == cfg.generations + 1 == len(res.history)
    assert cost.shapes[0] == (31, 7)
    assert all(s == (31 - 3, 7) for s in cost.shapes[1:])
    assert res.evaluations == sum(s[0] for s in cost.shapes) == res.history[-1].evaluations
    assert [h.evaluations for h in res.history] == list(np.cumsum([s[0] for s in cost.shapes]))


def test_stop_on_target():
    cfg = ga_only(generations=500, target=1e-2)
    res = minimize(sphere, SPHERE_BOUNDS_10, config=cfg, rng=rng(0))
    assert res.stop_reason == "target"
    assert res.f <= 1e-2
    assert res.history[-2].best > 1e-2  # stopped at the first generation reaching it
    assert res.generations < 500


def test_stop_on_stall():
    cfg = ga_only(generations=500, stall_generations=7)
    res = minimize(lambda x: np.ones(x.shape[0]), SPHERE_BOUNDS_10, config=cfg, rng=rng(0))
    assert res.stop_reason == "stalled"
    assert res.generations == 7 and len(res.history) == 8
    # A steadily improving run does not stall.
    cfg = ga_only(generations=60, stall_generations=30)
    assert minimize(sphere, SPHERE_BOUNDS_10, config=cfg, rng=rng(0)).stop_reason == ("generations")


def test_stop_on_generation_budget_and_zero_generations():
    res = minimize(sphere, SPHERE_BOUNDS_10, config=ga_only(generations=5), rng=rng(0))
    assert (res.stop_reason, res.generations, len(res.history)) == ("generations", 5, 6)
    res = minimize(sphere, SPHERE_BOUNDS_10, config=ga_only(generations=0), rng=rng(0))
    assert (res.generations, len(res.history), res.evaluations) == (0, 1, 40)


def test_nan_and_inf_costs_are_infeasible():
    def cost(x):
        f = sphere(x - 1.0)
        f[x[:, 0] > 1.5] = np.nan  # infeasible region
        f[x[:, 1] < -4.0] = np.inf
        f[x[:, 2] < -4.5] = -np.inf  # also treated as +inf
        return f

    res = minimize(cost, SPHERE_BOUNDS_10, config=ga_only(), rng=rng(0))
    assert np.isfinite(res.f) and res.f < 0.5
    assert res.x[0] <= 1.5
    assert res.history[0].invalid > 0
    for h in res.history:
        assert np.isfinite(h.mean) and np.isfinite(h.worst)


def test_all_nan_cost_does_not_crash():
    for cfg in (
        ga_only(generations=5),
        GAConfig.paper(generations=5),
        GAConfig.default(generations=5, polish="nelder-mead"),
    ):
        res = minimize(
            lambda x: np.full(x.shape[0], np.nan), SPHERE_BOUNDS_10, config=cfg, rng=rng(0)
        )
        assert res.f == np.inf and res.x.shape == (10,)
        assert res.history[-1].invalid == cfg.population
        assert res.history[-1].mean == np.inf


def test_any_gene_count_and_initial_seeds():
    for d in (1, 3, 37):
        bounds = np.column_stack([-np.ones(d), 2.0 * np.ones(d)])
        res = minimize(shifted_sphere, bounds, config=ga_only(generations=10), rng=rng(0))
        assert res.x.shape == (d,)
    # Seeding the exact optimum: generation 0 already contains it (real encoding, no rounding).
    bounds = np.tile([-1.0, 2.0], (5, 1))
    seeds = np.array([[0.3] * 5, [5.0] * 5])  # the second is clipped to the bounds
    cfg = ga_only(encoding="real", generations=3)
    res = minimize(shifted_sphere, bounds, config=cfg, rng=rng(0), initial=seeds)
    assert res.history[0].best == 0.0 and res.f == 0.0
    # Binary: the seed is quantised onto the grid (within half a step per gene).
    cfg = ga_only(generations=0, bits_per_gene=10)
    res = minimize(shifted_sphere, bounds, config=cfg, rng=rng(0), initial=seeds[:1])
    step = 3.0 / (2**10 - 1)
    assert np.all(np.abs(res.x - 0.3) <= 0.5 * step + 1e-12)
    with pytest.raises(ValueError, match="initial"):
        minimize(sphere, bounds, config=cfg, rng=rng(0), initial=np.zeros((41, 5)))


def test_progress_callback_called_every_generation():
    seen: list[tuple[int, float]] = []
    res = minimize(
        sphere,
        SPHERE_BOUNDS_10,
        config=ga_only(generations=9),
        rng=rng(0),
        progress=lambda i, f: seen.append((i, f)),
    )
    assert seen == [(h.index, h.best) for h in res.history]
    assert isinstance(res.history[0], Generation)


def test_odd_population_without_elitism():
    cfg = ga_only(population=7, elite=0, generations=5)
    cost = CountingCost(sphere)
    minimize(cost, SPHERE_BOUNDS_10, config=cfg, rng=rng(0))
    assert set(cost.shapes) == {(7, 10)}


def test_bad_cost_output_and_bounds_raise():
    with pytest.raises(ValueError, match="cost must return"):
        minimize(lambda x: np.zeros(3), SPHERE_BOUNDS_10, rng=rng(0))
    with pytest.raises(ValueError, match="bounds"):
        minimize(sphere, np.array([[1.0, 0.0]]), rng=rng(0))


def test_the_default_config_of_a_plain_cost_polishes_by_l_bfgs_b():
    """A cost without residuals gets the default GA with the batched L-BFGS-B polish (the
    default's own least-squares polish needs residuals and a Jacobian)."""
    res = minimize(sphere, SPHERE_BOUNDS_10, rng=rng(0))
    ref = minimize(sphere, SPHERE_BOUNDS_10, rng=rng(0), config=GAConfig.default(
        polish="l-bfgs-b", polish_evaluations=PLAIN_COST_POLISH_EVALUATIONS))
    assert res.x.tobytes() == ref.x.tobytes() and res.evaluations == ref.evaluations
    assert res.f < 1e-8  # the polish reached the sphere's minimum


# Configuration --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("population", 1),
        ("population", 10.5),
        ("generations", -1),
        ("encoding", "ternary"),
        ("bits_per_gene", 0),
        ("bits_per_gene", 33),
        ("gray", "yes"),
        ("selection", "lottery"),
        ("tournament_size", 0),
        ("scaling", "sigma"),
        ("scaling_pressure", 1.0),
        ("crossover", "sbx"),  # a real-coded operator with binary encoding
        ("crossover_prob", 1.5),
        ("crossover_eta", -1.0),
        ("blx_alpha", -0.1),
        ("mutation", "gaussian"),
        ("mutation_prob", -0.1),
        ("mutation_eta", float("nan")),
        ("mutation_sigma", 0.0),
        ("elite", 40),
        ("stall_generations", 0),
        ("stall_rtol", -1e-3),
        ("stall_atol", float("inf")),
        ("target", float("nan")),
        ("polish", "bfgs"),
        ("polish_evaluations", 0),
        ("finish_iterations", 0),
        ("finish_iterations", 2.5),
    ],
)
def test_invalid_config_raises_naming_field(field, value):
    with pytest.raises(ValueError, match=rf"GAConfig\.{field} = ") as info:
        GAConfig.default(**{field: value})
    assert "\n" not in str(info.value)
    assert "expected" in str(info.value)


def test_finish_iterations_are_in_the_saved_settings_only_when_set():
    from liftmj._schema import from_dict, to_dict

    plain, finished = GAConfig.default(), GAConfig.default(finish_iterations=30)
    assert "finish_iterations" not in to_dict(plain)  # settings saved before it read back
    assert to_dict(finished)["finish_iterations"] == 30
    for cfg in (plain, finished):
        assert from_dict(GAConfig, to_dict(cfg), "settings") == cfg


def test_config_is_frozen_and_replace_validates():
    cfg = GAConfig.default()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.population = 3  # type: ignore[misc]
    assert cfg.replace(population=60).population == 60
    with pytest.raises(ValueError, match="scaling_pressure"):
        cfg.replace(scaling="rank", scaling_pressure=3.0)
    real = cfg.replace(encoding="real")
    assert (real.crossover_operator, real.mutation_operator) == ("blx", "polynomial")
    assert (cfg.crossover_operator, cfg.mutation_operator) == ("uniform", "bitflip")


# Least-squares polish -------------------------------------------------------------------------


class Rosenbrock:
    """Extended Rosenbrock in least-squares form, d even: for each pair (x_a, x_b) the
    residuals 10 (x_b - x_a²) and 1 - x_a, so J = Σ 100 (x_b - x_a²)² + (1 - x_a)².

    Counts every evaluation in rows: one per cost row or residual vector,
    `jacobian_rows` per Jacobian. `jacobian_sign = -1` gives a wrong (uphill) Jacobian.
    """

    def __init__(self, d: int, jacobian_sign: float = 1.0):
        assert d % 2 == 0
        self.d = d
        self.jacobian_rows = ROSENBROCK_JACOBIAN_ROWS
        self.jacobian_sign = jacobian_sign
        self.rows = 0
        self.jacobians = 0

    def _r(self, x: np.ndarray) -> np.ndarray:
        a, b = x[..., 0::2], x[..., 1::2]
        return np.concatenate([10.0 * (b - a**2), 1.0 - a], axis=-1)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        self.rows += len(x)
        return np.sum(self._r(x) ** 2, axis=-1)

    def residuals(self, x: np.ndarray) -> np.ndarray:
        assert x.shape == (self.d,)
        self.rows += 1
        return self._r(x)

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        assert x.shape == (self.d,)
        self.rows += self.jacobian_rows
        self.jacobians += 1
        half = self.d // 2
        jac = np.zeros((self.d, self.d))
        for i in range(half):
            jac[i, 2 * i] = -20.0 * x[2 * i]
            jac[i, 2 * i + 1] = 10.0
            jac[half + i, 2 * i] = -1.0
        return self.jacobian_sign * jac


def rosenbrock_box(pairs: int) -> tuple[np.ndarray, np.ndarray, float]:
    """A box for `pairs` Rosenbrock pairs, cycling through three kinds, with its minimum.

    - x_a in [-2, 0.5]: J >= (1 - x_a)² >= 0.25, equal at x_a = 0.5, x_b = x_a² = 0.25;
    - x_a in [1.5, 3], x_b in [0, 3]: likewise x_a = 1.5, x_b = 2.25, J = 0.25;
    - (x_a, x_b) in [-2, 2]²: the box holds the minimum (1, 1), J = 0.
    """
    kinds = [([-2.0, 0.5], [-2.0, 2.0], (0.5, 0.25), 0.25),
             ([1.5, 3.0], [0.0, 3.0], (1.5, 2.25), 0.25),
             ([-2.0, 2.0], [-2.0, 2.0], (1.0, 1.0), 0.0)]
    rows, x, f = [], [], 0.0
    for i in range(pairs):
        ba, bb, xi, fi = kinds[i % 3]
        rows += [ba, bb]
        x += list(xi)
        f += fi
    return np.array(rows), np.array(x), f


def rosenbrock_start(bounds: np.ndarray) -> np.ndarray:
    """The classic start (-1.2, 1) per pair, clipped into the box."""
    return np.clip(np.tile([-1.2, 1.0], len(bounds) // 2), bounds[:, 0], bounds[:, 1])


def test_rosenbrock_test_problem_is_consistent():
    """The test problem itself: Σ r² is the cost, the Jacobian its central differences."""
    cost = Rosenbrock(6)
    assert isinstance(cost, LeastSquaresCost)
    x = np.random.default_rng(0).uniform(-2, 2, 6)
    assert cost(x[None])[0] == pytest.approx(float(cost.residuals(x) @ cost.residuals(x)))
    h = 1e-6
    fd = np.column_stack([(cost.residuals(x + h * e) - cost.residuals(x - h * e)) / (2 * h)
                          for e in np.eye(6)])
    np.testing.assert_allclose(cost.jacobian(x), fd, atol=1e-6)
    _, x_star, f_star = rosenbrock_box(3)
    assert cost(x_star[None])[0] == pytest.approx(f_star, abs=1e-15)


def box_problem(pairs: int, inside: bool) -> tuple[np.ndarray, np.ndarray, float]:
    """Bounds, minimiser and minimum: a box holding Rosenbrock's minimum (1, …, 1), J = 0,
    or `rosenbrock_box`'s, where some bound binds."""
    if inside:
        return np.tile([-2.0, 2.0], (2 * pairs, 1)), np.ones(2 * pairs), 0.0
    bounds, x_star, f_star = rosenbrock_box(pairs)
    assert f_star > 0.0  # some bound binds
    return bounds, x_star, f_star


#: Rosenbrock pairs whose 2 x pairs genes reach polish.COMPRESS_GENES (the compressed path).
COMPRESSED_PAIRS = polish.COMPRESS_GENES // 2


def test_compress_keeps_the_least_squares_model(monkeypatch: pytest.MonkeyPatch):
    """r̃ and J̃ give the cost, JᵀJ, Jᵀr and the Gauss-Newton step of r and J (numpy's
    lstsq), compared in units of J's column norms (as scipy's x_scale="jac" sees them): for
    a full-rank J with columns nine decades apart (Cholesky), a rank-deficient one and a
    nearly rank-deficient one (the eigen path)."""
    rng = np.random.default_rng(3)
    base = rng.standard_normal((50, 6))
    full = base * np.logspace(0, -9, 6)
    deficient = np.column_stack([base[:, :4], base[:, 0] + base[:, 1], 2.0 * base[:, 2]])
    nearly = np.column_stack([base[:, :5], base[:, 0] + 1e-8 * base[:, 5]])
    eigh = np.linalg.eigh
    paths: list[str] = []
    monkeypatch.setattr(np.linalg, "eigh", lambda a: paths.append("eigen") or eigh(a))
    for jac, rank_full in ((full, True), (deficient, False), (nearly, False)):
        r = rng.standard_normal(50)
        small, small_jac = polish.compress(r, jac)
        d = jac.shape[1]
        assert small.shape == (d + 1,) and small_jac.shape == (d + 1, d)
        assert small @ small == pytest.approx(r @ r, rel=1e-12)
        norms = np.linalg.norm(jac, axis=0)
        unit, small_unit = jac / norms, small_jac / norms
        np.testing.assert_allclose(small_unit.T @ small_unit, unit.T @ unit, rtol=0,
                                   atol=1e-10)
        np.testing.assert_allclose(small_unit.T @ small, unit.T @ r, rtol=0,
                                   atol=1e-9 * np.linalg.norm(r))
        if rank_full:
            step = np.linalg.lstsq(unit, -r, rcond=None)[0]
            np.testing.assert_allclose(np.linalg.lstsq(small_unit, -small, rcond=None)[0],
                                       step, rtol=1e-8, atol=1e-10 * np.abs(step).max())
    assert paths == ["eigen", "eigen"]  # Cholesky for the full-rank J only


class _ScaledCurve:
    """A nonlinear least-squares test problem of `d` genes whose columns are eight decades
    apart: r = A (s∘x) + 0.3 sin(A (s∘x)) − b, s = logspace(0, −8)."""

    jacobian_rows = 3

    def __init__(self, d: int, m: int) -> None:
        rng = np.random.default_rng(11)
        self.a = rng.standard_normal((m, d)) / np.sqrt(d)
        self.s = np.logspace(0.0, -8.0, d)
        self.b = rng.standard_normal(m)

    def residuals(self, x: np.ndarray) -> np.ndarray:
        u = self.a @ (self.s * x)
        return u + 0.3 * np.sin(u) - self.b

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        u = self.a @ (self.s * x)
        return (1.0 + 0.3 * np.cos(u))[:, None] * self.a * self.s

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return np.sum(np.array([self.residuals(row) for row in x]) ** 2, axis=1)


@pytest.mark.parametrize("budget", [40, 400])
def test_compressed_least_squares_takes_scipys_steps(budget: int,
                                                     monkeypatch: pytest.MonkeyPatch):
    """The compressed path and scipy's own on the same badly scaled problem, stopped early
    (40 rows: a few steps) and late: the same point to rounding."""
    d = polish.COMPRESS_GENES
    cost = _ScaledCurve(d, 3 * d)
    x0 = np.zeros(d)
    span = 1e8 * np.ones(d)  # bounds far outside the minimum, in the genes' units
    bounds = np.column_stack([x0 - span, x0 + span])
    got = least_squares(cost, x0, bounds, max_evaluations=budget)
    monkeypatch.setattr(polish, "COMPRESS_GENES", 1 << 62)
    want = least_squares(cost, x0, bounds, max_evaluations=budget)
    assert got[1] < float(cost.residuals(x0) @ cost.residuals(x0))  # it moved
    assert got[1] == pytest.approx(want[1], rel=1e-9)
    # In the units the problem is well posed in (the genes times their column scale).
    np.testing.assert_allclose(cost.s * got[0], cost.s * want[0], rtol=0, atol=1e-7)


def test_compressed_least_squares_survives_a_non_finite_jacobian():
    """A trial point whose residuals are finite but whose Jacobian is not (here: every point
    but the start) is an infeasible step, as a non-finite residual is: trf shrinks its step
    until the budget ends, and the start is kept."""
    d = polish.COMPRESS_GENES
    curve = _ScaledCurve(d, 3 * d)
    x0 = np.zeros(d)

    class Broken(_ScaledCurve):
        def jacobian(self, x: np.ndarray) -> np.ndarray:
            return curve.jacobian(x) if not np.any(x) else np.full((3 * d, d), np.nan)

    cost = Broken(d, 3 * d)
    f0 = float(curve.residuals(x0) @ curve.residuals(x0))
    bounds = np.column_stack([x0 - 1e8, x0 + 1e8])
    x, f, used = least_squares(cost, x0, bounds, max_evaluations=60, f0=f0)
    assert used <= 60 and f <= f0
    assert f == pytest.approx(float(curve.residuals(x) @ curve.residuals(x)), rel=1e-12)


@pytest.mark.parametrize("pairs", [1, 3, 5, COMPRESSED_PAIRS])
@pytest.mark.parametrize("inside", [True, False])
def test_least_squares_reaches_the_box_minimum(pairs: int, inside: bool,
                                              monkeypatch: pytest.MonkeyPatch):
    bounds, x_star, f_star = box_problem(pairs, inside)
    cost = Rosenbrock(2 * pairs)
    x0 = rosenbrock_start(bounds)
    f0 = float(np.sum(cost._r(x0) ** 2))
    compress, compressed = polish.compress, []
    monkeypatch.setattr(polish, "compress", lambda *a: compressed.append(1) or compress(*a))
    budget = 3000 * (1 + (pairs >= COMPRESSED_PAIRS))
    x, f, used = least_squares(cost, x0, bounds, max_evaluations=budget, f0=f0)
    assert used == cost.rows <= budget
    # From COMPRESS_GENES genes on, every residual call is compressed with its Jacobian.
    assert len(compressed) == (cost.jacobians if pairs >= COMPRESSED_PAIRS else 0)
    np.testing.assert_allclose(x, x_star, rtol=0, atol=LSQ_X_TOL)
    assert f == pytest.approx(f_star, abs=LSQ_F_TOL)
    assert f == pytest.approx(float(np.sum(cost._r(x) ** 2)), rel=1e-12, abs=1e-300)
    assert np.all((bounds[:, 0] <= x) & (x <= bounds[:, 1]))
    assert cost.jacobians >= 2


@pytest.mark.parametrize("pairs", [1, 3])
@pytest.mark.parametrize("inside", [True, False])
def test_quasi_newton_reaches_the_box_minimum(pairs: int, inside: bool):
    bounds, x_star, f_star = box_problem(pairs, inside)
    cost = Rosenbrock(2 * pairs)
    x, f, used = quasi_newton(cost, rosenbrock_start(bounds), bounds, iterations=500)
    # Every evaluation is a residual row plus a Jacobian, all counted.
    assert used == cost.rows == cost.jacobians * (1 + ROSENBROCK_JACOBIAN_ROWS)
    np.testing.assert_allclose(x, x_star, rtol=0, atol=QN_X_TOL)
    assert f == pytest.approx(f_star, abs=QN_F_TOL)
    assert f == pytest.approx(float(np.sum(cost._r(x) ** 2)), rel=1e-12, abs=1e-300)
    assert np.all((bounds[:, 0] <= x) & (x <= bounds[:, 1]))


def test_quasi_newton_keeps_the_start_when_it_cannot_improve():
    bounds, _, _ = rosenbrock_box(3)
    x0 = rosenbrock_start(bounds)
    f0 = float(np.sum(Rosenbrock(6)._r(x0) ** 2))
    cost = Rosenbrock(6, jacobian_sign=-1.0)  # an uphill gradient: every step is worse
    x, f, used = quasi_newton(cost, x0, bounds, iterations=50, f0=f0)
    assert cost.jacobians > 0 and used == cost.rows
    assert x.tobytes() == x0.tobytes() and f == f0


def test_least_squares_holds_genes_with_equal_bounds():
    # Fixing x1 = 0.5 leaves r = (10 (x2 - 0.25), 0.5) for the first pair: x2 = 0.25, J = 0.25
    # from that pair; the free second pair goes to (1, 1).
    bounds = np.array([[0.5, 0.5], [-2.0, 2.0], [-2.0, 2.0], [-2.0, 2.0]])
    cost = Rosenbrock(4)
    x, f, _ = least_squares(cost, np.array([0.5, 0.0, -1.0, 1.5]), bounds,
                            max_evaluations=3000)
    np.testing.assert_allclose(x, [0.5, 0.25, 1.0, 1.0], rtol=0, atol=LSQ_X_TOL)
    assert f == pytest.approx(0.25, abs=LSQ_F_TOL)


@pytest.mark.parametrize("budget", [1, ROSENBROCK_JACOBIAN_ROWS, ROSENBROCK_JACOBIAN_ROWS + 1,
                                    30, 100])
@pytest.mark.parametrize("pairs", [3, COMPRESSED_PAIRS])
def test_least_squares_never_exceeds_its_budget(budget: int, pairs: int):
    bounds, _, _ = rosenbrock_box(pairs)
    cost = Rosenbrock(2 * pairs)
    x0 = rosenbrock_start(bounds)
    x, f, used = least_squares(cost, x0, bounds, max_evaluations=budget)
    assert used == cost.rows <= budget
    # Stopped by the budget, it spent all it could: the next call would not have fitted.
    assert budget - used < 1 + ROSENBROCK_JACOBIAN_ROWS
    if budget < 1 + ROSENBROCK_JACOBIAN_ROWS:  # room for the first residuals only
        assert (used, cost.jacobians) == (1, 0)
    else:
        assert cost.jacobians >= 1
    # The returned cost is that of the returned point (the best one evaluated; trf starts
    # from x0 nudged 1e-10 of the range off the bound x0[4] sits on).
    assert f == pytest.approx(float(np.sum(cost._r(x) ** 2)), rel=1e-12)
    assert f <= float(np.sum(cost._r(x0) ** 2)) * (1 + 1e-8)


def test_least_squares_returns_the_start_unless_it_finds_better():
    bounds, _, _ = rosenbrock_box(3)
    x0 = rosenbrock_start(bounds)
    f0 = float(np.sum(Rosenbrock(6)._r(x0) ** 2))
    uphill = Rosenbrock(6, jacobian_sign=-1.0)  # every Gauss-Newton step goes uphill
    x, f, used = least_squares(uphill, x0, bounds, max_evaluations=500, f0=f0)
    assert used > 0
    np.testing.assert_array_equal(x, x0)
    assert f == f0
    # Claiming a lower f0 than any point reachable keeps x0 as well.
    x, f, _ = least_squares(Rosenbrock(6), x0, bounds, max_evaluations=500, f0=-1.0)
    np.testing.assert_array_equal(x, x0)
    assert f == -1.0


def test_least_squares_polish_in_the_ga():
    bounds, x_star, f_star = rosenbrock_box(3)
    base = ga_only(generations=30)
    plain = minimize(Rosenbrock(6), bounds, config=base, rng=rng(4))
    cost = Rosenbrock(6)
    cfg = base.replace(polish="least-squares", polish_evaluations=2000)
    res = minimize(cost, bounds, config=cfg, rng=rng(4))
    # The GA part is unchanged (same seed); the polish takes the GA's best to the minimum.
    assert res.history == plain.history
    assert plain.f > f_star + 1e-3
    np.testing.assert_allclose(res.x, x_star, rtol=0, atol=LSQ_X_TOL)
    assert res.f == pytest.approx(f_star, abs=LSQ_F_TOL)
    # Every row counted: the GA's plus the polish's (residuals and Jacobians), within budget.
    assert res.evaluations == cost.rows
    assert 0 < res.evaluations - plain.evaluations <= cfg.polish_evaluations


def test_least_squares_polish_keeps_the_ga_best_when_it_cannot_improve():
    bounds, _, _ = rosenbrock_box(3)
    base = ga_only(generations=30)
    plain = minimize(Rosenbrock(6), bounds, config=base, rng=rng(5))
    cost = Rosenbrock(6, jacobian_sign=-1.0)
    cfg = base.replace(polish="least-squares", polish_evaluations=300)
    res = minimize(cost, bounds, config=cfg, rng=rng(5))
    assert cost.jacobians > 0  # it tried
    assert res.x.tobytes() == plain.x.tobytes() and res.f == plain.f
    assert res.evaluations == cost.rows > plain.evaluations


def test_least_squares_polish_needs_residuals_and_jacobian():
    cfg = ga_only(generations=2, polish="least-squares")
    with pytest.raises(TypeError, match=r"residuals.*jacobian.*jacobian_rows") as info:
        minimize(sphere, SPHERE_BOUNDS_10, config=cfg, rng=rng(0))
    message = str(info.value)
    assert "least-squares" in message and "l-bfgs-b" in message and "\n" not in message

    class NoRows:  # residuals and Jacobian, but no jacobian_rows: still refused
        def __call__(self, x):
            return sphere(x)

        def residuals(self, x):
            return x

        def jacobian(self, x):
            return np.eye(len(x))

    assert not isinstance(NoRows(), LeastSquaresCost)
    with pytest.raises(TypeError, match="jacobian_rows"):
        minimize(NoRows(), SPHERE_BOUNDS_10, config=cfg, rng=rng(0))


def test_least_squares_is_an_accepted_polish():
    assert GAConfig.default(polish="least-squares").polish == "least-squares"
    with pytest.raises(ValueError, match="least-squares"):
        GAConfig.default(polish="gauss-newton")
