"""Progress of long work: what the library reports, never how it is shown.

Every function that takes a while (`liftmj.optimise.solve.solve`, `liftmj.pipeline.run` and
its stages, `liftmj.batch.run_plan`) takes ``progress: ProgressCallback | None`` and calls it
with a `Step` as the work goes on: each GA generation, each evaluation of the polish, of a
refinement level and of a continuation round, the final J, each forward replay, plot and
video frame, each finished batch case. The caller decides how to show it: the command line
and `liftmj.run` draw `liftmj.views.progress.Bars` (tqdm, in a terminal or a notebook); a
test collects the steps in a list. Below the facade (`liftmj.run`, `liftmj.write`, the
command line) the library prints nothing.

A phase is one stretch of work whose steps count up (`done` of `total`); a step of another
phase starts a new one. The phases, in the order a lift goes through them:

- ``GA``: generations of the genetic algorithm on the first (coarsest) level; J is the
  population's best, on that level's basis and samples.
- ``polish``: the GA's local polish of its best; J is the best found, same level.
- ``level i/n``: a finer basis or grid (`liftmj.optimise.solve.stages`), polished by least
  squares; J on that level's samples.
- ``finish``: the quasi-Newton finish of the last level (`GAConfig.finish_iterations`, when
  set); J on the task's samples.
- ``continuation i``: a round of raised penalty weights (`note` says which); J under the
  raised weights.
- ``solved``: one step with the final J, at the task's samples and weights: the J that
  results.json and the summary report.
- ``verify``: the forward replays; ``plots``: the figures; ``video``: the frames;
  ``stroboscope``: the rendered stroboscope.
- ``cases``: a batch's cases (step 0 when it starts).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable


@dataclasses.dataclass(frozen=True)
class Step:
    """One report of long work.

    Attributes:
        phase: What is being done (see the module docstring); a new phase starts a new bar.
        done: Units done so far in this phase (>= 0).
        total: Units in all, or None when the work stops on its own (a polish that
            converges); then `done` only counts.
        unit: What one unit is: ``generation``, ``evaluation``, ``replay``, ``plot``,
            ``frame``, ``case``.
        J: The best cost so far in this phase, if the phase has one.
        note: A few words on the phase (the basis of a level, the weights of a round, the
            name of the last case).
    """

    phase: str
    done: int
    total: int | None = None
    unit: str = ""
    J: float | None = None
    note: str = ""

    def __post_init__(self) -> None:
        if not self.phase:
            raise ValueError("a progress step needs a phase")
        if self.done < 0 or (self.total is not None and self.total < 0):
            raise ValueError(f"progress step {self.phase!r}: done = {self.done} and total = "
                             f"{self.total} must be >= 0")


#: What long work calls with each `Step`.
ProgressCallback = Callable[[Step], None]


def report(progress: ProgressCallback | None, phase: str, done: int, total: int | None = None,
           *, unit: str = "", J: float | None = None, note: str = "") -> None:
    """Call `progress` with a `Step` of these values, if there is a callback."""
    if progress is not None:
        progress(Step(phase, done, total, unit, J, note))


def counter(progress: ProgressCallback | None, phase: str, total: int | None = None, *,
            unit: str = "", note: str = "") -> Callable[[int, float], None] | None:
    """A callback ``tell(done, J)`` that reports steps of one phase (None without
    `progress`): the form the GA and its polishes call."""
    if progress is None:
        return None
    callback = progress

    def tell(done: int, J: float) -> None:
        callback(Step(phase, done, total, unit, J, note))

    return tell
