"""The result files: a documented contract, also for other tools.

`write(result, out_dir)` writes

- `results.json`: liftmj version, `source` (`predicted` or `measured`), the task, J with
  its terms and violations, the optimiser's settings and counts (for a measured motion:
  settings and seed null, no generations), per-joint peaks, safety and work, and energy;
- `timeseries.csv`: the optimum on the report grid, columns `TIMESERIES_COLUMNS`
  (world frame: x forward, z up, origin on the floor below the ankle; positive moments act
  to increase the paper's angle);
- `trajectory.npz`: `time`, `qpos`, `qvel`, `qacc`, `qfrc_inverse` in the MuJoCo
  coordinates of `model.xml`, `joint_names`, `genes`, `coefficients` (the polynomial
  coefficients a_ij of θ_i(t) = Σ_j a_ij t^j, paper angles in rad, t in s; a measured
  motion has no genes and (5, 0) coefficients: its states are the measured ones; a
  `bspline` motion has (5, 0) coefficients and instead `spline_knots` (s) and
  `spline_control` (5, n) control points of paper angles, rad: the cubic
  `scipy.interpolate.BSpline(spline_knots, spline_control.T, 3)` is the motion);
- `model.xml`: the scaled model; `mj_inverse` on the npz states reproduces `qfrc_inverse`;
- `motion.mot` and `moments.sto`: the angles and moments as OpenSim motion files
  (`liftmj.interchange`).

`read(out_dir)` loads a folder back into a `Result`, re-evaluating the saved genes (or, for
a measured motion, the saved states).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

import liftmj
from liftmj import ga, interchange, measured
from liftmj import model as lmodel
from liftmj.cost import Evaluation, Problem
from liftmj.dynamics import energies
from liftmj.solve import Level, Result, report_problem
from liftmj.task import JOINTS, Task
from liftmj.trajectory import Planner, Samples

_JOINT_COLUMNS = ("angle_deg", "velocity_deg_s", "acceleration_deg_s2", "moment_Nm",
                  "strength_Nm", "mur", "power_W")
TIMESERIES_COLUMNS: tuple[str, ...] = (
    "time_s",
    *(f"{j}_{c}" for j in JOINTS for c in _JOINT_COLUMNS),
    "load_x_m", "load_z_m", "com_x_m", "com_z_m", "cop_x_m",
)


def trapezoid(y: np.ndarray, t: np.ndarray) -> float:
    """∫ y dt by the trapezoidal rule (the rule the cost and the report use)."""
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def joint_summary(ev: Evaluation) -> dict[str, dict[str, Any]]:
    """Per joint: peak |moment|, peak MUR, `safe` (|M| < S throughout), work (J)."""
    out = {}
    for i, joint in enumerate(JOINTS):
        power = ev.power[:, i]
        positive = trapezoid(np.maximum(power, 0.0), ev.time_s)
        negative = trapezoid(np.minimum(power, 0.0), ev.time_s)
        out[joint] = {
            "peak_moment_Nm": float(np.max(np.abs(ev.moment[:, i]))),
            "peak_mur": float(np.max(ev.mur[:, i])),
            "safe": bool(np.all(np.abs(ev.moment[:, i]) < ev.strength[:, i])),
            "strength_at_edge_fraction": float(np.mean(ev.strength_edge[:, i])),
            "positive_work_J": positive,
            "negative_work_J": negative,
            "net_work_J": positive + negative,
        }
    return out


def energy_summary(model: mujoco.MjModel, ev: Evaluation) -> dict[str, float]:
    """Change of kinetic, potential and total energy, and the summed joint work (J)."""
    e = energies(model, lmodel.paper_to_qpos(ev.angle), ev.velocity)
    d_kin, d_pot = e[-1] - e[0]
    work = sum(trapezoid(ev.power[:, i], ev.time_s) for i in range(len(JOINTS)))
    return {
        "kinetic_change_J": float(d_kin),
        "potential_change_J": float(d_pot),
        "total_change_J": float(d_kin + d_pot),
        "joint_work_J": float(work),
    }


def _json_ready(value: Any) -> Any:
    """Plain JSON types: numpy scalars unwrapped, non-finite floats as null."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    return value


def summary(result: Result, model: mujoco.MjModel) -> dict[str, Any]:
    """The content of results.json (without sections added by later stages)."""
    ev = result.report
    config = None if result.config is None else dataclasses.asdict(result.config)
    return _json_ready({
        "liftmj_version": liftmj.__version__,
        "source": result.source,
        "task": result.task.to_dict(),
        "J": result.J,
        "terms": result.terms,
        "violations": result.violations,
        "optimizer": {
            "settings": config,
            "seed": None if config is None else result.seed,
            "generations": max(len(result.history) - 1, 0),
            "stop_reason": result.stop_reason,
            "evaluations": result.evaluations,
            "dynamics_samples": result.dynamics_samples,
            "wall_s": result.wall_s,
            "history": [dataclasses.asdict(g) for g in result.history],
            "levels": [dataclasses.asdict(level) for level in result.levels],
        },
        "samples": {"cost": result.task.samples, "report": len(ev.time_s) - 1},
        "joints": joint_summary(ev),
        "energy": energy_summary(model, ev),
    })


