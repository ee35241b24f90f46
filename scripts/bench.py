#!/usr/bin/env python
"""Benchmark of liftmj's optimiser and batched dynamics on the paper's sample case.

Prints (or with ``--json`` writes as JSON to stdout):

1. Throughput, µs per state: a naive Python loop of ``mujoco.mj_inverse`` on the fixed-foot
   model (`model.xml`) vs the production paths of the optimiser, over the same states,
   interleaved in the same run: ``Problem(task).dynamics`` (batched forward to the velocity
   stage + numpy, on the ground-reaction variant a centre-of-pressure lift needs) and
   ``Problem(task).cost``, the whole J (trajectories, dynamics, strength, penalties), whose
   ratio is the goal (>= 3x); medians over rounds and the median per-round ratios.
2. The best-known optimum J* of the sample case, from a long multi-start run of scipy's
   L-BFGS-B (batched central-difference gradients; starts: the straight-line initial genes
   and uniform random points) refined by scipy's Powell; independent of ``liftmj.ga``.
   Cached in ``renders/bench_best_known.json`` under a hash of the task TOML, the liftmj
   version and the source of the cost's modules; ``--refresh`` recomputes it.
3. The optimiser table: per configuration and seed J, gap to J* (%), wall time of the whole
   ``solve`` call (s) and cost evaluations (trajectories); median wall, worst gap and whether
   the goals hold (median wall <= 0.4 s and every seed within 0.1 % of J*). Configurations run
   interleaved by seed so that each sees the same machine load. GA-only, polished and DE
   runs get budgets of about equal wall time (see BUDGETS below).

Run:  python scripts/bench.py [--seeds 5] [--quick] [--json] [--refresh]
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import importlib.resources
import json
import os
import statistics
import sys
import time
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np
from scipy import optimize

import liftmj
from liftmj.body import Body
from liftmj.body import mjcf as lmodel
from liftmj.optimise import ga
from liftmj.optimise.cost import Problem
from liftmj.optimise.solve import solve

GOAL_WALL_S = 0.4  # median wall time of solve() with the default settings
GOAL_GAP = 0.001  # every seed's J within 0.1 % of the best-known optimum
GOAL_DYNAMICS_RATIO = 3.0  # the whole production cost per state vs a naive mj_inverse loop
EQUAL_WALL = 1.2  # "about equal wall time": within this factor of the default's median

#: Modules whose source defines the cost (part of the cache key of the best-known optimum).
COST_MODULES = ("body/anthropometry", "optimise/cost", "body/dynamics", "body/mjcf", "body/body",
                "body/strength", "body/strength_data", "body/barriers", "task",
                "motion/trajectory")

CACHE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "renders",
                     "bench_best_known.json")

# Budgets of about the evaluation count (~4400) of the previous default, the GA and a
# 2100-row batched L-BFGS-B polish, both on the task's grid (the default now uses ~2900, 2440
# of them on the GA's 20-interval grid). Every polished configuration runs as `solve` runs
# the default: the GA and its polish on the coarse grid, then least squares on the task's
# grid and the penalty continuation; the GA-only ones run on the task's grid. One GA
# generation on the task's grid evaluates 38 trajectories in one batched call (~6 ms); the
# l-bfgs-b polish evaluates 21 per call (~4 ms, about 100 calls for 2100 rows); the
# single-row Powell / Nelder-Mead polish pays ~0.4 ms per trajectory, so 1100 of them cost
# about as much as 2100 batched rows.
GA_ONLY_GENERATIONS = 115  # 40 + 115 * 38 = 4410 evaluations (the previous default's 4420)
POLISHED_GENERATIONS = 60  # the default's GA: 2320 evaluations + the polish
LBFGSB_ROWS = 2100  # 100 function-and-gradient evaluations of 21 rows
SINGLE_ROW_POLISH = 1100  # Powell / Nelder-Mead (1, d) calls


@dataclasses.dataclass(frozen=True)
class Config:
    """One optimiser configuration of the table."""

    name: str
    ga_config: ga.GAConfig | None = None  # None: differential_evolution
    de_polish: bool = False
    note: str = ""


def configurations(quick: bool) -> list[Config]:
    """The configurations compared (the default first)."""
    g_only = 40 if quick else GA_ONLY_GENERATIONS
    g_pol = 25 if quick else POLISHED_GENERATIONS
    rows = 420 if quick else LBFGSB_ROWS
    single = 200 if quick else SINGLE_ROW_POLISH
    base = dict(stall_generations=None, polish=None)
    binary = ga.GAConfig.default(generations=g_only, **base)
    real = ga.GAConfig.default(encoding="real", crossover="sbx", generations=g_only, **base)
    return [
        Config("default", ga.GAConfig.default(),
               note="GAConfig.default() as shipped: binary GA on 20 intervals + least squares"),
        Config("binary+l-bfgs-b",
               ga.GAConfig.default(polish="l-bfgs-b", polish_evaluations=rows),
               note="the default with the previous default's 2100-row batched L-BFGS-B polish"),
        Config("paper", ga.GAConfig.paper(), note="GAConfig.paper() as stated (50 x 80)"),
        Config("paper@budget", ga.GAConfig.paper(generations=(40 + g_only * 38) // 50),
               note="paper preset at the GA-only budget"),
        Config("binary", binary, note="binary GA only"),
        Config("binary+powell",
               binary.replace(generations=g_pol, polish="powell", polish_evaluations=single)),
        Config("binary+nelder-mead",
               binary.replace(generations=g_pol, polish="nelder-mead",
                              polish_evaluations=single)),
        Config("real", real, note="real GA (SBX + polynomial) only"),
        Config("real+l-bfgs-b",
               real.replace(generations=g_pol, polish="l-bfgs-b", polish_evaluations=rows)),
        Config("real+powell",
               real.replace(generations=g_pol, polish="powell", polish_evaluations=single)),
        Config("de", None, de_polish=False, note="differential_evolution, GA-only budget"),
        Config("de+polish", None, de_polish=True,
               note="differential_evolution + scipy's own L-BFGS-B polish"),
    ]


# --------------------------------------------------------------------------------------------
# Dynamics throughput
# --------------------------------------------------------------------------------------------


def bench_dynamics(task: liftmj.Task, rounds: int, population: int = 38) -> dict[str, Any]:
    """Naive mj_inverse loop vs InverseDynamics over the same states, interleaved."""
    problem = Problem(task)
    lo, hi = problem.bounds[:, 0], problem.bounds[:, 1]
    genes = lo + (hi - lo) * np.random.default_rng(0).random((population, problem.n_genes))
    kin = problem.planner.sample(genes)
    qpos = lmodel.paper_to_qpos(kin.angle)
    qvel, qacc = kin.velocity, kin.acceleration
    n = qpos.shape[0] * qpos.shape[1]
    q, v, a = (np.ascontiguousarray(x.reshape(n, -1)) for x in (qpos, qvel, qacc))

    fixed = Body.for_task(task).model
    data = mujoco.MjData(fixed)

    def naive() -> np.ndarray:
        out = np.empty((n, fixed.nv))
        for i in range(n):
            data.qpos[:], data.qvel[:], data.qacc[:] = q[i], v[i], a[i]
            mujoco.mj_inverse(fixed, data)
            out[i] = data.qfrc_inverse
        return out

    inverse = problem.dynamics  # what Problem.cost calls

    def production() -> np.ndarray:
        return inverse(qpos, qvel, qacc).moment

    def whole_cost() -> np.ndarray:  # trajectories, dynamics, strength, penalties: J
        return problem.cost(genes)

    ref, got = naive(), production().reshape(n, -1)
    rel = float(np.max(np.abs(got - ref)) / np.max(np.abs(ref)))
    times: dict[Callable[[], np.ndarray], list[float]] = {naive: [], production: [],
                                                         whole_cost: []}
    for r in range(rounds):
        order = list(times) if r % 2 == 0 else list(reversed(times))
        for fn in order:
            t0 = time.perf_counter()
            fn()
            times[fn].append((time.perf_counter() - t0) / n * 1e6)
    ratios = [x / y for x, y in zip(times[naive], times[production], strict=True)]
    cost_ratios = [x / y for x, y in zip(times[naive], times[whole_cost], strict=True)]
    return {
        "states": n,
        "rounds": rounds,
        "nthread": inverse.nthread,
        "naive_us": statistics.median(times[naive]),
        "production_us": statistics.median(times[production]),
        "cost_us": statistics.median(times[whole_cost]),
        "ratio": statistics.median(ratios),
        "ratio_best": min(times[naive]) / min(times[production]),
        "cost_ratio": statistics.median(cost_ratios),
        "max_rel_diff": rel,
        "pass": statistics.median(cost_ratios) >= GOAL_DYNAMICS_RATIO and rel < 1e-9,
    }


# --------------------------------------------------------------------------------------------
# Best-known optimum
# --------------------------------------------------------------------------------------------


def cache_key(task: liftmj.Task) -> str:
    """Hash of the task TOML, the liftmj version, the cost modules' source, the data files
    and the MJCF template."""
    h = hashlib.sha256()
    h.update(task.to_toml().encode())
    h.update(liftmj.__version__.encode())
    pkg = importlib.resources.files("liftmj")
    for name in COST_MODULES:
        h.update(pkg.joinpath(f"{name}.py").read_bytes())
    data = pkg.joinpath("data")
    for entry in sorted(data.iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".toml"):
            h.update(entry.read_bytes())
    h.update(lmodel.template_path().read_bytes())
    return h.hexdigest()[:16]


def _fd_objective(problem: Problem, h: np.ndarray) -> Callable[[np.ndarray], tuple]:
    """J and its central-difference gradient, in one batched cost call of 2d + 1 rows."""
    lo, hi = problem.bounds[:, 0], problem.bounds[:, 1]
    d = problem.n_genes
    eye = np.eye(d)

    def fun(x: np.ndarray) -> tuple[float, np.ndarray]:
        x = np.clip(x, lo, hi)
        pts = np.clip(np.concatenate([x[None], x + h * eye, x - h * eye]), lo, hi)
        f = problem.cost(pts)
        step = pts[1 : d + 1].diagonal() - pts[d + 1 :].diagonal()
        g = np.where(step > 0, (f[1 : d + 1] - f[d + 1 :]) / np.where(step > 0, step, 1.0),
                     0.0)
        if not np.isfinite(f[0]):
            return 1e30, np.zeros(d)
        return float(f[0]), np.where(np.isfinite(g), g, 0.0)

    return fun


def search_best_known(task: liftmj.Task, starts: int, log: Callable[[str], None]) -> dict:
    """Multi-start L-BFGS-B (+ a Powell refinement of the best); independent of the GA."""
    problem = Problem(task)
    lo, hi = problem.bounds[:, 0], problem.bounds[:, 1]
    fun = _fd_objective(problem, 1e-6 * np.maximum(hi - lo, 1e-12))
    rng = np.random.default_rng(12345)
    x0s = [problem.planner.initial_genes()] + [lo + (hi - lo) * rng.random(len(lo))
                                               for _ in range(starts - 1)]
    t0 = time.perf_counter()
    finals = []
    for i, x0 in enumerate(x0s):
        r = optimize.minimize(fun, x0, jac=True, method="L-BFGS-B",
                              bounds=optimize.Bounds(lo, hi),
                              options={"maxiter": 3000, "ftol": 1e-15, "gtol": 1e-10})
        finals.append((float(problem.cost(np.clip(r.x, lo, hi))), np.clip(r.x, lo, hi)))
        if (i + 1) % 10 == 0:
            log(f"  best-known search: {i + 1}/{len(x0s)} starts, best J "
                f"{min(f for f, _ in finals):.7f}")
    j_lbfgs, x_best = min(finals, key=lambda t: t[0])
    # Derivative-free refinement of the best point.
    r = optimize.minimize(lambda x: float(problem.cost(np.clip(x, lo, hi))), x_best,
                          method="Powell", bounds=optimize.Bounds(lo, hi),
                          options={"maxfev": 6000, "xtol": 1e-10, "ftol": 1e-15})
    x_pow = np.clip(r.x, lo, hi)
    j_pow = float(problem.cost(x_pow))
    j_best, x_best = (j_pow, x_pow) if j_pow < j_lbfgs else (j_lbfgs, x_best)
    values = np.array([f for f, _ in finals])
    return {
        "J": j_best,
        "genes": [float(g) for g in x_best],
        "method": f"L-BFGS-B (central differences, batched) from the initial genes + "
                  f"{starts - 1} uniform random starts, then Powell",
        "starts": starts,
        "hits": int(np.sum(values <= j_lbfgs * (1 + 1e-6))),
        "hits_1pct": int(np.sum(values <= j_best * (1 + GOAL_GAP))),
        "J_lbfgsb": j_lbfgs,
        "J_powell": j_pow,
        "evaluations": problem.evaluations,
        "wall_s": time.perf_counter() - t0,
        "liftmj": liftmj.__version__,
    }


def best_known(task: liftmj.Task, *, refresh: bool, quick: bool,
               log: Callable[[str], None]) -> dict:
    """The cached best-known optimum, or a new search (saved unless quick)."""
    key = cache_key(task)
    cache: dict = {}
    if os.path.exists(CACHE):
        with open(CACHE, encoding="utf-8") as f:
            cache = json.load(f)
    if not refresh and key in cache:
        return dict(cache[key], key=key, cached=True)
    log(f"searching the best-known optimum ({'quick, 6' if quick else '40'} starts)...")
    entry = search_best_known(task, 6 if quick else 40, log)
    if not quick:
        cache[key] = entry
        os.makedirs(os.path.dirname(CACHE), exist_ok=True)
        with open(CACHE, "w", encoding="utf-8") as f:
            json.dump(cache, f, indent=1)
    return dict(entry, key=key, cached=False)


# --------------------------------------------------------------------------------------------
# Optimiser table
# --------------------------------------------------------------------------------------------


def run_one(task: liftmj.Task, config: Config, seed: int, de_generations: int) -> dict:
    """One solve (or DE run): J, wall s of the whole call, evaluations."""
    t0 = time.perf_counter()
    if config.ga_config is not None:
        result = solve(task, seed=seed, ga_config=config.ga_config)
        wall = time.perf_counter() - t0
        return {"J": float(result.J), "wall_s": wall, "evaluations": int(result.run.evaluations),
                "stop": result.run.stop_reason}
    problem = Problem(task)
    popsize = 4  # 4 x 10 genes = 40 individuals, the GA's population
    out = optimize.differential_evolution(
        lambda x: problem.cost(x.T),  # vectorized: x is (d, S)
        problem.bounds, popsize=popsize, maxiter=de_generations, tol=0.0, atol=0.0,
        polish=config.de_polish, vectorized=True, updating="deferred", rng=seed,
        x0=problem.planner.initial_genes(), init="latinhypercube")
    wall = time.perf_counter() - t0
    return {"J": float(problem.cost(out.x)), "wall_s": wall,
            "evaluations": int(problem.evaluations), "stop": "maxiter"}


def bench_optimisers(task: liftmj.Task, seeds: list[int], jstar: float, quick: bool,
                     log: Callable[[str], None]) -> list[dict]:
    """Every configuration on every seed, interleaved by seed."""
    configs = configurations(quick)
    g_only = 40 if quick else GA_ONLY_GENERATIONS
    # Same evaluation budget as the GA-only runs: 40 (x0 included) + 40 per DE generation.
    de_generations = (40 + g_only * 38) // 40 - 1
    runs: dict[str, list[dict]] = {c.name: [] for c in configs}
    solve(task, seed=0, ga_config=ga.GAConfig.default(generations=2))  # warm-up
    for seed in seeds:
        for c in configs:
            r = run_one(task, c, seed, de_generations)
            r["seed"] = seed
            r["gap"] = r["J"] / jstar - 1.0
            runs[c.name].append(r)
            log(f"  seed {seed} {c.name:20s} J {r['J']:.6f} gap {100 * r['gap']:7.3f} % "
                f"wall {r['wall_s']:.2f} s evals {r['evaluations']}")
    table = []
    for c in configs:
        rs = runs[c.name]
        med_wall = statistics.median(r["wall_s"] for r in rs)
        worst = max(r["gap"] for r in rs)
        table.append({
            "config": c.name,
            "note": c.note,
            "settings": (dataclasses.asdict(c.ga_config) if c.ga_config is not None else
                         {"popsize": 4, "maxiter": de_generations, "polish": c.de_polish,
                          "vectorized": True, "updating": "deferred", "x0": "initial genes"}),
            "runs": rs,
            "median_wall_s": med_wall,
            "median_gap": statistics.median(r["gap"] for r in rs),
            "max_gap": worst,
            "median_evaluations": statistics.median(r["evaluations"] for r in rs),
            "wall_ok": med_wall <= GOAL_WALL_S,
            "gap_ok": worst <= GOAL_GAP,
        })
    return table


# --------------------------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------------------------


def _mark(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def print_report(report: dict) -> None:
    """The human-readable tables."""
    dyn, best, table = report["dynamics"], report["best_known"], report["optimisers"]
    print(f"liftmj {report['liftmj']}  mujoco {report['mujoco']}  cpus {report['cpus']}  "
          f"seeds {report['seeds']}{'  (quick)' if report['quick'] else ''}")
    print()
    print(f"Dynamics throughput, sample task: {dyn['states']} states, {dyn['rounds']} rounds "
          f"interleaved, medians (batch nthread={dyn['nthread']})")
    print(f"  naive Python loop of mj_inverse (model.xml) {dyn['naive_us']:7.3f} µs/sample")
    print(f"  production Problem.dynamics (batch)         {dyn['production_us']:7.3f} µs/sample")
    print(f"  production Problem.cost (the whole J)       {dyn['cost_us']:7.3f} µs/sample")
    print(f"  dynamics speed-up (median of round ratios)  {dyn['ratio']:7.2f} x   "
          f"(best-round ratio {dyn['ratio_best']:.2f} x)")
    print(f"  whole-cost speed-up (median)                {dyn['cost_ratio']:7.2f} x   "
          f"goal >= {GOAL_DYNAMICS_RATIO:g} x: {_mark(dyn['pass'])}")
    print(f"  max |production - naive| / max |naive|      {dyn['max_rel_diff']:.1e}")
    print()
    how = "cached" if best["cached"] else f"{best['wall_s']:.0f} s"
    print(f"Best-known optimum J* = {best['J']:.7f}  ({best['method']}; "
          f"{best['hits']}/{best['starts']} starts reached it, {best['hits_1pct']} within "
          f"{100 * GOAL_GAP:g} %; "
          f"{how}, key {best['key']})")
    print()
    print("Optimisers (J per seed; gap = J / J* - 1; wall = the whole solve() call)")
    header = f"  {'config':20s} {'seed':>4s} {'J':>10s} {'gap %':>8s} {'wall s':>7s} {'evals':>6s}"
    print(header)
    print("  " + "-" * (len(header) - 2))
    for row in table:
        for i, r in enumerate(row["runs"]):
            name = row["config"] if i == 0 else ""
            print(f"  {name:20s} {r['seed']:4d} {r['J']:10.6f} {100 * r['gap']:8.3f} "
                  f"{r['wall_s']:7.2f} {r['evaluations']:6d}")
        print(f"  {'':20s} {'med':>4s} {'':10s} {100 * row['median_gap']:8.3f} "
              f"{row['median_wall_s']:7.2f} {row['median_evaluations']:6.0f}   "
              f"max gap {100 * row['max_gap']:.3f} %")
    print()
    print(f"Summary (goals: median wall <= {GOAL_WALL_S:g} s, every seed within "
          f"{100 * GOAL_GAP:g} % of J*)")
    print(f"  {'config':20s} {'med wall s':>10s} {'med gap %':>10s} {'max gap %':>10s} "
          f"{'evals':>6s}  {'wall':4s} {'gap':4s}  note")
    for row in table:
        print(f"  {row['config']:20s} {row['median_wall_s']:10.2f} "
              f"{100 * row['median_gap']:10.3f} {100 * row['max_gap']:10.3f} "
              f"{row['median_evaluations']:6.0f}  {_mark(row['wall_ok'])} "
              f"{_mark(row['gap_ok'])}  {row['note']}")
    goals = report["goals"]
    print()
    print("Goals:")
    print(f"  default: median wall {goals['default_median_wall_s']:.2f} s <= {GOAL_WALL_S:g} s: "
          f"{_mark(goals['default_wall'])}; every seed within {100 * GOAL_GAP:g} % "
          f"(worst {100 * goals['default_max_gap']:.3f} %): {_mark(goals['default_gap'])}")
    print(f"  whole-cost speed-up {dyn['cost_ratio']:.2f} x >= {GOAL_DYNAMICS_RATIO:g} x: "
          f"{_mark(goals['dynamics'])}")
    best_row = goals["best_config"]
    print(f"  best configuration at about equal wall time (<= {EQUAL_WALL:g}x the default's): "
          f"{best_row or 'none'}")


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; exit status 0 when every goal holds, 1 otherwise."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=5, help="seeds 0..N-1 (default 5)")
    parser.add_argument("--quick", action="store_true",
                        help="fast smoke run: small budgets, 2 seeds, few rounds")
    parser.add_argument("--json", action="store_true", help="print JSON instead of tables")
    parser.add_argument("--refresh", action="store_true",
                        help="recompute the cached best-known optimum")
    args = parser.parse_args(argv)

    def log(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    task = liftmj.Task.sample()
    seeds = list(range(min(args.seeds, 2) if args.quick else args.seeds))
    log("dynamics throughput...")
    dyn = bench_dynamics(task, rounds=3 if args.quick else 15)
    best = best_known(task, refresh=args.refresh, quick=args.quick, log=log)
    log("optimisers...")
    table = bench_optimisers(task, seeds, best["J"], args.quick, log)
    default = table[0]
    meeting = [r for r in table if r["wall_ok"] and r["gap_ok"]]
    # Best at about equal wall time: among the configurations that meet both goals within
    # 1.2x the default's median wall time, the smallest median gap.
    equal = [r for r in meeting if r["median_wall_s"] <= EQUAL_WALL * default["median_wall_s"]]
    best_row = min(equal, key=lambda r: (r["median_gap"], r["median_wall_s"]), default=None)
    report = {
        "liftmj": liftmj.__version__,
        "mujoco": mujoco.__version__,
        "cpus": os.cpu_count(),
        "seeds": seeds,
        "quick": args.quick,
        "dynamics": dyn,
        "best_known": best,
        "optimisers": table,
        "goals": {
            "default_median_wall_s": default["median_wall_s"],
            "default_max_gap": default["max_gap"],
            "default_wall": default["wall_ok"],
            "default_gap": default["gap_ok"],
            "dynamics": dyn["pass"],
            "best_config": best_row["config"] if best_row else None,
        },
    }
    if args.json:
        json.dump(report, sys.stdout, indent=1, default=float)
        print()
    else:
        print_report(report)
    goals = report["goals"]
    ok = goals["default_wall"] and goals["default_gap"] and goals["dynamics"]
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
