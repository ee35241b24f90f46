"""The plots of an assessed lift: angles, moments vs strength, MUR, work, energy, load path,
balance, low back, the optimiser's convergence and the stick-figure stroboscope; and the
comparison of two lifts.

Every plot is a function ``plot_x(assessed, path) -> None`` registered in `PLOTS` under the
name of its file (``angles`` -> ``angles.png``, ``.svg`` or ``.pdf``: `FigureFormat`), with
whether it applies to a measured lift (the convergence plot does not). Plots draw what the
lift and its assessment hold; they compute no physics. `write_all` writes those that apply
(plus any extra plot functions passed to it). The canvas and shared styling are in
`liftmj.views.figure`, the file formats in `liftmj.views.formats`; the sagittal-plane
drawings in `liftmj.views.sagittal`, the optimiser's convergence in
`liftmj.views.convergence`.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from liftmj.analysis.assess import AssessedLift, cumulative
from liftmj.analysis.compare import on_measured_grid
from liftmj.progress import ProgressCallback, report
from liftmj.records import Lift
from liftmj.views.convergence import plot_convergence
from liftmj.views.figure import (
    JOINT_COLORS,
    TIME_LABEL,
    finish,
    grid,
    new_figure,
    outside_legend,
    save,
)
from liftmj.views.formats import FigureFormat, figure_format
from liftmj.views.sagittal import plot_load_path, plot_stroboscope_stick

#: A plot: draws one assessed lift into one file (its format from the file's suffix).
PlotFunction = Callable[[AssessedLift, Path], None]


def _joint_grid(fig: Figure, ylabel: str, joints: tuple[str, ...], *,
                xlabel: str = TIME_LABEL) -> tuple[list[Axes], Axes]:
    """A grid of time axes, two columns: one per joint (titled) and one for the legend.

    Returns:
        The joint axes, in `joints` order, and the (blank) legend axes.
    """
    n = len(joints)
    cells = fig.subplots((n + 2) // 2, 2, sharex=True)
    axes = list(cells.flat)
    for ax, joint in zip(axes, joints, strict=False):
        ax.set_title(joint, loc="left", fontsize=11)
        ax.set_ylabel(ylabel)
        grid(ax)
    for ax in axes[n:]:
        ax.axis("off")
    for ax in axes[max(n - 2, 0):n]:  # the lowest axes of each column
        ax.xaxis.set_tick_params(labelbottom=True)
        ax.set_xlabel(xlabel)
    return axes[:n], axes[n]


def _per_joint_lines(ax: Axes, t: np.ndarray, values: np.ndarray, ylabel: str,
                     joints: tuple[str, ...]) -> None:
    """One line per joint on a time axis."""
    for i, joint in enumerate(joints):
        ax.plot(t, values[:, i], color=JOINT_COLORS[joint], label=joint, lw=1.6)
    ax.set_ylabel(ylabel)
    grid(ax)


def plot_angles(assessed: AssessedLift, path: Path) -> None:
    """The five joint angles (paper convention, deg) against time."""
    ev = assessed.lift.report
    fig = new_figure()
    ax = fig.subplots()
    _per_joint_lines(ax, ev.time_s, np.degrees(ev.angle), "joint angle (deg)",
                     assessed.lift.task.joints)
    outside_legend(ax)
    ax.set_xlabel(TIME_LABEL)
    finish(fig, assessed.lift, "Joint angles", path)


def plot_moments(assessed: AssessedLift, path: Path) -> None:
    """Each joint's moment with its strength in both directions (the paper's Fig. 2).

    Intervals where |M| ≥ S are shaded; a hatched band at the bottom marks where the
    strength is held at the edge of its measured range.
    """
    ev = assessed.lift.report
    t = ev.time_s
    fig = new_figure(11.0, 9.0)
    joints = assessed.lift.task.joints
    axes, legend_ax = _joint_grid(fig, "moment (N·m)", joints)
    unsafe = np.abs(ev.moment) >= ev.strength
    for i, ax in enumerate(axes):
        color = JOINT_COLORS[joints[i]]
        ax.plot(t, ev.moment[:, i], color=color, lw=1.8)
        ax.plot(t, ev.strength_positive[:, i], color=color, ls="--", lw=1.0)
        ax.plot(t, -ev.strength_negative[:, i], color=color, ls="--", lw=1.0)
        ax.axhline(0.0, color="0.4", lw=0.6)
        band = ax.get_xaxis_transform()  # x in data, y in axes fraction
        ax.fill_between(t, 0.0, 1.0, where=unsafe[:, i], step="mid", transform=band,
                        color="red", alpha=0.15, lw=0)
        ax.fill_between(t, 0.0, 0.06, where=ev.strength_edge[:, i], step="mid", transform=band,
                        facecolor="none", edgecolor="0.45", hatch="////", lw=0)
        share = 100.0 * np.mean(unsafe[:, i])
        ax.set_title(f"peak MUR {np.max(ev.mur[:, i]):.2f}, |M| ≥ S {share:.0f}% of time",
                     loc="right", fontsize=9, color="0.3")
    handles = [
        Line2D([], [], color="k", lw=1.8, label="net moment M"),
        Line2D([], [], color="k", ls="--", lw=1.0,
               label="strength: +S (angle ↑ muscles), −S (angle ↓ muscles)"),
        Patch(color="red", alpha=0.15, label="unsafe: |M| ≥ S"),
        Patch(facecolor="none", edgecolor="0.45", hatch="////",
              label="strength held at edge of measured range"),
    ]
    legend_ax.legend(handles=handles, loc="center", fontsize=10, frameon=False)
    finish(fig, assessed.lift,
           "Joint moments and strength (positive moments increase the angle)", path)


def plot_mur(assessed: AssessedLift, path: Path) -> None:
    """Muscular utilisation ratio |M| / S of each joint, with the limit MUR = 1."""
    ev = assessed.lift.report
    fig = new_figure()
    ax = fig.subplots()
    ax.axhspan(1.0, max(1.05, 1.05 * float(np.max(ev.mur))), color="red", alpha=0.08, lw=0)
    ax.axhline(1.0, color="red", ls="--", lw=1.2, label="MUR = 1 (strength)")
    _per_joint_lines(ax, ev.time_s, ev.mur, "MUR = |M| / S (–)", assessed.lift.task.joints)
    outside_legend(ax)
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel(TIME_LABEL)
    finish(fig, assessed.lift, "Muscular utilisation ratio", path)


def plot_work(assessed: AssessedLift, path: Path) -> None:
    """Joint power (W) and cumulative joint work (J), per joint."""
    ev = assessed.lift.report
    fig = new_figure(10.0, 8.0)
    top, bottom = fig.subplots(2, 1, sharex=True)
    joints = assessed.lift.task.joints
    _per_joint_lines(top, ev.time_s, ev.power, "power M·θ̇ (W)", joints)
    top.set_title("Joint power", loc="left")
    outside_legend(top)
    _per_joint_lines(bottom, ev.time_s, cumulative(ev.power, ev.time_s), "cumulative work (J)",
                     joints)
    bottom.set_title("Cumulative joint work", loc="left")
    bottom.set_xlabel(TIME_LABEL)
    finish(fig, assessed.lift, "Joint power and work", path)


def plot_energy(assessed: AssessedLift, path: Path) -> None:
    """Kinetic, potential and total energy change, with the cumulative joint work overlaid."""
    c = assessed.assessment.energy_curves
    t = assessed.lift.report.time_s
    fig = new_figure()
    ax = fig.subplots()
    ax.plot(t, c.kinetic_J, color="tab:orange", lw=1.6, label="kinetic")
    ax.plot(t, c.potential_J, color="tab:blue", lw=1.6, label="potential")
    ax.plot(t, c.total_J, color="0.15", lw=3.0, alpha=0.5, label="total (kinetic + potential)")
    ax.plot(t, c.work_J, color="tab:red", ls="--", lw=1.4,
            label="cumulative joint work Σ∫M·θ̇ dt")
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel("energy change since start (J)")
    grid(ax)
    ax.legend(loc="upper left", fontsize=9)
    gap = c.total_J[-1] - c.work_J[-1]
    ax.set_title(f"at the end: ΔE = {c.total_J[-1]:.2f} J, work = {c.work_J[-1]:.2f} J "
                 f"(difference {gap:.2g} J)", loc="right", fontsize=9, color="0.3")
    finish(fig, assessed.lift, "Energy of body and load", path)


def plot_balance(assessed: AssessedLift, path: Path) -> None:
    """Centre of mass x and centre of pressure x against time, within the base of support."""
    ev = assessed.lift.report
    heel, toe = assessed.assessment.balance.heel_x_m, assessed.assessment.balance.toe_x_m
    com_x, cop_x = ev.kinetics.com[:, 0], ev.kinetics.cop_x
    fig = new_figure()
    ax = fig.subplots()
    ax.axhspan(heel, toe, color="tab:green", alpha=0.08, lw=0, label="base of support")
    ax.axhline(toe, color="tab:green", lw=1.2, ls="--", label=f"toe ({toe:+.3f} m)")
    ax.axhline(heel, color="tab:brown", lw=1.2, ls="--", label=f"heel ({heel:+.3f} m)")
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.plot(ev.time_s, com_x, color="tab:blue", lw=1.8, label="centre of mass x (body + load)")
    ax.plot(ev.time_s, cop_x, color="tab:red", lw=1.4, label="centre of pressure x")
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel("x forward of the ankle (m)")
    grid(ax)
    outside_legend(ax)
    outside = [100.0 * np.mean((x < heel) | (x > toe)) for x in (com_x, cop_x)]
    ax.set_title(f"outside the base of support: centre of mass {outside[0]:.0f}%, "
                 f"centre of pressure {outside[1]:.0f}% of the time", loc="right", fontsize=9,
                 color="0.3")
    finish(fig, assessed.lift, "Balance", path)


def plot_lowback(assessed: AssessedLift, path: Path) -> None:
    """L5/S1 compression and shear against the NIOSH limits, and the L5/S1 moment."""
    low = assessed.assessment.lowback
    t = assessed.lift.report.time_s
    fig = new_figure(10.0, 7.5)
    ax, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(2, 1))
    ax.plot(t, low.compression_N, color="tab:red", lw=1.8, label="compression")
    ax.plot(t, low.shear_N, color="tab:blue", lw=1.4, label="anterior shear")
    ax.axhline(low.action_limit_N, color="tab:orange", ls="--", lw=1.2,
               label=f"NIOSH action limit ({low.action_limit_N:.0f} N)")
    ax.axhline(low.maximum_limit_N, color="darkred", ls="--", lw=1.2,
               label=f"maximum permissible limit ({low.maximum_limit_N:.0f} N)")
    ax.set_ylabel("force at L5/S1 (N)")
    grid(ax)
    outside_legend(ax)
    ax.set_title(f"peak compression {low.peak_compression_N:.0f} N: {low.verdict} "
                 "(single equivalent extensor on the net L5/S1 moment)", loc="right",
                 fontsize=9, color="0.3")
    bottom.plot(t, low.moment_Nm, color="0.2", lw=1.6, label="net L5/S1 moment")
    bottom.axhline(0.0, color="0.5", lw=0.6)
    bottom.set_ylabel("moment (N·m,\nextension +)")
    bottom.set_xlabel(TIME_LABEL)
    grid(bottom)
    outside_legend(bottom)
    finish(fig, assessed.lift, "Low back at L5/S1", path)


def plot_ground(assessed: AssessedLift, path: Path) -> None:
    """A measured lift's ground reaction: the force plates against the model's implied one
    (vertical and forward force; centre of pressure as excursions about their means)."""
    m = assessed.lift.measurement
    if m is None or m.ground is None:
        raise ValueError("this lift has no force-plate comparison to plot")
    g, ev = m.ground, assessed.lift.report
    t, k = ev.time_s, ev.kinetics
    fig = new_figure(10.0, 8.0)
    axes = fig.subplots(3, 1, sharex=True)
    rows = (("vertical force (N)", k.ground_force[:, 1], np.array(g.measured_vertical_N)),
            ("forward force (N)", k.ground_force[:, 0], np.array(g.measured_forward_N)),
            ("centre of pressure\nabout its mean (m)", k.cop_x - np.nanmean(k.cop_x),
             np.array(g.measured_cop_x_m) - np.nanmean(g.measured_cop_x_m)))
    for ax, (label, implied, plates) in zip(axes, rows, strict=True):
        ax.plot(t, plates, color="0.2", lw=1.8, label="force plates")
        ax.plot(t, implied, color="tab:red", lw=1.4, ls="--", label="liftmj (implied)")
        ax.set_ylabel(label)
        grid(ax)
    outside_legend(axes[0])
    axes[-1].set_xlabel(TIME_LABEL)
    axes[0].set_title(f"RMS difference: vertical {g.vertical_rms_N:.0f} N "
                      f"({100 * g.vertical_rms_fraction:.0f} % body weight), forward "
                      f"{g.horizontal_rms_N:.0f} N, centre of pressure {g.cop_rms_m:.3f} m",
                      loc="right", fontsize=9, color="0.3")
    finish(fig, assessed.lift, "Ground reaction: force plates and model", path)


@dataclasses.dataclass(frozen=True)
class Plot:
    """A registered plot.

    Attributes:
        draw: The plot function.
        measured: Whether it applies to a measured lift (one without an optimiser).
    """

    draw: PlotFunction
    measured: bool = True


#: The plots `write_all` writes: file stem -> plot.
PLOTS: Mapping[str, Plot] = {
    "angles": Plot(plot_angles),
    "moments": Plot(plot_moments),
    "mur": Plot(plot_mur),
    "work": Plot(plot_work),
    "energy": Plot(plot_energy),
    "load_path": Plot(plot_load_path),
    "balance": Plot(plot_balance),
    "lowback": Plot(plot_lowback),
    "convergence": Plot(plot_convergence, measured=False),
    "stroboscope_stick": Plot(plot_stroboscope_stick),
}


def write_all(
    assessed: AssessedLift, out_dir: str | os.PathLike[str], *,
    extra: Mapping[str, Plot] | None = None, fmt: str | FigureFormat = FigureFormat.PNG,
    progress: ProgressCallback | None = None,
) -> list[Path]:
    """Write every plot of `PLOTS` (and of ``extra``) that applies, as ``<name>.<fmt>``.

    Args:
        assessed: The assessed lift.
        out_dir: Folder for the files (created if missing).
        extra: More plots, file stem -> plot (a name in `PLOTS` is replaced).
        fmt: File format: png (at `DPI`), svg or pdf.
        progress: Told of each plot written (phase ``plots``).

    Returns:
        The paths written, in order.

    Raises:
        InputError: fmt is not png, svg or pdf.
    """
    suffix = figure_format(fmt).value
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    measured = assessed.lift.run is None
    todo = {name: plot for name, plot in {**PLOTS, **(extra or {})}.items()
            if plot.measured or not measured}
    paths: list[Path] = []
    report(progress, "plots", 0, len(todo), unit="plot")
    for name, plot in todo.items():
        path = out / f"{name}.{suffix}"
        plot.draw(assessed, path)
        paths.append(path)
        report(progress, "plots", len(paths), len(todo), unit="plot", note=path.name)
    return paths


def plot_comparison(measured: Lift, predicted: Lift, name: str, unit: str, path: Path) -> None:
    """One joint per axes: measured solid, predicted dashed, against normalised time.

    Args:
        measured, predicted: The two lifts.
        name: `angle` or `moment`.
        unit: Its unit, for the labels.
        path: The file (png, svg or pdf, by its suffix).
    """
    u, series = on_measured_grid(measured, predicted)
    m, p = series[name]
    fig = new_figure(11.0, 9.0)
    joints = measured.task.joints
    axes, legend_ax = _joint_grid(fig, f"{name} ({unit})", joints,
                                  xlabel="normalised time t / T")
    for i, ax in enumerate(axes):
        ax.plot(u, m[:, i], color=JOINT_COLORS[joints[i]], lw=1.8)
        ax.plot(u, p[:, i], color=JOINT_COLORS[joints[i]], lw=1.4, ls="--")
        rms = float(np.sqrt(np.mean((m[:, i] - p[:, i]) ** 2)))
        ax.set_title(f"RMS difference {rms:.3g} {unit}", loc="right", fontsize=9, color="0.3")
    legend_ax.legend(handles=[
        Line2D([], [], color="k", lw=1.8, label=f"measured ({measured.task.duration_s:.3g} s)"),
        Line2D([], [], color="k", lw=1.4, ls="--",
               label=f"predicted ({predicted.task.duration_s:.3g} s)"),
    ], loc="center", fontsize=10, frameon=False)
    fig.suptitle(f"Measured and predicted {name}s\nJ measured {measured.report.J:.4g}, "
                 f"predicted {predicted.report.J:.4g}", fontsize=12)
    save(fig, path)
