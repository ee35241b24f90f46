#!/usr/bin/env python
"""Benchmark of a batch study: the 27-case male factorial of examples/lido_factorial.toml.

Runs the men's cases on the local process pool with video and plots off (as
`liftmj batch examples/lido_factorial.toml --no-video --no-plots` would), and prints the
total wall time, the per-case median and the goal (the whole factorial within 10 s on this
2-core machine). `--breakdown` also runs the cases one after another in this process on one
thread and says where their time goes: the solve, each forward replay, the assessment, the
writing. `--json` prints the figures as JSON.

Usage::

    python scripts/bench_batch.py [--workers N] [--breakdown] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from liftmj import batch, pipeline
from liftmj._threads import available_cpus
from liftmj.batch.plan import Case
from liftmj.pipeline import Outputs
from liftmj.progress import Step

PLAN = Path(__file__).resolve().parent.parent / "examples" / "lido_factorial.toml"
GOAL_S = 10.0  # issue 19: the 27 men's cases, 2 workers, no video
OUTPUTS = Outputs(video=False, plots=False)


class _Laps:
    """Adds the time since the previous lap to a phase's total."""

    def __init__(self, phases: tuple[str, ...]) -> None:
        self.seconds = dict.fromkeys(phases, 0.0)
        self.last = time.perf_counter()

    def __call__(self, phase: str) -> None:
        now = time.perf_counter()
        self.seconds[phase] += now - self.last
        self.last = now

    def replayed(self, step: Step) -> None:
        """A progress callback: a verify step's note names the replay just done."""
        if step.phase == "verify" and step.done > 0:
            self(step.note)


def breakdown(cases: tuple[Case, ...]) -> dict[str, float]:
    """Seconds each phase takes over the cases, run one after another on one thread."""
    laps = _Laps(("solve", "discrete", "continuous", "open_loop", "strength_limited",
                  "assess", "write"))
    with tempfile.TemporaryDirectory() as out:
        for i, case in enumerate(cases):
            assert case.task is not None
            laps.last = time.perf_counter()
            lift = pipeline.predict(case.task, seed=0, nthread=1)
            laps("solve")
            assessed = pipeline.analyse(lift, progress=laps.replayed)
            laps("assess")
            pipeline.write_outputs(assessed, Path(out) / f"case{i}", outputs=OUTPUTS)
            laps("write")
    return laps.seconds


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workers", type=int, default=available_cpus())
    parser.add_argument("--breakdown", action="store_true",
                        help="also time each phase of the cases in this process")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = parser.parse_args()
    plan = batch.Plan.from_toml(PLAN)
    men = batch.Plan(cases=tuple(c for c in plan.cases
                                 if c.task is not None and c.task.subject.gender == "male"))
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        summary = batch.run_plan(men, out, executor=batch.LocalExecutor(args.workers),
                                 outputs=OUTPUTS)
        wall = time.perf_counter() - start
    case_wall = [float(r["wall_s"]) for r in summary.rows if r["status"] == "ok"]
    figures = {
        "cases": len(men.cases),
        "ok": len(case_wall),
        "workers": args.workers,
        "wall_s": wall,
        "case_median_s": statistics.median(case_wall) if case_wall else None,
        "goal_s": GOAL_S,
        "pass": wall <= GOAL_S and len(case_wall) == len(men.cases),
        "load_average": os.getloadavg()[0],
    }
    if args.breakdown:
        figures["one_process_s"] = breakdown(men.cases)
    if args.json:
        json.dump(figures, sys.stdout, indent=2)
        print()
    else:
        print(f"male factorial: {figures['ok']}/{figures['cases']} cases ok on "
              f"{args.workers} workers")
        print(f"  total wall       {wall:7.1f} s   (goal <= {GOAL_S:.0f} s: "
              f"{'PASS' if figures['pass'] else 'FAIL'})")
        if case_wall:
            print(f"  per-case median  {figures['case_median_s']:7.2f} s")
        print(f"  load average     {figures['load_average']:7.2f} (machine is shared)")
        if args.breakdown:
            parts = figures["one_process_s"]
            total = sum(parts.values())
            print(f"one after another in one process, one thread: {total:.1f} s")
            for name, part in parts.items():
                print(f"  {name:18s} {part:7.2f} s  {100 * part / total:5.1f} %")
    return 0 if figures["pass"] else 1


if __name__ == "__main__":
    sys.exit(main())
