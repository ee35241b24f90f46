"""Trajectory-basis study: J against free parameters per joint, with solve times.

For the sample task's two objectives (`moment`: ∫ Σ M² dt with joint-range penalties only;
`mur`: the paper's ∫ Σ (M/S)² dt with all penalties), each basis family (`poly`: 2, 4, 6, 8
genes per joint; `bspline`: 4, 8, 16, 32) and end accelerations fixed (the paper) or free,
this runs `liftmj.solve` over a few seeds in two ways:

- *direct* (poly only): the GA (`GAConfig.default()`, with its least-squares polish, on a
  coarse grid, then least squares on the task's grid) on the task's basis itself,
  `solve(task, sizes=(n,))` — what the paper's method does with more genes;
- *coarse to fine*: `solve(task)`, the default, which for more than 4 genes per joint runs
  the GA on a coarser basis of the same family and polishes each finer level by least
  squares with the cost's Jacobian (`liftmj.optimise.solve.levels`).

J is evaluated on the report grid (200 samples per second) for every row, so bases with
more samples are not favoured; a bspline task samples its cost at 4 instants per gene and
joint (at least the default 60 intervals).

    python scripts/basis_study.py                  # table
    python scripts/basis_study.py --json out.json  # and the rows as JSON
"""

from __future__ import annotations

import argparse
import json
import statistics
from typing import Any

from liftmj.optimise.solve import solve
from liftmj.records import Lift
from liftmj.task import Penalties, Task

SIZES = {"poly": (2, 4, 6, 8), "bspline": (4, 8, 16, 32)}
#: Cost samples per gene and joint of a bspline task (its knot spans need two at least).
SAMPLES_PER_GENE = 4


def moment_task() -> Task:
    """The sample task with the pure-moment objective and joint-range penalties only: the
    problem OpenSim Moco solves in `bench_peers.py` (no strength, balance, box or floor)."""
    return Task.sample().replace(
        objective="moment",
        penalties=Penalties(strength=0.0, balance=0.0, penetration=0.0, floor=0.0))


def objective_task(objective: str) -> Task:
    """The study's task for an objective (`moment` as above; `mur` the paper's sample)."""
    return moment_task() if objective == "moment" else Task.sample()


def basis_task(objective: str, basis: str, size: int, free: bool) -> Task:
    """The study's task of one basis."""
    task = objective_task(objective)
    samples = task.samples if basis == "poly" else max(task.samples, SAMPLES_PER_GENE * size)
    return task.replace(basis=basis, basis_size=size, free_end_acceleration=free,
                        samples=samples)


def summarise(results: list[Lift]) -> dict[str, float]:
    """Median and best report-grid J and median wall time of a set of seeds."""
    js = [r.report.J for r in results]
    return {"J_median": statistics.median(js), "J_best": min(js),
            "wall_s": statistics.median(r.run.wall_s for r in results)}


def run_case(task: Task, seeds: int) -> dict[str, Any]:
    """Solves over seeds, direct (poly) and coarse to fine; one table row."""
    row: dict[str, Any] = {
        "objective": task.objective, "basis": task.basis, "basis_size": task.basis_size,
        "end_acceleration": "free" if task.free_end_acceleration else "fixed",
        "genes": 5 * task.basis_size, "samples": task.samples,
    }
    fine = [solve(task, seed=s) for s in range(seeds)]
    # The coarse-to-fine sizes (a penalty-continuation round repeats the last size).
    sizes = sorted({lv.basis_size for lv in fine[0].run.levels})
    row["coarse_to_fine"] = summarise(fine) | {"levels": sizes}
    if task.basis == "poly":
        direct = fine if len(sizes) == 1 else [
            solve(task, seed=s, sizes=(task.basis_size,)) for s in range(seeds)]
        row["direct"] = summarise(direct)
    return row


def study(objectives: tuple[str, ...], seeds: int) -> list[dict[str, Any]]:
    """All rows of the study."""
    rows: list[dict[str, Any]] = []
    for objective in objectives:
        for basis, sizes in SIZES.items():
            for free in (False, True):
                for n in sizes:
                    rows.append(run_case(basis_task(objective, basis, n, free), seeds))
                    print_row(rows[-1], rows)
    return rows


def print_row(row: dict[str, Any], rows: list[dict[str, Any]]) -> None:
    """One table line; J relative to the paper's basis (poly, n = 2, fixed) of that objective."""
    if len(rows) == 1 or rows[-2]["objective"] != row["objective"]:
        print(f"\nobjective {row['objective']}: J on the report grid (median over seeds); "
              "ratios to the paper's poly7")
        print(f"{'basis':>8} {'n':>3} {'end acc':>7} {'k':>4} {'J direct':>11} {'s':>6} "
              f"{'J c2f':>11} {'s':>6} {'dir/p7':>7} {'c2f/p7':>7}")
    paper = next(r for r in rows if r["objective"] == row["objective"] and r["basis"] == "poly"
                 and r["basis_size"] == 2 and r["end_acceleration"] == "fixed")
    p7 = paper["coarse_to_fine"]["J_median"]
    fine = row["coarse_to_fine"]
    direct = row.get("direct")
    d_j = f"{direct['J_median']:>11.5g} {direct['wall_s']:>6.2f}" if direct else f"{'':>18}"
    d_r = f"{direct['J_median'] / p7:>7.3f}" if direct else f"{'':>7}"
    print(f"{row['basis']:>8} {row['basis_size']:>3} {row['end_acceleration']:>7} "
          f"{row['samples']:>4} {d_j} {fine['J_median']:>11.5g} {fine['wall_s']:>6.2f} "
          f"{d_r} {fine['J_median'] / p7:>7.3f}", flush=True)


def main(argv: list[str] | None = None) -> None:
    """Command line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--objective", choices=("moment", "mur", "both"), default="both")
    parser.add_argument("--seeds", type=int, default=3, help="seeds per case (default 3)")
    parser.add_argument("--json", metavar="PATH", help="also write the rows as JSON")
    args = parser.parse_args(argv)
    objectives = ("moment", "mur") if args.objective == "both" else (args.objective,)
    rows = study(objectives, args.seeds)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
