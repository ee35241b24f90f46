"""Trajectory-basis study: J against free parameters per joint, with solve times.

For the sample task's two objectives (`moment`: ∫ Σ M² dt with joint-range penalties only;
`mur`: the paper's ∫ Σ (M/S)² dt with all penalties), each basis size n and end
accelerations fixed (the paper) or free, this runs liftmj's solver (`liftmj.solve`, the GA
with `GAConfig.default()`) and then, as a reference for what the basis itself allows, a
bounded Gauss-Newton refinement of the GA's best (`refine`: scipy's trust-region
least squares on the residuals whose squares sum to J, Jacobian by batched central
differences). The GA's J against the refined J separates the optimiser's shortfall from
the basis's restriction.

    python scripts/basis_study.py                  # table
    python scripts/basis_study.py --json out.json  # and the rows as JSON
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import time
from typing import Any

import numpy as np
from scipy import optimize

from liftmj import ga
from liftmj.cost import CONSTRAINTS, Problem
from liftmj.solve import solve
from liftmj.task import Penalties, Task

SIZES = (2, 4, 6, 8)


def moment_task() -> Task:
    """The sample task with the pure-moment objective and joint-range penalties only."""
    return Task.sample().replace(
        objective="moment", penalties=Penalties(strength=0.0, balance=0.0, penetration=0.0))


def objective_task(objective: str) -> Task:
    """The study's task for an objective (`moment` as above; `mur` the paper's sample)."""
    return moment_task() if objective == "moment" else Task.sample()


def residuals(problem: Problem, genes: np.ndarray) -> np.ndarray:
    """(n, m) residuals r with Σ r² = J for a population (n, n_genes) of gene vectors.

    Uses the Problem's internals (the same kinetics, strength, violations and trapezoid
    weights as `Problem.cost`), so the sum of squares is J to rounding.
    """
    kin = problem.planner.sample(genes)
    k = problem._kinetics(kin)
    strength = problem.strength(kin.angle, kin.velocity, k.moment)
    mur = np.abs(k.moment) / strength
    root_w = np.sqrt(problem._weights)[:, None]
    effort = k.moment if problem.task.objective == "moment" else mur
    parts = [(root_w * effort).reshape(len(genes), -1)]
    weights = dataclasses.asdict(problem.task.penalties)
    viol = problem._violations(kin, k, mur)
    for name in CONSTRAINTS:
        if weights[name] > 0:
            parts.append((np.sqrt(weights[name]) * root_w * viol[name] ** 1.5).reshape(
                len(genes), -1))
    return np.concatenate(parts, axis=1)


def refine(problem: Problem, genes: np.ndarray, *, step: float = 1e-6,
           max_evaluations: int = 300) -> tuple[np.ndarray, float]:
    """Bounded least-squares refinement of genes; returns (genes, J)."""
    lo, hi = problem.bounds.T
    x0 = np.clip(np.asarray(genes, dtype=float), lo, hi)
    eye = np.eye(len(x0)) * step

    def jacobian(x: np.ndarray) -> np.ndarray:
        r = residuals(problem, np.vstack([x + eye, x - eye]))
        return ((r[: len(x)] - r[len(x):]) / (2.0 * step)).T

    out = optimize.least_squares(
        lambda x: residuals(problem, x[None])[0], x0, jac=jacobian, bounds=(lo, hi),
        method="trf", x_scale="jac", ftol=1e-10, xtol=1e-10, gtol=1e-10,
        max_nfev=max_evaluations)
    j_new = float(problem.cost(out.x))
    j_old = float(problem.cost(x0))
    return (out.x, j_new) if j_new < j_old else (x0, j_old)


def run_case(task: Task, seeds: int, config: ga.GAConfig) -> dict[str, Any]:
    """GA solves over seeds, then the refinement of the best; one table row."""
    results = [solve(task, seed=s, ga_config=config) for s in range(seeds)]
    best = min(results, key=lambda r: r.J)
    problem = Problem(task)
    start = time.perf_counter()
    genes, j_ref = refine(problem, best.genes)
    refine_s = time.perf_counter() - start
    return {
        "objective": task.objective,
        "basis_size": task.basis_size,
        "end_acceleration": "free" if task.free_end_acceleration else "fixed",
        "genes": problem.n_genes,
        "J_ga_median": statistics.median(r.J for r in results),
        "J_ga_best": best.J,
        "wall_ga_s": statistics.median(r.wall_s for r in results),
        "evaluations_ga": best.evaluations,
        "J_refined": j_ref,
        "wall_refine_s": refine_s,
        "genes_refined": genes.tolist(),
    }


def study(objectives: tuple[str, ...], sizes: tuple[int, ...], seeds: int) -> list[dict]:
    """All rows of the study."""
    config = ga.GAConfig.default()
    rows = []
    for objective in objectives:
        for free in (False, True):
            for n in sizes:
                task = objective_task(objective).replace(basis_size=n,
                                                         free_end_acceleration=free)
                rows.append(run_case(task, seeds, config))
                print_row(rows[-1], rows)
    return rows


def print_row(row: dict[str, Any], rows: list[dict[str, Any]]) -> None:
    """One table line; J relative to the paper's basis (n = 2, fixed) of that objective."""
    if len(rows) == 1 or rows[-2]["objective"] != row["objective"]:
        print(f"\nobjective {row['objective']}:  J (GA median / best of seeds), J refined; "
              "ratios to the paper's poly7 refined J")
        print(f"{'n':>3} {'end acc':>7} {'genes':>5} {'J GA med':>11} {'J GA best':>11} "
              f"{'GA s':>6} {'J refined':>11} {'ref s':>6} {'GA/p7':>6} {'ref/p7':>6}")
    paper = next(r for r in rows if r["objective"] == row["objective"]
                 and r["basis_size"] == 2 and r["end_acceleration"] == "fixed")
    p7 = paper["J_refined"]
    print(f"{row['basis_size']:>3} {row['end_acceleration']:>7} {row['genes']:>5} "
          f"{row['J_ga_median']:>11.5g} {row['J_ga_best']:>11.5g} {row['wall_ga_s']:>6.2f} "
          f"{row['J_refined']:>11.5g} {row['wall_refine_s']:>6.2f} "
          f"{row['J_ga_best'] / p7:>6.3f} {row['J_refined'] / p7:>6.3f}", flush=True)


def main(argv: list[str] | None = None) -> None:
    """Command line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--objective", choices=("moment", "mur", "both"), default="both")
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    parser.add_argument("--seeds", type=int, default=3, help="GA seeds per case (default 3)")
    parser.add_argument("--json", metavar="PATH", help="also write the rows as JSON")
    args = parser.parse_args(argv)
    objectives = ("moment", "mur") if args.objective == "both" else (args.objective,)
    print(f"GA: {ga.GAConfig.default()}")
    rows = study(objectives, tuple(args.sizes), args.seeds)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