def timeseries(ev: Evaluation) -> np.ndarray:
    """The timeseries.csv table, (k+1, len(TIMESERIES_COLUMNS))."""
    cols = [ev.time_s]
    per_joint = (np.degrees(ev.angle), np.degrees(ev.velocity), np.degrees(ev.acceleration),
                 ev.moment, ev.strength, ev.mur, ev.power)
    for i in range(len(JOINTS)):
        cols.extend(a[:, i] for a in per_joint)
    k = ev.kinetics
    cols.extend([k.load[:, 0], k.load[:, 1], k.com[:, 0], k.com[:, 1], k.cop_x])
    return np.column_stack(cols)


def write_csv(path: Path, columns: tuple[str, ...], table: np.ndarray) -> None:
    """Write a numeric table with a header row (full float precision)."""
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(columns)
        w.writerows([repr(float(x)) for x in row] for row in table)


def _curves(result: Result) -> dict[str, np.ndarray]:
    """The planned motion in closed form: the power series of a `poly` basis (paper angles,
    rad, t in s), or a `bspline`'s knots (s) and control points (rad); empty if measured."""
    empty = np.zeros((len(JOINTS), 0))
    if result.source == "measured":
        return {"coefficients": empty}
    planner = Planner(result.task)
    if planner.basis.kind == "poly":
        return {"coefficients": planner.coefficients(result.genes)}
    knots, control = planner.spline(result.genes)
    return {"coefficients": empty, "spline_knots": knots, "spline_control": control}


def write(
    result: Result,
    out_dir: str | os.PathLike[str],
    *,
    sections: dict[str, Any] | None = None,
    arrays: dict[str, np.ndarray] | None = None,
    columns: dict[str, np.ndarray] | None = None,
) -> None:
    """Write results.json, timeseries.csv, trajectory.npz and model.xml to out_dir.

    Args:
        result: The solved lift.
        out_dir: Folder (created if missing).
        sections: Further top-level results.json sections (verification, assessment).
        arrays: Further trajectory.npz arrays (the replays).
        columns: Further timeseries.csv columns, each (k+1,), appended after the
            standard ones.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    lmodel.save_xml(result.task, out / "model.xml")
    model = mujoco.MjModel.from_xml_path(str(out / "model.xml"))
    ev = result.report
    qpos = lmodel.paper_to_qpos(ev.angle)
    npz: dict[str, np.ndarray] = {
        "time": ev.time_s, "qpos": qpos, "qvel": ev.velocity, "qacc": ev.acceleration,
        "qfrc_inverse": ev.moment, "joint_names": np.array(JOINTS), "genes": result.genes,
        **_curves(result), **(arrays or {}),
    }
    np.savez(out / "trajectory.npz", **npz)  # type: ignore[arg-type]
    extra = columns or {}
    table = timeseries(ev)
    if extra:
        table = np.column_stack([table, *extra.values()])
    write_csv(out / "timeseries.csv", TIMESERIES_COLUMNS + tuple(extra), table)
    interchange.write(ev, out)
    content = summary(result, model) | _json_ready(sections or {})
    (out / "results.json").write_text(json.dumps(content, indent=2) + "\n", encoding="utf-8")


def _inf(record: dict[str, Any]) -> dict[str, Any]:
    """A results.json record with its nulls back to inf (JSON has no infinity)."""
    return {k: np.inf if v is None else v for k, v in record.items()}


def read(out_dir: str | os.PathLike[str]) -> Result:
    """Load a result folder back (re-evaluated from the saved genes, or measured states)."""
    out = Path(out_dir)
    try:
        data = json.loads((out / "results.json").read_text(encoding="utf-8"))
        npz = np.load(out / "trajectory.npz")
    except FileNotFoundError as e:
        raise ValueError(
            f"result folder {os.fspath(out)!r} is incomplete: {Path(e.filename).name} is "
            "missing; run `liftmj lift --out DIR` to write one"
        ) from None
    except (json.JSONDecodeError, UnicodeDecodeError, OSError) as e:
        raise ValueError(f"result folder {os.fspath(out)!r} holds a damaged file: {e}; "
                         "write it again with `liftmj lift --out DIR`") from None
    task = Task.from_dict(data["task"])
    opt = data["optimizer"]
    if data.get("source") == "measured":
        kin = Samples(npz["time"], lmodel.qpos_to_paper(npz["qpos"]), npz["qvel"], npz["qacc"])
        return measured.result(task, kin, wall_s=opt["wall_s"])
    genes = npz["genes"]
    history = tuple(ga.Generation(**_inf(g)) for g in opt["history"])
    cost = Problem(task).evaluate(genes)
    report = report_problem(task).evaluate(genes)
    return Result(
        task=task, genes=genes, J=cost.J, terms=cost.terms, violations=report.violations,
        history=history, evaluations=opt["evaluations"],
        dynamics_samples=opt["dynamics_samples"], wall_s=opt["wall_s"], seed=opt["seed"],
        config=ga.GAConfig(**opt["settings"]), stop_reason=opt["stop_reason"],
        report=report, levels=tuple(Level(**_inf(level)) for level in opt.get("levels", [])),
    )
