"""One lift end to end: solve, verify, assess, and write every output, atomically.

`run(task, out_dir)` is what `liftmj lift` and each case of `liftmj batch` do: `predict`
(`solve`, with the sample's postures fitted to the task), then `write_outputs`, which
verifies and assesses the lift (`analyse`) and writes the result files
(`liftmj.io.results`), the plots and the video (`liftmj.views`); each stage reports its
progress to an optional `liftmj.progress.ProgressCallback`. Files are written to a
temporary sibling folder that is renamed onto `out_dir` only when complete, so an
interrupted run never leaves a half-written result. `rerender` and `replot` work on a saved
folder (`liftmj.reverify` recomputes and compares one); `measure_and_predict` and
`write_comparison` compare a measured lift with a prediction.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from liftmj._check import whole
from liftmj._warnings import captured_warnings
from liftmj.analysis import verify
from liftmj.analysis.assess import AssessedLift, assess
from liftmj.analysis.compare import Comparison, compare
from liftmj.body import Body
from liftmj.body.mjcf import paper_to_qpos
from liftmj.body.posture import fit_sample_postures
from liftmj.io import outdir, results
from liftmj.motion.trajectory import Planner
from liftmj.optimise.ga import GAConfig
from liftmj.optimise.solve import solve
from liftmj.progress import ProgressCallback, report
from liftmj.records import Lift, RenderInfo, Source
from liftmj.task import Task
from liftmj.views import render
from liftmj.views.formats import FigureFormat, figure_format

Log = Callable[[str], None]

#: Frames per second a video may have.
FPS_BOUNDS = (1, 240)


@dataclasses.dataclass(frozen=True)
class Outputs:
    """Which outputs to write besides the result files.

    Attributes:
        video: Render `lift.mp4` and `stroboscope.png`.
        fps: Video frame rate (frames per second of lift; real time).
        size: Video size (width, height), pixels (both even).
        plots: Write the plots.
        strength_limited: Also run the strength-limited forward replay.
        figure_format: The plots' file format: png, svg or pdf.
    """

    video: bool = True
    fps: int = 30
    size: tuple[int, int] = (1280, 720)
    plots: bool = True
    strength_limited: bool = True
    figure_format: FigureFormat = FigureFormat.PNG

    def __post_init__(self) -> None:
        whole("fps", self.fps, FPS_BOUNDS)
        object.__setattr__(self, "size", render.check_size(self.size, even=True))
        object.__setattr__(self, "figure_format",
                           figure_format(self.figure_format, "figure_format"))


class RunFailedError(RuntimeError):
    """A run that cannot give a result (e.g. no finite cost): a failed run, not bad input."""


def render_outputs(out_dir: Path, motion: tuple[np.ndarray, np.ndarray], body: Body, *,
                   fps: int, size: tuple[int, int], log: Log,
                   progress: ProgressCallback | None = None) -> RenderInfo:
    """Render `lift.mp4` and `stroboscope.png` of a motion; never raises for missing GL.

    Args:
        out_dir: The folder.
        motion: (time (n,) s, qpos (n, 5) rad) of the motion to draw.
        body: Its body (the model drawn).
        fps: Frame rate.
        size: Frame size (width, height), pixels.
        log: Receives one-line notes (why no video was drawn).
        progress: Told of each frame (phase ``video``) and of the stroboscope.

    Returns:
        What was drawn, or why nothing was.
    """
    time_s, qpos = motion
    model = body.model
    try:
        t_frames, frames = render.resample(time_s, qpos, fps)
        trace = render.load_path(model, frames)
        stats = render.render_video(model, frames, out_dir / "lift.mp4", fps=fps, size=size,
                                    trace=trace, progress=progress)
        report(progress, "stroboscope", 0, 1, unit="picture")
        render.render_stroboscope(model, frames, out_dir / "stroboscope.png", size=size,
                                  trace=trace)
        report(progress, "stroboscope", 1, 1, unit="picture", note="stroboscope.png")
    except render.RenderUnavailable as e:
        log(f"liftmj: no video: {e}")
        return RenderInfo(rendered=False, reason=str(e))
    return RenderInfo(rendered=True, backend=stats.backend, frames=stats.frames,
                      render_fps=stats.fps_rendered, duration_s=float(t_frames[-1]))


def analyse(lift: Lift, *, strength_limited: bool = True,
            progress: ProgressCallback | None = None) -> AssessedLift:
    """Verify (a predicted lift) and assess a lift.

    A measured motion is not replayed: the forward replays check a plan's torques against its
    own model, and a measured motion has no plan. `progress` is told of each replay.
    """
    body = Body.for_task(lift.task)
    section: verify.Verification | None = None
    replays: dict[str, verify.Replay] = {}
    if lift.run is not None:
        section, replays = verify.verify(
            body.model, Planner(lift.task), lift.run.genes,
            strength=body.strength if strength_limited else None, progress=progress)
    return AssessedLift(lift=lift, assessment=assess(lift, body), verification=section,
                        replays=replays)


def reanalyse(folder: results.ResultFolder, lift: Lift) -> AssessedLift:
    """A saved result's lift (`folder.lift()`) verified and assessed again as it was written:
    with the strength-limited replay if the folder has one, and the folder's render record
    and output time (a re-analysis renders nothing)."""
    check = folder.file.verification
    assessed = analyse(lift, strength_limited=check is not None
                       and check.strength_limited is not None)
    return dataclasses.replace(assessed, render=folder.file.render,
                               outputs_wall_s=folder.file.outputs_wall_s)


def _motion(assessed: AssessedLift) -> tuple[np.ndarray, np.ndarray]:
    """The motion a video shows: the discrete replay of a plan, or the measured states."""
    if "discrete" in assessed.replays:
        replay = assessed.replays["discrete"]
        return replay.time_s, replay.qpos
    report = assessed.lift.report
    return report.time_s, paper_to_qpos(report.angle, assessed.lift.task.joints)


def write_outputs(
    lift: Lift | AssessedLift, out_dir: str | os.PathLike[str], *,
    outputs: Outputs = Outputs(), log: Log = lambda _: None, overwrite: bool = False,
    warned: list[str] | None = None, progress: ProgressCallback | None = None,
) -> AssessedLift:
    """Verify and assess a lift (unless it is assessed already) and write every output to
    out_dir (atomically): what `liftmj lift` writes.

    Args:
        lift: The lift, or the lift assessed (`analyse`; its warnings are kept).
        out_dir: Output folder (liftmj's files in it replaced when complete).
        outputs: Which outputs to write.
        log: Receives one-line notes (e.g. why no video was drawn).
        overwrite: Write into a folder liftmj did not write (replacing only its file names).
        warned: A live `captured_warnings` list (the run's) to report in results.json;
            default: the warnings of this call.
        progress: Told of the replays, plots and video frames as they are done.

    Returns:
        The assessed lift, as written (its `warnings` those written to results.json).
    """
    outdir.check(out_dir, outdir.Kind.RESULT, overwrite=overwrite, field="output folder")
    with contextlib.ExitStack() as stack:
        if warned is None:
            warned = stack.enter_context(captured_warnings())
        if isinstance(lift, AssessedLift):
            assessed, earlier = lift, list(lift.warnings)
            if not outputs.video:  # its render record would describe a video not written
                assessed = dataclasses.replace(assessed, render=None, outputs_wall_s=None)
        else:
            assessed = analyse(lift, strength_limited=outputs.strength_limited,
                               progress=progress)
            earlier = []
        body = Body.for_task(assessed.lift.task)
        with outdir.atomic_folder(out_dir, outdir.Kind.RESULT, overwrite=overwrite) as tmp:
            start = time.perf_counter()
            if outputs.plots:
                _write_plots(assessed, tmp, fmt=outputs.figure_format, progress=progress)
            if outputs.video:
                # Rendered before results.json is written, so that it is written once.
                info = render_outputs(tmp, _motion(assessed), body, fps=outputs.fps,
                                      size=outputs.size, log=log, progress=progress)
                assessed = dataclasses.replace(assessed, render=info,
                                               outputs_wall_s=time.perf_counter() - start)
            assessed = dataclasses.replace(assessed, warnings=(*earlier, *warned))
            results.write(assessed, tmp, body=body)
    return assessed


def _write_plots(assessed: AssessedLift, out: Path, *, fmt: str | FigureFormat,
                 progress: ProgressCallback | None = None) -> list[Path]:
    """Every plot of an assessed lift into out, a measured lift's force-plate one included.

    `liftmj.views.plots` is imported here and in `_write_comparison`, by the runs that draw:
    matplotlib takes ~0.4 s to import, which a run without plots (a batch worker with
    ``--no-plots``) never spends.
    """
    from liftmj.views import plots

    lift = assessed.lift
    has_ground = lift.measurement is not None and lift.measurement.ground is not None
    extra = {"ground": plots.Plot(plots.plot_ground)} if has_ground else {}
    return plots.write_all(assessed, out, extra=extra, fmt=fmt, progress=progress)


def predict(
    task: Task,
    *,
    seed: int = 0,
    ga_config: GAConfig | None = None,
    progress: ProgressCallback | None = None,
    log: Log = lambda _: None,
    nthread: int | None = None,
    warned: list[str] | None = None,
) -> Lift:
    """Solve a task as `liftmj lift` does: a start or end posture left at the sample's that
    puts this task's box into the floor or the body (or off balance) is first moved to the
    nearest valid one (logged; `fit_sample_postures`), and a lift without a finite cost is a
    failed run.

    Args:
        task: The task.
        seed: The seed of every random draw.
        ga_config: GA settings (default `GAConfig.default()`).
        progress: Told of the solve's phases (`solve`).
        log: Receives one-line notes (a moved posture).
        nthread: Threads of the batched dynamics (default the CPUs this process may use).
        warned: The live `captured_warnings` list of the caller, to name the first warning
            when the cost is not finite.

    Raises:
        RunFailedError: the optimum has no finite cost.
    """
    task, notes = fit_sample_postures(task)
    for note in notes:
        log(note)
    lift = solve(task, seed=seed, ga_config=ga_config, progress=progress, nthread=nthread)
    if not math.isfinite(lift.J):
        warned = warned or []
        first = f"; first warning: {warned[0]}" if warned else ""
        raise RunFailedError(f"the lift has no finite cost (J = {lift.J}) after {len(warned)} "
                             f"MuJoCo or numerical warnings{first}: check the boundary "
                             "velocities and accelerations, the ranges and the duration")
    return lift


def run(
    task: Task,
    out_dir: str | os.PathLike[str],
    *,
    seed: int = 0,
    ga_config: GAConfig | None = None,
    outputs: Outputs = Outputs(),
    progress: ProgressCallback | None = None,
    log: Log = lambda _: None,
    nthread: int | None = None,
    overwrite: bool = False,
) -> AssessedLift:
    """Solve a task (`predict`) and write every output (`write_outputs`); returns the
    assessed lift.

    `progress` is told of every phase (solve, replays, plots, video); `nthread` sets the
    threads of the batched dynamics (default the CPUs this process may use); `overwrite`
    writes into a folder liftmj did not write (see `liftmj.io.outdir.atomic_folder`).

    Raises:
        InputError: out_dir may not be written (checked before the solve).
        RunFailedError: the optimum has no finite cost (nothing is written).
    """
    outdir.check(out_dir, outdir.Kind.RESULT, overwrite=overwrite, field="output folder")
    with captured_warnings() as warned:
        lift = predict(task, seed=seed, ga_config=ga_config, progress=progress, log=log,
                       nthread=nthread, warned=warned)
        return write_outputs(lift, out_dir, outputs=outputs, log=log, overwrite=overwrite,
                             warned=warned, progress=progress)


def rerender(
    out_dir: str | os.PathLike[str], *, fps: int = 30, size: tuple[int, int] = (1280, 720),
    log: Log = lambda _: None, progress: ProgressCallback | None = None,
) -> RenderInfo:
    """Re-render `lift.mp4` and `stroboscope.png` from a saved result's discrete replay (of a
    measured motion: its states); `progress` is told of each frame."""
    outputs = Outputs(fps=fps, size=size)
    folder = results.read(out_dir)
    prefix = "" if folder.file.source is Source.MEASURED else "replay_discrete_"
    motion = (folder.array(f"{prefix}time"), folder.array(f"{prefix}qpos"))
    with captured_warnings(), outdir.updating(folder.path) as tmp:
        return render_outputs(tmp, motion, Body.for_task(folder.task), fps=outputs.fps,
                              size=outputs.size, log=log, progress=progress)


def replot(out_dir: str | os.PathLike[str], *,
           fmt: str | FigureFormat = FigureFormat.PNG) -> list[Path]:
    """Re-create the plots of a saved result folder inside it (the lift re-evaluated), in
    the format fmt (png, svg or pdf).

    Returns:
        The paths written.
    """
    folder = results.read(out_dir)
    lift = folder.lift()
    assessed = AssessedLift(lift=lift, assessment=assess(lift, Body.for_task(lift.task)))
    with outdir.updating(folder.path) as tmp:  # moved in and listed in the folder's marker
        # The plots draw the lift and its assessment only: no forward replays needed.
        written = _write_plots(assessed, tmp, fmt=fmt)
    return [folder.path / path.name for path in written]


def write_comparison(measured: Lift, predicted: Lift, out_dir: str | os.PathLike[str], *,
                     overwrite: bool = False) -> Comparison:
    """Write comparison.json, compare_angles.png and compare_moments.png to out_dir
    (atomically; see `liftmj.io.outdir.atomic_folder`).

    Returns:
        The comparison.
    """
    with outdir.atomic_folder(out_dir, outdir.Kind.COMPARE, overwrite=overwrite) as tmp:
        return _write_comparison(measured, predicted, tmp)


def _write_comparison(measured: Lift, predicted: Lift, out: Path, *,
                      fmt: FigureFormat = FigureFormat.PNG) -> Comparison:
    from liftmj.views import plots  # drawn only here (see _write_plots)

    data = compare(measured, predicted)
    (out / "comparison.json").write_text(json.dumps(data.to_dict(), indent=2) + "\n",
                                         encoding="utf-8")
    for name, unit in (("angle", "deg"), ("moment", "N·m")):
        plots.plot_comparison(measured, predicted, name, unit,
                              out / f"compare_{name}s.{fmt.value}")
    return data


def measure_and_predict(
    measured: Lift, out_dir: str | os.PathLike[str], *, samples: int,
    seed: int = 0, ga_config: GAConfig | None = None, outputs: Outputs | None = None,
    progress: ProgressCallback | None = None, log: Log = lambda _: None,
    overwrite: bool = False,
) -> Comparison:
    """Predict a measured lift's task and write `measured/`, `predicted/` and the comparison.

    The prediction's task is the measured one (subject, load, duration, boundary conditions
    and widened ranges) with `samples` integration intervals. The whole of out_dir is
    written atomically; `outputs` defaults to `Outputs()`.

    Returns:
        The comparison.
    """
    outputs = outputs or Outputs()
    kind = outdir.Kind.MEASURE
    outdir.check(out_dir, kind, overwrite=overwrite, field="output folder")
    task = measured.task.replace(samples=samples)
    with captured_warnings():
        predicted = solve(task, seed=seed, ga_config=ga_config, progress=progress)
        if not math.isfinite(predicted.J):
            raise RunFailedError(f"the prediction has no finite cost (J = {predicted.J})")
        with outdir.atomic_folder(out_dir, kind, overwrite=overwrite) as tmp:
            write_outputs(measured, tmp / "measured", outputs=outputs, log=log,
                          progress=progress)
            write_outputs(predicted, tmp / "predicted", outputs=outputs, log=log,
                          progress=progress)
            return _write_comparison(measured, predicted, tmp, fmt=outputs.figure_format)
