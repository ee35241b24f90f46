#!/usr/bin/env python
"""The compressed least squares of rich bases against scipy's own path, in one run.

From `liftmj.optimise.ga.polish.COMPRESS_GENES` genes on, `ga.least_squares` hands scipy's
trust region the problem compressed to d + 1 residuals (`polish.compress`). For each solve
below this runs `liftmj.solve` seed by seed twice, interleaved, so both see the same machine:
as shipped, and with the threshold set above every gene count (scipy's own path, the
baseline). It prints the median wall and CPU seconds and their ratio, and each way's median
report-grid J: the two ways take the same steps up to rounding, but a least-squares level
that runs to its iteration budget (these do) ends where its rounding took it.

    python scripts/bench_lsq.py [--seeds 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from typing import Any

from basis_study import basis_task

from liftmj.optimise.ga import polish
from liftmj.optimise.solve import solve
from liftmj.task import Task

#: The solves: name -> task (`basis_study.basis_task`: objective, basis, size, free ends).
SOLVES: dict[str, Task] = {
    "MUR, bspline n=32 free": basis_task("mur", "bspline", 32, True),
    "MUR, bspline n=24 free": basis_task("mur", "bspline", 24, True),
    "pure moment, bspline n=32 free": basis_task("moment", "bspline", 32, True),
}
#: A threshold no problem reaches: scipy's own path everywhere.
NEVER = 1 << 62


def run(seeds: int) -> dict[str, dict[str, Any]]:
    """Per solve and way (compressed / scipy): the medians of wall and CPU seconds and J, and
    under ``seeds`` each seed's."""
    shipped = polish.COMPRESS_GENES
    out: dict[str, dict[str, Any]] = {}
    for name, task in SOLVES.items():
        ways: dict[str, dict[str, list[float]]] = {
            way: {"wall_s": [], "cpu_s": [], "J": []} for way in ("compressed", "scipy")}
        for seed in range(seeds):
            for way, threshold in (("compressed", shipped), ("scipy", NEVER)):
                polish.COMPRESS_GENES = threshold
                try:
                    cpu, wall = time.process_time(), time.perf_counter()
                    lift = solve(task, seed=seed)
                    ways[way]["wall_s"].append(time.perf_counter() - wall)
                    ways[way]["cpu_s"].append(time.process_time() - cpu)
                    ways[way]["J"].append(lift.report.J)
                finally:
                    polish.COMPRESS_GENES = shipped
        out[name] = {way: {key: statistics.median(v) for key, v in runs.items()}
                     | {"seeds": runs} for way, runs in ways.items()}
    return out


def main(argv: list[str] | None = None) -> None:
    """Print the table (or JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=3, help="seeds per solve (default 3)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = parser.parse_args(argv)
    load = os.getloadavg()[0]
    results = run(args.seeds)
    if args.json:
        print(json.dumps({"seeds": args.seeds, "load_average": load,
                          "compress_genes": polish.COMPRESS_GENES, "solves": results},
                         indent=2))
        return
    print(f"medians over {args.seeds} seeds; load average {load:.2f} before the run")
    print(f"{'solve':32s} {'wall s':>15s} {'ratio':>6s} {'CPU s':>15s} {'ratio':>6s} "
          f"{'J compressed':>13s} {'J scipy':>13s}")
    for name, ways in results.items():
        c, s = ways["compressed"], ways["scipy"]
        print(f"{name:32s} {c['wall_s']:7.2f} {s['wall_s']:7.2f} {s['wall_s'] / c['wall_s']:6.2f}"
              f" {c['cpu_s']:7.2f} {s['cpu_s']:7.2f} {s['cpu_s'] / c['cpu_s']:6.2f} "
              f"{c['J']:13.6g} {s['J']:13.6g}")


if __name__ == "__main__":
    main()
