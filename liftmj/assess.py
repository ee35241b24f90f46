"""Ergonomic assessment of a simulated lift: low back, NIOSH, balance and verdicts.

Takes the optimum's time histories (a `liftmj.cost.Evaluation`) and applies the formulas of
`liftmj.ergonomics` and `liftmj.niosh` to them, giving the results.json sections `lowback`,
`niosh`, `balance` and `verdict`, and extra time-history columns for timeseries.csv.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from liftmj import anthropometry, ergonomics, niosh
from liftmj.cost import Evaluation
from liftmj.task import JOINTS, Task

G = 9.81  # m/s², as in the strength normalisation (REFERENCE §3a)

_HIP, _SHOULDER = 2, 3  # indices into Kinetics.points

#: Extra timeseries.csv columns, in order.
COLUMNS: tuple[str, ...] = ("lowback_compression_N", "lowback_shear_N", "com_margin_m",
                            "cop_margin_m")


def trunk_inclination_rad(ev: Evaluation) -> np.ndarray:
    """(k+1,) trunk angle from vertical, rad, forward lean positive (hip → shoulder line)."""
    d = ev.kinetics.points[:, _SHOULDER] - ev.kinetics.points[:, _HIP]
    return np.arctan2(d[:, 0], d[:, 1])


def assess(task: Task, ev: Evaluation) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The assessment sections and time-history columns of one lift.

    Returns:
        (sections, columns): results.json sections by name, and timeseries.csv columns
        (each (k+1,)) by name.
    """
    low = ergonomics.lowback(
        moment_Nm=ev.moment[:, JOINTS.index("hip")],
        trunk_angle_from_vertical_rad=trunk_inclination_rad(ev),
        upper_body_weight_N=ergonomics.upper_body_weight_N(task.subject.mass_kg),
        load_weight_N=task.load.mass_kg * G,
        moment_used=("net hip moment (extensor positive): the 5-link model lumps the spine "
                     "into the trunk, so this is a hip-level estimate of L5/S1"),
    )
    grip = ev.kinetics.load * 100.0  # cm; the ankle is at x = 0, the floor at z = 0
    nio = niosh.niosh(
        load_kg=task.load.mass_kg,
        origin_H_cm=abs(grip[0, 0]), origin_V_cm=grip[0, 1],
        dest_H_cm=abs(grip[-1, 0]), dest_V_cm=grip[-1, 1],
        frequency_per_min=task.niosh.frequency_per_min,
        duration_h=task.niosh.duration_h,
        coupling=task.niosh.coupling,
    )
    body = anthropometry.body(task.subject.mass_kg, task.subject.stature_m)
    bal = ergonomics.balance(com_x_m=ev.kinetics.com[:, 0], cop_x_m=ev.kinetics.cop_x,
                             heel_x_m=-body.heel_m, toe_x_m=body.toe_m)
    joints = ergonomics.joint_verdicts(moment_Nm=ev.moment, strength_Nm=ev.strength,
                                       time_s=ev.time_s)
    li = nio.lifting_index
    verdict = {
        "joints": joints,
        "all_joints_safe": all(v["safe"] for v in joints.values()),
        "fatigue_warnings": [j for j, v in joints.items() if v["fatigue_warning"]],
        "lowback": low.verdict,
        "lifting_index": None if not np.isfinite(li) else float(li),
        "lifting_index_above_1": bool(li > 1.0),
        "balance": bal.verdict,
        "strength_at_edge_joints": [
            j for i, j in enumerate(JOINTS) if bool(np.any(ev.strength_edge[:, i]))
        ],
    }
    sections = {"lowback": low.to_dict(), "niosh": nio.to_dict(), "balance": bal.to_dict(),
                "verdict": verdict}
    columns = dict(zip(COLUMNS, (low.compression_N, low.shear_N, bal.com_margin_m,
                                 bal.cop_margin_m), strict=True))
    return sections, columns
