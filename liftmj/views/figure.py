"""What every figure shares: the canvas, saving in each file format, the caption, the
colours (the formats themselves are in `liftmj.views.formats`, without matplotlib).

Figures are drawn with `matplotlib.figure.Figure` on an Agg canvas: no pyplot global state,
safe in threads and headless. `save` writes PNG at `DPI` (raster, for screens and slides)
or SVG / PDF (vector, for papers), the format named by the file's suffix, without the
creation date and random ids a vector file would otherwise carry, so that the same lift
gives the same bytes.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from matplotlib import rc_context
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from liftmj.records import Lift
from liftmj.views.formats import FigureFormat, figure_format

#: Resolution of the PNG files, dots per inch.
DPI = 150

#: One colour per joint, used by every plot.
JOINT_COLORS: Mapping[str, str] = {"ankle": "tab:blue", "knee": "tab:orange",
                                   "hip": "tab:green", "lumbar": "tab:brown",
                                   "shoulder": "tab:red", "elbow": "tab:purple"}

TIME_LABEL = "time (s)"


#: Metadata that would make two writes of the same figure differ (their dates).
_NO_DATE: Mapping[FigureFormat, dict[str, None]] = {
    FigureFormat.PNG: {}, FigureFormat.SVG: {"Date": None},
    FigureFormat.PDF: {"CreationDate": None}}


def new_figure(width_in: float = 10.0, height_in: float = 6.0) -> Figure:
    """A new figure on its own Agg canvas, with a constrained layout."""
    fig = Figure(figsize=(width_in, height_in), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save(fig: Figure, path: Path) -> None:
    """Write a figure in the format of the file's suffix (png, svg or pdf)."""
    fmt = figure_format(path.suffix.lstrip("."), "figure file suffix")
    # SVG element ids are hashes salted with a random uuid unless a salt is given (an
    # rcParam: the one global setting liftmj changes, for the length of this call).
    with rc_context({"svg.hashsalt": "liftmj"} if fmt is FigureFormat.SVG else None):
        fig.savefig(path, dpi=DPI, format=fmt.value, metadata=_NO_DATE[fmt])


def caption(lift: Lift) -> str:
    """One line describing the task (subject, load, duration) and the lift's J."""
    task = lift.task
    sub = task.subject
    return (f"{sub.gender}, {sub.mass_kg:g} kg, {sub.stature_m:g} m; load {task.load.mass_kg:g} kg;"
            f" lift {task.duration_s:g} s; J = {lift.J:.4g}")


def finish(fig: Figure, lift: Lift, title: str, path: Path) -> None:
    """Title the figure (with the task's caption) and write it (`save`)."""
    fig.suptitle(f"{title}\n{caption(lift)}", fontsize=12)
    save(fig, path)


def grid(ax: Axes) -> None:
    """A light grid."""
    ax.grid(True, alpha=0.3)


def outside_legend(ax: Axes) -> None:
    """The axes' legend, to the right of it."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9)
