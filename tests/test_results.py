"""Tests of ``liftmj.io.results``: the result files as a contract for other tools.

Every check reads the written files back (csv, npz, json, model.xml) and recomputes what they
claim with independent code: MuJoCo's own `mj_inverse` on the saved model, trapezoid integrals
of the written powers, the potential energy from the written centre of mass, and for a
`bspline` result `scipy.interpolate.BSpline` on the saved knots and control points.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.interpolate import BSpline

from liftmj import pipeline
from liftmj.analysis import assess
from liftmj.body import Body
from liftmj.body import mjcf as lm
from liftmj.io import results
from liftmj.optimise import ga
from liftmj.optimise.solve import solve
from liftmj.records import Level, Lift
from liftmj.task import JOINTS, Task, feasibility_tolerances

TINY = ga.GAConfig.default().replace(population=12, generations=4, polish=None)
#: The saved model must reproduce the saved inverse dynamics to this, relative to the peak.
INVERSE_RTOL = 1e-9
#: Work integrals recomputed from the csv (written at full precision) agree to rounding.
WORK_RTOL = 1e-9
#: Work-energy balance: Σ ∫ M θ̇ dt = ΔE (trapezoid on the fine report grid).
ENERGY_RTOL = 0.005
#: The report grid must have at least this many rows per second of lift.
MIN_ROWS_PER_S = 100
#: The polynomial coefficients reproduce the written angles (rad), velocities (rad/s) and
#: accelerations (rad/s²) to these: power-series evaluation in t loses a few digits.
COEFFICIENT_ATOL = 1e-9
COEFFICIENT_VEL_ATOL = 1e-7
COEFFICIENT_ACC_ATOL = 1e-5
#: The saved B-spline (de Boor evaluation, no ill-conditioned power series) reproduces the
#: written angles (rad), velocities (rad/s) and accelerations (rad/s²) to rounding.
SPLINE_ATOL = 1e-12
SPLINE_VEL_ATOL = 1e-10
SPLINE_ACC_ATOL = 1e-8
#: A coarse-to-fine bspline result: levels (3, 6), the GA on 15 genes.
BSPLINE_SIZE = 6


def _strict_json(text: str) -> dict:
    def reject(constant: str) -> None:
        raise ValueError(f"non-standard JSON constant {constant}")

    return json.loads(text, parse_constant=reject)


def _write(lift: Lift, folder: Path) -> None:
    """The result files of a lift (verified and assessed; no plots or video)."""
    results.write(pipeline.analyse(lift), folder, body=Body.for_task(lift.task))


def _read(folder: Path) -> Lift:
    return results.read(folder).lift()


def _read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path, newline="", encoding="utf-8") as f:
        header = next(csv.reader(f))
    return header, np.loadtxt(path, delimiter=",", skiprows=1)


@pytest.fixture(scope="module")
def result(sample_task: Task) -> Lift:
    return solve(sample_task, seed=0, ga_config=TINY)


@pytest.fixture(scope="module")
def out(result: Lift, tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("result") / "out"
    _write(result, folder)
    return folder


@pytest.fixture(scope="module")
def summary(out: Path) -> dict:
    return _strict_json((out / "results.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def table(out: Path) -> dict[str, np.ndarray]:
    header, rows = _read_csv(out / "timeseries.csv")
    return {name: rows[:, i] for i, name in enumerate(header)}


def test_files_are_written(out: Path) -> None:
    names = {p.name for p in out.iterdir()}
    assert names == {"results.json", "timeseries.csv", "trajectory.npz", "model.xml", "model.osim",
                     "motion.mot", "moments.sto"}


def test_write_read_round_trip(result: Lift, out: Path) -> None:
    back = _read(out)
    assert back.task == result.task
    np.testing.assert_array_equal(back.run.genes, result.run.genes)
    j_back, j_orig = back.J, result.J
    assert j_back == j_orig
    assert back.terms == result.terms
    assert back.run.history == result.run.history
    def counts(lift: Lift) -> tuple:
        run = lift.run
        return run.evaluations, run.dynamics_samples, run.seed, run.stop_reason

    assert counts(back) == counts(result)
    assert back.run.config == result.run.config
    np.testing.assert_array_equal(back.report.moment, result.report.moment)


def test_non_finite_history_is_strict_json_and_reads_back(result: Lift, tmp_path: Path) -> None:
    first = dataclasses.replace(result.run.history[0], best=math.inf, mean=math.inf, worst=math.inf,
                                invalid=TINY.population)
    run = dataclasses.replace(result.run, history=(first, *result.run.history[1:]))
    odd = dataclasses.replace(result, run=run)
    _write(odd, tmp_path / "odd")
    data = _strict_json((tmp_path / "odd" / "results.json").read_text(encoding="utf-8"))
    assert data["optimizer"]["history"][0]["best"] is None
    assert _read(tmp_path / "odd").run.history == run.history


def test_levels_without_samples_read_back(bspline_out: Path, bspline_result: Lift,
                                          tmp_path: Path) -> None:
    """A results.json written before levels recorded their samples still reads."""
    shutil.copytree(bspline_out, tmp_path / "old")
    path = tmp_path / "old" / "results.json"
    data = json.loads(path.read_text(encoding="utf-8"))
    for level in data["optimizer"]["levels"]:
        assert level.pop("samples") is not None
    path.write_text(json.dumps(data), encoding="utf-8")
    back = _read(tmp_path / "old").run.levels
    assert [lv.samples for lv in back] == [None] * len(back)
    assert back == tuple(dataclasses.replace(lv, samples=None)
                         for lv in bspline_result.run.levels)


def test_read_of_an_incomplete_folder_says_what_is_missing(out: Path, tmp_path: Path) -> None:
    (tmp_path / "results.json").write_text((out / "results.json").read_text())
    with pytest.raises(ValueError, match=r"trajectory\.npz"):
        _read(tmp_path)


def test_results_json_is_strict_json(summary: dict, result: Lift) -> None:
    for key in ("liftmj_version", "task", "J", "terms", "violations", "optimizer", "samples",
                "joints", "energy"):
        assert key in summary
    assert summary["J"] == result.J
    assert Task.from_dict(summary["task"]) == result.task
    assert summary["samples"] == {"cost": result.task.samples,
                                  "report": len(result.report.time_s) - 1}


def test_timeseries_has_exactly_the_documented_columns(out: Path, result: Lift) -> None:
    header, rows = _read_csv(out / "timeseries.csv")
    assert tuple(header) == results.TIMESERIES_COLUMNS + assess.COLUMNS
    assert rows.shape == (len(result.report.time_s), len(header))
    assert np.all(np.isfinite(rows))


def test_assessment_columns_come_after_the_standard_ones(result: Lift, out: Path) -> None:
    columns = assess.assess(result, Body.for_task(result.task)).columns()
    header, rows = _read_csv(out / "timeseries.csv")
    assert tuple(header[-len(assess.COLUMNS):]) == assess.COLUMNS
    np.testing.assert_array_equal(rows[:, -len(assess.COLUMNS):],
                                  np.column_stack([columns[c] for c in assess.COLUMNS]))


def test_timeseries_rate(table: dict[str, np.ndarray], result: Lift) -> None:
    t = table["time_s"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(result.task.duration_s, abs=1e-12)
    assert len(t) >= MIN_ROWS_PER_S * result.task.duration_s
    assert np.all(np.diff(t) > 0)


def test_saved_model_reproduces_saved_inverse_dynamics(out: Path) -> None:
    traj = np.load(out / "trajectory.npz")
    model = mujoco.MjModel.from_xml_path(str(out / "model.xml"))
    data = mujoco.MjData(model)
    assert [model.joint(i).name for i in range(model.njnt)] == list(traj["joint_names"])
    got = np.empty_like(traj["qfrc_inverse"])
    for i in range(len(traj["time"])):
        data.qpos[:], data.qvel[:], data.qacc[:] = traj["qpos"][i], traj["qvel"][i], traj["qacc"][i]
        mujoco.mj_inverse(model, data)
        got[i] = data.qfrc_inverse
    scale = np.abs(traj["qfrc_inverse"]).max()
    assert scale > 10.0  # N·m: a real lift
    np.testing.assert_allclose(got, traj["qfrc_inverse"], rtol=0, atol=INVERSE_RTOL * scale)


def test_npz_states_match_timeseries_and_coefficients(out: Path,
                                                      table: dict[str, np.ndarray]) -> None:
    traj = np.load(out / "trajectory.npz")
    t = traj["time"]
    np.testing.assert_array_equal(t, table["time_s"])
    for i, joint in enumerate(JOINTS):
        angle = np.radians(table[f"{joint}_angle_deg"])
        np.testing.assert_allclose(traj["qpos"][:, i], angle - lm.UPRIGHT_RAD[i], atol=1e-12)
        np.testing.assert_array_equal(traj["qfrc_inverse"][:, i], table[f"{joint}_moment_Nm"])
        # θ_i(t) = Σ_j a_ij t^j, and its derivatives are the saved velocity and acceleration.
        a = traj["coefficients"][i]
        np.testing.assert_allclose(np.polynomial.polynomial.polyval(t, a), angle,
                                   atol=COEFFICIENT_ATOL)
        da = np.polynomial.polynomial.polyder(a)
        np.testing.assert_allclose(np.polynomial.polynomial.polyval(t, da), traj["qvel"][:, i],
                                   atol=COEFFICIENT_VEL_ATOL)
        dda = np.polynomial.polynomial.polyder(a, 2)
        np.testing.assert_allclose(np.polynomial.polynomial.polyval(t, dda), traj["qacc"][:, i],
                                   atol=COEFFICIENT_ACC_ATOL)


def test_joint_power_integrates_to_the_reported_work(summary: dict,
                                                     table: dict[str, np.ndarray]) -> None:
    t = table["time_s"]
    for joint in JOINTS:
        power = table[f"{joint}_power_W"]
        omega = np.radians(table[f"{joint}_velocity_deg_s"])
        np.testing.assert_allclose(power, table[f"{joint}_moment_Nm"] * omega, rtol=1e-9,
                                   atol=1e-9)
        work = summary["joints"][joint]
        positive = np.trapezoid(np.maximum(power, 0.0), t)
        negative = np.trapezoid(np.minimum(power, 0.0), t)
        assert work["positive_work_J"] == pytest.approx(positive, rel=WORK_RTOL, abs=1e-12)
        assert work["negative_work_J"] == pytest.approx(negative, rel=WORK_RTOL, abs=1e-12)
        assert work["net_work_J"] == pytest.approx(np.trapezoid(power, t), rel=WORK_RTOL,
                                                   abs=1e-9)
        assert work["positive_work_J"] >= 0.0 >= work["negative_work_J"]


def test_energy_balance(summary: dict, result: Lift, table: dict[str, np.ndarray]) -> None:
    energy = summary["energy"]
    assert energy["total_change_J"] == pytest.approx(energy["joint_work_J"], rel=ENERGY_RTOL)
    assert energy["total_change_J"] == pytest.approx(
        energy["kinetic_change_J"] + energy["potential_change_J"], rel=1e-12)
    # At rest at both ends: no net kinetic energy change; the potential energy change is the
    # whole mass (body and load) times g times the rise of the centre of mass.
    assert abs(energy["kinetic_change_J"]) < 1e-9
    mass = result.task.subject.mass_kg + result.task.load.mass_kg
    rise = table["com_z_m"][-1] - table["com_z_m"][0]
    assert rise > 0.1
    assert energy["potential_change_J"] == pytest.approx(mass * 9.81 * rise, rel=1e-6)


def test_safe_flags_and_peaks_match_the_timeseries(summary: dict,
                                                   table: dict[str, np.ndarray]) -> None:
    flags = []
    for joint in JOINTS:
        moment = table[f"{joint}_moment_Nm"]
        strength = table[f"{joint}_strength_Nm"]
        mur = table[f"{joint}_mur"]
        np.testing.assert_allclose(mur, np.abs(moment) / strength, rtol=1e-12)
        row, verdict = summary["joints"][joint], summary["verdict"]["joints"][joint]
        held = table[f"{joint}_strength_held"].astype(bool)
        over = mur > 1.0 + feasibility_tolerances()["strength"]
        expected = ("unsafe" if np.any(over & ~held) else
                    "indeterminate" if np.any(over) else "safe")
        assert verdict["strength"] == expected
        assert verdict["held_fraction"] == pytest.approx(np.mean(held), abs=1e-12)
        assert row["peak_moment_Nm"] == np.max(np.abs(moment))
        assert verdict["peak_mur"] == np.max(mur)
        flags.append(expected == "safe")
    # This short run is not a feasible lift: both verdicts occur, so the check is not vacuous.
    assert any(flags) and not all(flags)


# A bspline result: the motion saved as knots and control points, and the solve's levels.


@pytest.fixture(scope="module")
def bspline_result(sample_task: Task) -> Lift:
    task = sample_task.replace(basis="bspline", basis_size=BSPLINE_SIZE)
    return solve(task, seed=0, ga_config=TINY)


@pytest.fixture(scope="module")
def bspline_out(bspline_result: Lift, tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("bspline") / "out"
    _write(bspline_result, folder)
    return folder


def test_bspline_npz_holds_knots_and_control_points(bspline_out: Path,
                                                    bspline_result: Lift) -> None:
    traj = np.load(bspline_out / "trajectory.npz")
    assert {"spline_knots", "spline_control", "coefficients"} <= set(traj.files)
    assert traj["coefficients"].shape == (len(JOINTS), 0)
    n_control = BSPLINE_SIZE + 6  # the genes and 3 per end (angle, velocity, acceleration)
    knots, control = traj["spline_knots"], traj["spline_control"]
    assert control.shape == (len(JOINTS), n_control)
    # Clamped cubic on uniform knots, in seconds.
    T = bspline_result.task.duration_s
    assert knots.shape == (n_control + 4,)
    np.testing.assert_array_equal(knots[:4], 0.0)
    np.testing.assert_allclose(knots[-4:], T, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.diff(knots[3:-3]), T / (n_control - 3), rtol=1e-12)
    # The genes are the interior control points.
    np.testing.assert_array_equal(control[:, 3:3 + BSPLINE_SIZE],
                                  traj["genes"].reshape(len(JOINTS), BSPLINE_SIZE))


def test_bspline_npz_spline_reproduces_the_saved_motion(bspline_out: Path) -> None:
    traj = np.load(bspline_out / "trajectory.npz")
    spline = BSpline(traj["spline_knots"], traj["spline_control"].T, 3)
    t = traj["time"]
    assert len(t) > 100
    angle = lm.qpos_to_paper(traj["qpos"])
    np.testing.assert_allclose(spline(t), angle, rtol=0, atol=SPLINE_ATOL)
    np.testing.assert_allclose(spline.derivative(1)(t), traj["qvel"], rtol=0,
                               atol=SPLINE_VEL_ATOL)
    np.testing.assert_allclose(spline.derivative(2)(t), traj["qacc"], rtol=0,
                               atol=SPLINE_ACC_ATOL)
    # At rest at both ends, from the sample's start to its end posture.
    np.testing.assert_allclose(np.degrees(angle[[0, -1]]),
                               [Task.sample().start_deg, Task.sample().end_deg], atol=1e-10)


def test_bspline_results_json_has_the_levels(bspline_out: Path, bspline_result: Lift) -> None:
    data = _strict_json((bspline_out / "results.json").read_text(encoding="utf-8"))
    saved = data["optimizer"]["levels"]
    assert [level["basis_size"] for level in saved] == [3, BSPLINE_SIZE]
    assert saved == [dataclasses.asdict(level) for level in bspline_result.run.levels]
    assert set(saved[0]) == {"basis_size", "samples", "J", "evaluations", "wall_s",
                             "penalty_scale", "strength_scale"}
    assert saved[-1]["J"] == pytest.approx(data["J"], rel=1e-12)
    assert data["task"]["trajectory"]["basis"] == "bspline"


def test_bspline_result_reads_back(bspline_out: Path, bspline_result: Lift) -> None:
    back = _read(bspline_out)
    assert back.task == bspline_result.task
    np.testing.assert_array_equal(back.run.genes, bspline_result.run.genes)
    assert back.J == bspline_result.J
    assert back.run.levels == bspline_result.run.levels
    assert all(isinstance(level, Level) for level in back.run.levels)
    np.testing.assert_array_equal(back.report.moment, bspline_result.report.moment)


def test_poly_result_has_no_spline_and_one_level(out: Path, result: Lift) -> None:
    traj = np.load(out / "trajectory.npz")
    assert "spline_knots" not in traj.files and "spline_control" not in traj.files
    assert traj["coefficients"].shape == (len(JOINTS), 8)
    data = _strict_json((out / "results.json").read_text(encoding="utf-8"))
    assert [level["basis_size"] for level in data["optimizer"]["levels"]] == [2]
    assert _read(out).run.levels == result.run.levels
