"""One lift end to end: solve, verify, assess, and write every output, atomically.

`run(task, out_dir)` is what `liftmj lift` and each case of `liftmj batch` do. Files are
written to a temporary sibling folder that is renamed onto `out_dir` only when complete, so
an interrupted run never leaves a half-written result.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from liftmj import assess, render, results, verify
from liftmj import model as lmodel
from liftmj.cost import Problem
from liftmj.ga import GAConfig
from liftmj.solve import Result, solve
from liftmj.task import Task

Log = Callable[[str], None]


@dataclasses.dataclass(frozen=True)
class Outputs:
    """Which outputs to write besides the result files.

    Attributes:
        video: Render `lift.mp4` and `stroboscope.png`.
        fps: Video frame rate (frames per second of lift; real time).
        size: Video size (width, height), pixels.
        plots: Write the PNG plots.
        strength_limited: Also run the strength-limited forward replay.
    """

    video: bool = True
    fps: int = 30
    size: tuple[int, int] = (1280, 720)
    plots: bool = True
    strength_limited: bool = True

    def __post_init__(self) -> None:
        if isinstance(self.fps, bool) or not isinstance(self.fps, int) or not 1 <= self.fps <= 240:
            raise ValueError(f"fps = {self.fps!r} is invalid: expected a whole number in [1, 240]")
        w, h = self.size
        if not (16 <= w <= 7680 and 16 <= h <= 4320):
            raise ValueError(
                f"size = {w}x{h} is invalid: expected WIDTHxHEIGHT within 16x16 .. 7680x4320"
            )


@contextlib.contextmanager
def atomic_folder(out_dir: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary folder that replaces `out_dir` when the block succeeds."""
    out = Path(out_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o777 & ~umask)  # mkdtemp makes it owner-only; a result folder is shared
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = None
    if out.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
        os.replace(out, old / out.name)
    os.replace(tmp, out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _replay_arrays(replays: dict[str, verify.Replay]) -> dict[str, np.ndarray]:
    out = {}
    for name, r in replays.items():
        out[f"replay_{name}_time"] = r.time_s
        out[f"replay_{name}_qpos"] = r.qpos
        out[f"replay_{name}_ctrl"] = r.ctrl
    return out


def render_outputs(out_dir: Path, qpos_time: tuple[np.ndarray, np.ndarray], task: Task,
                   outputs: Outputs, log: Log) -> dict[str, Any]:
    """Render `lift.mp4` and `stroboscope.png` of a replay; never raises for missing GL.

    Returns:
        The `render` section: backend, frames, frames per second, or why nothing was drawn.
    """
    time_s, qpos = qpos_time
    model = lmodel.for_task(task)
    try:
        t_frames, frames = render.resample(time_s, qpos, outputs.fps)
        trace = render.load_path(model, frames)
        stats = render.render_video(model, frames, out_dir / "lift.mp4", fps=outputs.fps,
                                    size=outputs.size, trace=trace)
        render.render_stroboscope(model, frames, out_dir / "stroboscope.png",
                                  size=outputs.size, trace=trace)
    except render.RenderUnavailable as e:
        log(f"liftmj: no video: {e}")
        return {"rendered": False, "reason": str(e)}
    return {"rendered": True, "backend": stats.backend, "frames": stats.frames,
            "render_fps": stats.fps_rendered, "duration_s": float(t_frames[-1])}


def _write_plots(result: Result, out_dir: Path) -> None:
    """Every plot; a measured motion has no optimiser, so no convergence plot."""
    from liftmj import plots

    if result.source != "measured":
        plots.write_all(result, out_dir)
        return
    for name, plot in plots.PLOTS.items():
        if name != "convergence":
            plot(result, out_dir / f"{name}.png")


def write_outputs(
    result: Result, out_dir: str | os.PathLike[str], *, outputs: Outputs = Outputs(),
    log: Log = lambda _: None, sections: dict[str, Any] | None = None,
    nthread: int | None = None,
) -> dict[str, Any]:
    """Verify and assess a lift and write every output to out_dir (atomically).

    A measured motion (`result.source == "measured"`) is not replayed: the forward replays
    check a plan's torques against its own model, and a measured motion has no plan. Its
    video shows the measured states.

    Args:
        result: The lift.
        out_dir: Output folder (replaced when complete).
        outputs: Which outputs to write.
        log: Receives one-line notes (e.g. why no video was drawn).
        sections: Further results.json sections (e.g. `measured`).
        nthread: Threads of the batched dynamics (default all CPUs).

    Returns:
        The content of results.json.
    """
    assessed, columns = assess.assess(result.task, result.report)
    replays: dict[str, verify.Replay] = {}
    if result.source == "measured":
        motion = (result.report.time_s, lmodel.paper_to_qpos(result.report.angle))
    else:
        problem = Problem(result.task, nthread=nthread)
        strength = problem.strength if outputs.strength_limited else None
        assessed["verification"], replays = verify.verify(
            problem.model, problem.planner, result.genes, strength=strength)
        motion = (replays["discrete"].time_s, replays["discrete"].qpos)
    sections = assessed | (sections or {})
    with atomic_folder(out_dir) as tmp:
        start = time.perf_counter()
        if outputs.plots:
            _write_plots(result, tmp)
        if outputs.video:
            # Rendered before results.json is written, so that it is written once.
            sections["render"] = render_outputs(tmp, motion, result.task, outputs, log)
            sections["outputs_wall_s"] = time.perf_counter() - start
        results.write(result, tmp, sections=sections, arrays=_replay_arrays(replays),
                      columns=columns)
    return json.loads((Path(out_dir) / "results.json").read_text(encoding="utf-8"))


def run(
    task: Task,
    out_dir: str | os.PathLike[str],
    *,
    seed: int = 0,
    ga_config: GAConfig | None = None,
    outputs: Outputs = Outputs(),
    progress: Callable[[int, float], None] | None = None,
    log: Log = lambda _: None,
    nthread: int | None = None,
) -> dict[str, Any]:
    """Solve a task and write every output; returns the results.json content.

    `nthread` sets the threads of the batched dynamics (default all CPUs).
    """
    result = solve(task, seed=seed, ga_config=ga_config, progress=progress, nthread=nthread)
    return write_outputs(result, out_dir, outputs=outputs, log=log, nthread=nthread)


def reverify(out_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """Re-run the forward-dynamics check on a saved result, with its own model.xml.

    Returns:
        The `verification` section (not written back to the folder).
    """
    import mujoco

    out = Path(out_dir)
    result = Result.read(out)
    if result.source == "measured":
        raise ValueError(f"result folder {os.fspath(out)!r} holds a measured motion: the "
                         "forward replays check predicted lifts only")
    if not (out / "model.xml").is_file():
        raise ValueError(f"result folder {os.fspath(out)!r} is incomplete: model.xml is missing")
    model = mujoco.MjModel.from_xml_path(str(out / "model.xml"))
    problem = Problem(result.task)
    section, _ = verify.verify(model, problem.planner, result.genes, strength=problem.strength)
    saved = verify.check_saved(model, np.load(out / "trajectory.npz"), result.report)
    section["saved_files"] = saved
    section["passed"] = bool(section["passed"] and saved["passed"])
    return section


def rerender(
    out_dir: str | os.PathLike[str], *, fps: int = 30, size: tuple[int, int] = (1280, 720),
    log: Log = lambda _: None,
) -> dict[str, Any]:
    """Re-render `lift.mp4` and `stroboscope.png` from a saved result's discrete replay (of a
    measured motion: its states)."""
    out = Path(out_dir)
    outputs = Outputs(fps=fps, size=size)
    try:
        data = json.loads((out / "results.json").read_text("utf-8"))
        task = Task.from_dict(data["task"])
        npz = np.load(out / "trajectory.npz")
        prefix = "" if data.get("source") == "measured" else "replay_discrete_"
        replay = (npz[f"{prefix}time"], npz[f"{prefix}qpos"])
    except (FileNotFoundError, KeyError) as e:
        raise ValueError(
            f"result folder {os.fspath(out)!r} is incomplete ({e}); write it with `liftmj lift`"
        ) from None
    return render_outputs(out, replay, task, outputs, log)
