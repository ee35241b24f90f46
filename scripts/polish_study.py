"""The GA and polish budget: shipped default against cheaper candidates, on the paper's sample
and on the heaviest lifts of the factorial study.

Candidates (`CANDIDATES`, more as ``name=generations,polish,rows`` on the command line) run
`liftmj.solve` (levels and penalty-continuation rounds included) interleaved with the default,
case by case and seed by seed, so that each sees the same machine load:

- the paper's sample lift, seeds 0-4: median wall time and the worst gap of the final J to
  the best-known J* (`tests/test_solve.py: POLY7_BEST_J`); goal every seed within 0.1 % at a
  median of at most 0.4 s;
- the men's 20.5 kg cases of `examples/lido_factorial.toml`, seeds 0-2 (9 cases x 3 seeds;
  most exceed the subject's strength, so J is dominated by the cubic penalties, and several
  local minima exist): how often each candidate's J is higher or lower than the reference's on
  the same case and seed by more than MARGIN, and the worst ratio of its median J over the
  seeds of a case to the reference's (seeds of one configuration already end in minima a
  few per cent apart); goal: never higher.

The reference is this run's default, or with ``--against OLD.json`` the default of an
earlier run's JSON (e.g. of a previous commit: "today's default"), matched case by case and
seed by seed. One thread per solve for the factorial (as a batch worker runs it), the
default threads for the sample (as `liftmj lift` runs it).

    python scripts/polish_study.py [--json] [--against OLD.json] [name=generations,polish,rows ...]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from typing import Any

from validation_study import PLAN, plan_jobs

from liftmj.optimise import ga
from liftmj.optimise.solve import solve
from liftmj.task import Gender, Task

#: Relative J difference counted as "higher" / "lower".
MARGIN = 1e-3
#: The sample's best-known J* (tests/test_solve.py: POLY7_BEST_J).
SAMPLE_BEST_J = 1.51243
SAMPLE_SEEDS = (0, 1, 2, 3, 4)
FACTORIAL_SEEDS = (0, 1, 2)
GOAL_WALL_S, GOAL_GAP = 0.4, 1e-3

CANDIDATES: dict[str, ga.GAConfig] = {
    "default": ga.GAConfig.default(),
    "30 gen": ga.GAConfig.default(generations=30),
    # The previous default's polish, here on the GA's coarse grid (as every polish now).
    "l-bfgs-b 2100": ga.GAConfig.default(polish="l-bfgs-b", polish_evaluations=2100),
}


def parse_candidate(text: str) -> tuple[str, ga.GAConfig]:
    """``name=generations,polish,rows`` -> (name, the default GA with those settings)."""
    name, _, spec = text.partition("=")
    try:
        generations, polish, rows = spec.split(",")
        return name, ga.GAConfig.default(generations=int(generations), polish=polish,
                                         polish_evaluations=int(rows))
    except ValueError as e:
        raise SystemExit(f"candidate {text!r}: expected name=generations,polish,rows "
                         f"({e})") from None


def heavy_cases() -> list[tuple[Task, str]]:
    """The men's 20.5 kg cases of the factorial plan, (task, case name)."""
    return [(task, meta["case"]) for task, meta in plan_jobs(PLAN)
            if task.subject.gender is Gender.MALE and task.load.mass_kg >= 20.0]


def _solve(task: Task, seed: int, config: ga.GAConfig, nthread: int | None
           ) -> tuple[float, float]:
    clock = time.perf_counter()
    lift = solve(task, seed=seed, ga_config=config, nthread=nthread)
    return lift.J, time.perf_counter() - clock


def study(configs: dict[str, ga.GAConfig], log: Any) -> dict[str, list[dict[str, Any]]]:
    """Every configuration on the sample and the heavy cases, interleaved per run: the
    runs of each configuration (case, seed, J, wall_s)."""
    sample = Task.sample()
    for config in configs.values():  # compile and warm up outside the timing
        solve(sample, seed=0, ga_config=config)
    runs: dict[str, list[dict[str, Any]]] = {name: [] for name in configs}
    jobs = [("sample", sample, seed, None) for seed in SAMPLE_SEEDS]
    jobs += [(case, task, seed, 1) for task, case in heavy_cases() for seed in FACTORIAL_SEEDS]
    for case, task, seed, nthread in jobs:
        got = {name: _solve(task, seed, cfg, nthread) for name, cfg in configs.items()}
        for name, (j, wall) in got.items():
            runs[name].append({"case": case, "seed": seed, "J": j, "wall_s": wall})
        log(f"{case} seed {seed}: " + ", ".join(f"{name} J {j:.6g} ({wall:.2f} s)"
                                                for name, (j, wall) in got.items()))
    return runs


