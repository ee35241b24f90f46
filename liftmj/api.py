"""The Python API of a whole analysis: `run`, `read` and `write`, exported at the top level.

`liftmj.run(task)` does what `liftmj lift` does (the same solve, verification and
assessment) and returns the `AssessedLift`; with `out` it also writes the folder `liftmj
lift --out` writes, file for file (with `video=True`; the default leaves out lift.mp4 and
stroboscope.png, as `--no-video` does). `liftmj.read(folder)` reads such a folder back,
`liftmj.write(lift, folder)` writes one from a lift, assessed or not. Progress is drawn with
tqdm (`liftmj.views.progress.Bars`: in a terminal or a notebook) unless `progress=False`,
or goes to a callback of your own.

Writing is a function, not a method of the records: `AssessedLift` is made by the analysis
stage, which comes before the writer (`liftmj.io`) and the plots (`liftmj.views`) in the
layer order, and a record that imported them would tie the data to its file formats.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
from collections.abc import Iterator

from liftmj import pipeline
from liftmj._check import fail
from liftmj._warnings import captured_warnings
from liftmj.analysis.assess import AssessedLift
from liftmj.io import outdir, results
from liftmj.optimise.ga import GAConfig
from liftmj.pipeline import Log, Outputs, analyse, predict, write_outputs
from liftmj.progress import ProgressCallback
from liftmj.records import Lift
from liftmj.task import Task
from liftmj.views.formats import FigureFormat
from liftmj.views.formats import figure_format as as_figure_format
from liftmj.views.progress import Bars


@contextlib.contextmanager
def _display(progress: bool | ProgressCallback) -> Iterator[ProgressCallback | None]:
    """The callback for `progress`: tqdm bars (True), none (False) or the caller's own."""
    if progress is True:
        with Bars(file=sys.stderr) as bars:
            yield bars
    else:
        yield progress or None


def _notes(progress: bool | ProgressCallback) -> Log:
    """Where one-line notes go (a moved posture, a failed video): stderr beside the progress
    display, nowhere with ``progress=False``."""
    if progress is False:
        return lambda _message: None
    return lambda message: print(message, file=sys.stderr)


def run(
    task: Task,
    *,
    seed: int = 0,
    out: str | os.PathLike[str] | None = None,
    video: bool = False,
    plots: bool = True,
    figure_format: str | FigureFormat = FigureFormat.PNG,
    ga_config: GAConfig | None = None,
    fps: int = 30,
    size: tuple[int, int] = (1280, 720),
    overwrite: bool = False,
    progress: bool | ProgressCallback = True,
) -> AssessedLift:
    """Solve, verify and assess a lift as `liftmj lift` does; write its folder if `out`.

    Args:
        task: The task (`liftmj.Task`; `Task.sample()` is the paper's).
        seed: The seed of every random draw (the same seed gives the same lift).
        out: A folder to write everything `liftmj lift --out` writes (result files, plots,
            video); None writes nothing.
        video: Render `lift.mp4` and `stroboscope.png` (needs `out`).
        plots: Write the plots (with `out`).
        figure_format: The plots' format: png, svg or pdf.
        ga_config: GA settings (default `GAConfig.default()`).
        fps, size: The video's frame rate and size (width, height) in pixels.
        overwrite: Write into a folder liftmj did not write (only liftmj's file names are
            replaced).
        progress: True draws tqdm bars on stderr (widgets in a notebook), False nothing; or
            a `liftmj.progress.ProgressCallback` of your own. One-line notes (a posture
            moved to the nearest valid one, a video that could not be rendered) are printed
            on stderr unless progress is False.

    Returns:
        The assessed lift: `.lift`, `.assessment`, `.verification`, `.timeseries()`.

    Raises:
        InputError: bad input, e.g. a folder that may not be written (before the solve).
        RunFailedError: the lift has no finite cost.
    """
    outputs = Outputs(video=video, plots=plots, fps=fps, size=size,
                      figure_format=as_figure_format(figure_format, "figure_format"))
    if out is None and video:
        raise fail("video", video, "False without out (a video is written into the out folder)")
    if out is not None:
        outdir.check(out, outdir.Kind.RESULT, overwrite=overwrite, field="out")
    with _display(progress) as callback:
        if out is not None:  # exactly what `liftmj lift --out` does
            return pipeline.run(task, out, seed=seed, ga_config=ga_config, outputs=outputs,
                                progress=callback, log=_notes(progress), overwrite=overwrite)
        with captured_warnings() as warned:
            lift = predict(task, seed=seed, ga_config=ga_config, progress=callback,
                           log=_notes(progress), warned=warned)
            assessed = analyse(lift, progress=callback)
        return dataclasses.replace(assessed, warnings=tuple(warned))


def write(
    lift: Lift | AssessedLift,
    out: str | os.PathLike[str],
    *,
    video: bool = False,
    plots: bool = True,
    figure_format: str | FigureFormat = FigureFormat.PNG,
    fps: int = 30,
    size: tuple[int, int] = (1280, 720),
    overwrite: bool = False,
    progress: bool | ProgressCallback = True,
) -> AssessedLift:
    """Write the folder `liftmj lift --out` writes, from a lift (verified and assessed
    first) or an assessed lift (written as it is); the arguments are `run`'s.

    Returns:
        The assessed lift, as written.

    Raises:
        InputError: the folder may not be written.
    """
    outputs = Outputs(video=video, plots=plots, fps=fps, size=size,
                      figure_format=as_figure_format(figure_format, "figure_format"))
    with _display(progress) as callback:
        return write_outputs(lift, out, outputs=outputs, log=_notes(progress),
                             overwrite=overwrite, progress=callback)


def read(folder: str | os.PathLike[str]) -> AssessedLift:
    """Read a result folder back (one `liftmj lift`, `liftmj measure` or `run(out=...)`
    wrote): the lift re-evaluated from its saved task and genes (or measured states),
    verified and assessed again, with the saved video statistics and warnings.

    Raises:
        FileFormatError: the folder is not a result folder, or a file in it is damaged
            (the message names the file and the key).
    """
    saved = results.read(folder)
    with captured_warnings():
        assessed = pipeline.reanalyse(saved, saved.lift())
    found = saved.file.warnings
    said = () if found is None else tuple(m for m, n in found.messages.items() for _ in range(n))
    return dataclasses.replace(assessed, warnings=said)
