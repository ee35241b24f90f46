"""Compare a measured lift with a predicted one: angles and moments, side by side.

Both lifts are compared at the same normalised times (the measured samples, t / T), so
lifts of different durations can be compared; the predicted lift is interpolated onto
them. Per joint: RMS and peak |difference| of the angles (deg) and of the net moments
(N·m), measured minus predicted, and the peak |moment| of each; and J of both (each on its
report grid). The seed's discussion weighs kinetic agreement above kinematic: similar
angles can hide different moments, so both are reported together.

`write` puts `comparison.json`, `compare_angles.png` and `compare_moments.png` in a folder;
`measure_and_predict` analyses a recording, predicts the same task and writes all three
(`measured/`, `predicted/` and the comparison) atomically.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.lines import Line2D

from liftmj import pipeline, plots
from liftmj.ga import GAConfig
from liftmj.measured import Measurement
from liftmj.results import _json_ready
from liftmj.solve import Result, solve
from liftmj.task import JOINTS

NOTE = ("Kinetic agreement (moments) matters more than kinematic (angles): similar angles can "
        "come with different moments. Differences are measured minus predicted, at the same "
        "normalised times.")


def _on_measured_grid(measured: Result, predicted: Result) -> tuple[np.ndarray, dict]:
    """Normalised times (m,) and both lifts' angles (deg) and moments (N·m), (m, 5) each."""
    ev_m, ev_p = measured.report, predicted.report
    u = ev_m.time_s / ev_m.time_s[-1]
    up = ev_p.time_s / ev_p.time_s[-1]

    def onto(values: np.ndarray) -> np.ndarray:
        return np.column_stack([np.interp(u, up, values[:, i]) for i in range(len(JOINTS))])

    return u, {
        "angle": (np.degrees(ev_m.angle), onto(np.degrees(ev_p.angle))),
        "moment": (ev_m.moment, onto(ev_p.moment)),
    }


def compare(measured: Result, predicted: Result) -> dict[str, Any]:
    """The content of comparison.json."""
    _, series = _on_measured_grid(measured, predicted)
    joints: dict[str, Any] = {}
    for i, joint in enumerate(JOINTS):
        row = {}
        for name, unit in (("angle", "deg"), ("moment", "Nm")):
            m, p = (a[:, i] for a in series[name])
            diff = m - p
            row[f"{name}_{unit}"] = {
                "rms_difference": float(np.sqrt(np.mean(diff**2))),
                "peak_difference": float(np.max(np.abs(diff))),
                "peak_measured": float(np.max(np.abs(m))),
                "peak_predicted": float(np.max(np.abs(p))),
            }
        joints[joint] = row
    j_m, j_p = measured.report.J, predicted.report.J
    return _json_ready({
        "note": NOTE,
        "duration_s": {"measured": measured.task.duration_s,
                       "predicted": predicted.task.duration_s},
        "samples": len(measured.report.time_s),
        "joints": joints,
        "J": {"measured": j_m, "predicted": j_p, "difference": j_m - j_p,
              "ratio": j_m / j_p if j_p else None},
        "terms": {"measured": measured.report.terms, "predicted": predicted.report.terms},
    })


def table(data: dict[str, Any]) -> str:
    """The comparison as printed: kinematic and kinetic differences side by side."""
    rows = [f"{'':<9}{'angle difference (deg)':>24} | {'moment difference (N·m)':>24}"
            f" | {'peak |M| (N·m)':>18}",
            f"{'joint':<9}{'RMS':>12}{'peak':>12} | {'RMS':>12}{'peak':>12} | "
            f"{'measured':>9}{'predicted':>10}"]
    for joint in JOINTS:
        a, m = data["joints"][joint]["angle_deg"], data["joints"][joint]["moment_Nm"]
        rows.append(f"{joint:<9}{a['rms_difference']:>12.2f}{a['peak_difference']:>12.2f} | "
                    f"{m['rms_difference']:>12.1f}{m['peak_difference']:>12.1f} | "
                    f"{m['peak_measured']:>9.1f}{m['peak_predicted']:>10.1f}")
    j = data["J"]
    ratio = "" if j["ratio"] is None else f", ratio {j['ratio']:.3g}"
    rows += ["", f"J measured {j['measured']:.5g}, predicted {j['predicted']:.5g}: "
             f"difference {j['difference']:+.5g}{ratio}", data["note"]]
    return "\n".join(rows)


def _plot(measured: Result, predicted: Result, name: str, unit: str, path: Path) -> None:
    """One joint per axes: measured solid, predicted dashed, against normalised time."""
    u, series = _on_measured_grid(measured, predicted)
    m, p = series[name]
    fig = plots._figure(11.0, 9.0)
    axes, legend_ax = plots._joint_grid(fig, f"{name} ({unit})")
    for i, ax in enumerate(axes):
        ax.plot(u, m[:, i], color=plots.JOINT_COLORS[i], lw=1.8)
        ax.plot(u, p[:, i], color=plots.JOINT_COLORS[i], lw=1.4, ls="--")
        rms = float(np.sqrt(np.mean((m[:, i] - p[:, i]) ** 2)))
        ax.set_title(f"RMS difference {rms:.3g} {unit}", loc="right", fontsize=9, color="0.3")
    for ax in axes[3:5]:
        ax.set_xlabel("normalised time t / T")
    legend_ax.legend(handles=[
        Line2D([], [], color="k", lw=1.8, label=f"measured ({measured.task.duration_s:.3g} s)"),
        Line2D([], [], color="k", lw=1.4, ls="--",
               label=f"predicted ({predicted.task.duration_s:.3g} s)"),
    ], loc="center", fontsize=10, frameon=False)
    fig.suptitle(f"Measured and predicted {name}s\nJ measured {measured.report.J:.4g}, "
                 f"predicted {predicted.report.J:.4g}", fontsize=12)
    fig.savefig(path, dpi=plots.DPI)


def write(measured: Result, predicted: Result, out_dir: str | os.PathLike[str]
          ) -> dict[str, Any]:
    """Write comparison.json, compare_angles.png and compare_moments.png to out_dir.

    Returns:
        The content of comparison.json.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = compare(measured, predicted)
    (out / "comparison.json").write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    _plot(measured, predicted, "angle", "deg", out / "compare_angles.png")
    _plot(measured, predicted, "moment", "N·m", out / "compare_moments.png")
    return data


def measure_and_predict(
    measurement: Measurement, out_dir: str | os.PathLike[str], *, samples: int,
    seed: int = 0, ga_config: GAConfig | None = None,
    outputs: pipeline.Outputs | None = None,
    progress: Callable[[int, float], None] | None = None, log: pipeline.Log = lambda _: None,
) -> dict[str, Any]:
    """Predict the measured task and write `measured/`, `predicted/` and the comparison.

    The prediction's task is the measured one (subject, load, duration, boundary conditions
    and widened ranges) with `samples` integration intervals. The whole of out_dir is
    written atomically; `outputs` defaults to `pipeline.Outputs()`.

    Returns:
        The content of comparison.json.
    """
    outputs = outputs or pipeline.Outputs()
    task = measurement.result.task.replace(samples=samples)
    predicted = solve(task, seed=seed, ga_config=ga_config, progress=progress)
    with pipeline.atomic_folder(out_dir) as tmp:
        pipeline.write_outputs(measurement.result, tmp / "measured", outputs=outputs, log=log,
                               sections={"measured": measurement.section()})
        pipeline.write_outputs(predicted, tmp / "predicted", outputs=outputs, log=log)
        return write(measurement.result, predicted, tmp)