def summarise(runs: dict[str, list[dict[str, Any]]], reference: list[dict[str, Any]]
              ) -> dict[str, dict[str, Any]]:
    """Each configuration's figures against the reference runs (same cases and seeds)."""
    ref = {(r["case"], r["seed"]): r["J"] for r in reference}
    summary = {}
    for name, rows in runs.items():
        samples = [r for r in rows if r["case"] == "sample"]
        heavy = [r for r in rows if r["case"] != "sample"]
        ratios = [r["J"] / ref[r["case"], r["seed"]] for r in heavy]
        cases = sorted({r["case"] for r in heavy})
        medians = [statistics.median(r["J"] for r in heavy if r["case"] == c)
                   / statistics.median(ref[c, r["seed"]] for r in heavy if r["case"] == c)
                   for c in cases]
        worst_gap = max(r["J"] / SAMPLE_BEST_J - 1 for r in samples)
        wall = statistics.median(r["wall_s"] for r in samples)
        summary[name] = {
            "sample_median_wall_s": wall, "sample_worst_gap": worst_gap,
            "sample_goal_met": wall <= GOAL_WALL_S and worst_gap <= GOAL_GAP,
            "heavy_runs": len(ratios), "heavy_higher": sum(q > 1 + MARGIN for q in ratios),
            "heavy_lower": sum(q < 1 - MARGIN for q in ratios),
            "heavy_worst_ratio": max(ratios), "heavy_best_ratio": min(ratios),
            "heavy_worst_case_median_ratio": max(medians),
            "heavy_wall_s": sum(r["wall_s"] for r in heavy),
        }
    return summary


def main(argv: list[str] | None = None) -> None:
    """Print the runs and the summary table (or JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("extra", nargs="*", help="more candidates: name=generations,polish,rows")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--against", metavar="OLD.json",
                        help="compare with the default of an earlier run's JSON output")
    args = parser.parse_args(argv)
    configs = dict(CANDIDATES)
    configs.update(parse_candidate(text) for text in args.extra)
    reference_name = "this run's default"
    if args.against:
        with open(args.against, encoding="utf-8") as f:
            reference = json.load(f)["runs"]["default"]
        reference_name = f"the default of {args.against}"
        have = {(r["case"], r["seed"]) for r in reference}
        wanted = [(case, s) for _, case in heavy_cases() for s in FACTORIAL_SEEDS]
        missing = [job for job in wanted if job not in have]
        if missing:  # before the study's minutes of work, not after
            raise SystemExit(f"{args.against}: no default run of {missing[0]} (and "
                             f"{len(missing) - 1} more); run the study there first")
    load_before = os.getloadavg()

    def log(message: str) -> None:
        print(message, file=sys.stderr if args.json else sys.stdout, flush=True)

    runs = study(configs, log)
    if not args.against:
        reference = runs["default"]
    out = {"runs": runs, "reference": reference_name, "summary": summarise(runs, reference),
           "load_average": {"before": load_before, "after": os.getloadavg()}}
    if args.json:
        print(json.dumps(out, indent=2))
        return
    print(f"\nload average before {load_before[0]:.2f}, after {os.getloadavg()[0]:.2f}; "
          f"heavy runs against {reference_name}")
    print("| configuration | sample median wall (s) | sample worst gap to J* | sample goal "
          "| heavy: higher / lower (of runs) | worst / best ratio | worst case-median ratio "
          "| heavy wall (s) |")
    print("|---|---|---|---|---|---|---|---|")
    for name, s in out["summary"].items():
        print(f"| {name} | {s['sample_median_wall_s']:.2f} | {100 * s['sample_worst_gap']:.3f} % "
              f"| {'met' if s['sample_goal_met'] else 'not met'} "
              f"| {s['heavy_higher']} / {s['heavy_lower']} (of {s['heavy_runs']}) "
              f"| {s['heavy_worst_ratio']:.4f} / {s['heavy_best_ratio']:.4f} "
              f"| {s['heavy_worst_case_median_ratio']:.4f} | {s['heavy_wall_s']:.1f} |")


if __name__ == "__main__":
    main()
