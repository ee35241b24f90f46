"""The optimiser's convergence, down to the lift's J: the GA generation by generation, then
each stage after it (the GA's polish, each finer level of a coarse-to-fine solve, each
penalty-continuation round) and the final J (`OptimiserRun.history` and `.levels`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.ticker import MaxNLocator

from liftmj.analysis.assess import AssessedLift
from liftmj.records import Level, OptimiserRun
from liftmj.views.figure import finish, grid, new_figure


def _positive(values: np.ndarray) -> np.ndarray:
    """Values drawable on a log axis (non-finite or non-positive ones left out)."""
    return np.where(np.isfinite(values) & (values > 0), values, np.nan)


def _grid(level: Level) -> str:
    """",\nN samples" of a level (unknown in results written before levels had them)."""
    return "" if level.samples is None else f",\n{level.samples} samples"


def convergence_stages(run: OptimiserRun) -> list[tuple[str, float, int, str]]:
    """After the GA: (label, J, evaluations it used, colour) of its polish (the GA's level
    done), each finer level and continuation round, and the final J."""
    first = run.levels[0]
    stages = [(f"GA's best polished\n({run.config.polish or 'no polish'}, basis "
               f"{first.basis_size}{_grid(first)})", first.J,
               first.evaluations - run.history[-1].evaluations, "tab:orange")]
    for level in run.levels[1:]:
        raised = [f"{name} x{scale:g}" for name, scale in (("penalties", level.penalty_scale),
                                                           ("strength", level.strength_scale))
                  if scale != 1.0]
        label = ("continuation\n" + "\n".join(raised) if raised
                 else f"level\nbasis {level.basis_size}{_grid(level)}")
        stages.append((label, level.J, level.evaluations, "tab:red" if raised else "tab:green"))
    stages.append(("final J", run.J, 0, "k"))
    return stages


def plot_convergence(assessed: AssessedLift, path: Path) -> None:
    """The whole solve down to the final J: the GA's best and mean J per generation (top),
    then J after each stage (bottom): the GA's best, its polish, each finer level of a
    coarse-to-fine solve, each penalty-continuation round, and the final J.

    Each stage's J is on its own basis and samples, a continuation round's under its raised
    penalty weights; the final J is the lift's, at the task's samples and weights.
    """
    run = assessed.lift.run
    if run is None:
        raise ValueError("a measured lift has no optimiser run to plot")
    gens = run.history
    index = np.array([g.index for g in gens])
    fig = new_figure(10.0, 8.0)
    top, bottom = fig.subplots(2, 1, height_ratios=(3, 2))
    for field, color, width in (("mean", "0.5", 1.2), ("best", "tab:blue", 2.0)):
        values = np.array([getattr(g, field) for g in gens], dtype=float)
        top.plot(index, _positive(values), marker=".", color=color, lw=width, label=f"{field} J")
    top.set_yscale("log")
    top.set_xlabel("GA generation")
    top.xaxis.set_major_locator(MaxNLocator(integer=True))
    top.set_ylabel("cost J")
    grid(top)
    top.legend(loc="upper right")
    top.set_title(f"GA: {len(gens) - 1} generations, stopped by {run.stop_reason}", loc="left",
                  fontsize=10)
    stages = convergence_stages(run)
    js = _positive(np.array([j for _, j, _, _ in stages], dtype=float))
    x = np.arange(len(stages))
    bottom.plot(x, js, color="0.5", lw=1.0, zorder=1)
    bottom.scatter(x, js, c=[c for *_, c in stages], s=60, zorder=2)
    for i, (_, j, used, _) in enumerate(stages):
        bottom.annotate(f"{j:.5g}" + (f"\n{used} ev." if used else ""), (x[i], js[i]),
                        textcoords="offset points", xytext=(0, 8), ha="center", fontsize=8)
    finite = js[np.isfinite(js)]
    if finite.size and finite.max() > 20.0 * finite.min():
        bottom.set_yscale("log")
    bottom.margins(x=0.05, y=0.35)  # room for the labels above the points
    bottom.set_xticks(x, [label for label, *_ in stages], fontsize=8)
    bottom.set_xlim(-0.5, len(stages) - 0.5)
    bottom.set_ylabel("cost J")
    grid(bottom)
    bottom.set_title("after the GA: J of each stage on its own samples (continuation: under "
                     "raised weights); final: the task's", loc="left", fontsize=10)
    top.set_title(f"{run.evaluations} evaluations in {run.wall_s:.2f} s", loc="right",
                  fontsize=9, color="0.3")
    finish(fig, assessed.lift, "Convergence: GA, polish, levels and continuation", path)
