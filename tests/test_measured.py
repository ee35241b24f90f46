"""Measured lifts: reading, filtering, cycle splitting, averaging and analysis.

The recordings are synthesised from a known liftmj trajectory: the planner of the paper's
sample task with the knot angles of the seventh-order smooth step 35s⁴ − 84s⁵ + 70s⁶ − 20s⁷
(zero velocity, acceleration and jerk at both ends, so it joins the lowering and the
standing pauses smoothly, as a human lift does). Five lowering-and-lifting repetitions with
±5% duration and ±2% amplitude changes are separated by one second of quiet standing and
sampled at 100 Hz; the middle three average exactly to the nominal lift.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy import optimize

from liftmj import pipeline
from liftmj.analysis import measured
from liftmj.body import Body
from liftmj.body import mjcf as lmodel
from liftmj.io import results
from liftmj.io.results import results_file
from liftmj.motion import processing, recording
from liftmj.motion.trajectory import Samples
from liftmj.optimise.cost import Problem
from liftmj.records import Lift
from liftmj.reverify import reverify
from liftmj.task import JOINTS, LUMBAR_JOINTS, Task

RATE_HZ = 100.0
NOMINAL_S = 1.5
DURATION_S = NOMINAL_S * np.array([1.04, 0.95, 1.0, 1.05, 0.97])
AMPLITUDE = np.array([1.01, 0.98, 1.0, 1.02, 0.99])
PAUSE_S = 1.0


def _smooth_step(s: np.ndarray) -> np.ndarray:
    return 35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7


@pytest.fixture(scope="module")
def lift() -> tuple[Problem, np.ndarray]:
    """The sample task's problem and the genes of the smooth-step lift."""
    problem = Problem(Task.sample())
    start, end = (np.radians(problem.task.start_deg), np.radians(problem.task.end_deg))
    step = _smooth_step(problem.planner.basis.knots)
    return problem, (start[:, None] + (end - start)[:, None] * step[None, :]).ravel()


def synthesise(problem: Problem, genes: np.ndarray, *, noise_deg: float, seed: int = 0
               ) -> tuple[recording.Recording, np.ndarray]:
    """Five lowering-and-lifting repetitions with standing pauses.

    Returns:
        The recording (angles with white noise of noise_deg) and each lift's start time, s.
    """
    rng = np.random.default_rng(seed)
    upright = np.array(problem.task.end_deg)
    pieces, starts = [], []

    def plan(fraction: np.ndarray, amplitude: float) -> np.ndarray:
        angle = np.degrees(problem.planner.sample(genes, time_s=fraction * NOMINAL_S).angle)
        return upright + amplitude * (angle - upright)

    for duration, amplitude in zip(DURATION_S, AMPLITUDE, strict=True):
        pieces.append(np.tile(upright, (round(PAUSE_S * RATE_HZ), 1)))
        u = np.arange(round(duration * RATE_HZ)) / (duration * RATE_HZ)
        pieces.append(plan(1.0 - u, amplitude))  # lowering: the lift backwards
        starts.append(sum(len(p) for p in pieces) / RATE_HZ)
        pieces.append(plan(u, amplitude))
    pieces.append(np.tile(upright, (round(PAUSE_S * RATE_HZ), 1)))
    angle = np.concatenate(pieces)
    angle = angle + rng.normal(0.0, noise_deg, angle.shape) if noise_deg else angle
    time_s = np.arange(len(angle)) / RATE_HZ
    return recording.Recording("synthetic.csv", time_s, angle, {}), np.array(starts)


def truth(problem: Problem, genes: np.ndarray, found: Lift,
          starts: np.ndarray) -> Samples:
    """The known lift over the part of it that the splitter kept, at the measured samples.

    The splitter leaves out the slow first and last few percent (Processing.onset), the
    same fraction of every repetition; the truth is sampled over the mean kept fraction.
    """
    bounds = np.array([[(c.start_s - t0) / d, (c.end_s - t0) / d]
                       for c, t0, d in zip(found.measurement.cycles, starts, DURATION_S,
                                           strict=True)])
    s0, s1 = bounds[list(found.measurement.kept)].mean(axis=0)
    t = found.report.time_s
    scale = NOMINAL_S * (s1 - s0) / t[-1]
    kin = problem.planner.sample(genes, time_s=NOMINAL_S * s0 + t * scale)
    return Samples(t, kin.angle, kin.velocity * scale, kin.acceleration * scale**2)


def _moment_error(found: Lift, known: Samples) -> tuple[np.ndarray, np.ndarray]:
    """RMS moment error per joint (N·m) and the known peak |moment| per joint (N·m)."""
    task = found.task
    ev = Problem(task, samples=len(known.time_s) - 1).evaluate_kinematics(known)
    err = found.report.moment - ev.moment
    return np.sqrt(np.mean(err**2, axis=0)), np.max(np.abs(ev.moment), axis=0)


def _onset_fraction(onset: float) -> float:
    """Where the smooth step's rate 140 s³(1 − s)³ is `onset` of its peak (140/64)."""
    return optimize.brentq(lambda s: 64 * s**3 * (1 - s) ** 3 - onset, 1e-6, 0.5)


# -- cycles ------------------------------------------------------------------------------------


def test_split_cycles_finds_every_lift(lift):
    problem, genes = lift
    rec, starts = synthesise(problem, genes, noise_deg=1.0)
    kin = processing.smooth(rec, cutoff_hz=4.0)
    cycles = processing.split_cycles(rec.time_s, kin.angle, prominence_deg=30.0, onset=0.05)
    assert len(cycles) == 5
    s0 = _onset_fraction(0.05)  # ≈ 0.103: the rate threshold cuts this much at each end
    for c, t0, d in zip(cycles, starts, DURATION_S, strict=True):
        # 1° noise moves the 5% rate crossing by < 1% of the lift (rate noise ≈ 5°/s against
        # a rate slope of ≈ 1500°/s² there); 2% is a margin of about 3 standard deviations.
        assert c.start_s == pytest.approx(t0 + s0 * d, abs=0.02 * d)
        assert c.end_s == pytest.approx(t0 + (1 - s0) * d, abs=0.02 * d)
        assert c.rise_deg > 300.0


def test_middle_three_are_kept_and_ranges_widened(lift):
    problem, genes = lift
    rec, _ = synthesise(problem, genes, noise_deg=1.0)
    found = measured.analyse(rec, problem.task)
    assert found.measurement.kept == (1, 2, 3)
    assert found.source == "measured" and found.run is None
    assert len(found.report.time_s) == 128
    deg = np.degrees(found.report.angle)
    for i, joint in enumerate(JOINTS):
        lo, hi = found.task.ranges_deg[joint]
        assert lo <= deg[:, i].min() and deg[:, i].max() <= hi
        if joint in found.measurement.widened:
            assert found.measurement.widened[joint]["from"] == tuple(problem.task.ranges_deg[joint])
    assert found.violations["range"] == 0.0


def test_too_few_lifts_is_a_clear_error(lift):
    problem, genes = lift
    rec, _ = synthesise(problem, genes, noise_deg=0.0)
    with pytest.raises(ValueError, match=r"synthetic\.csv.*5 lifts found.*6 needed.*keep fewer"):
        measured.analyse(rec, problem.task, processing=processing.Processing(keep=6))


# -- recovering the known moments ---------------------------------------------------------------


def test_noise_free_recording_recovers_the_moments(lift):
    """Without noise only the filter acts: the lift's acceleration content lies below ~2 Hz,
    where the three zero-lag passes of the 4 Hz Butterworth filter (gain |H|⁶) pass more
    than 98.8%, and the smooth lift has no kink for the filter to round off. So the moments
    must agree within 1% of each joint's peak (measured: about 0.1%)."""
    problem, genes = lift
    rec, starts = synthesise(problem, genes, noise_deg=0.0)
    found = measured.analyse(rec, problem.task)
    known = truth(problem, genes, found, starts)
    rms, peak = _moment_error(found, known)
    assert np.all(rms <= 0.01 * peak)
    assert np.degrees(np.abs(found.report.angle - known.angle)).max() < 0.05


def _moment_noise(task: Task, angle: np.ndarray, *, noise_deg: float, cycles: int) -> np.ndarray:
    """The moment noise (N·m, per joint) that angle noise leaves after the processing.

    White angle noise of σ at 100 Hz leaves an acceleration noise σ_a after filtering,
    differentiating twice and filtering again (measured here by running pure noise through
    `processing.smooth`: about 0.8 rad/s² for σ = 1°); averaging `cycles` lifts divides it by
    √cycles. Joint i's moment picks it up through row i of the mass matrix M(θ), so its
    noise is ‖M_i· σ_a‖ / √cycles, taken at the posture where that is largest.
    """
    rng = np.random.default_rng(1)
    n = 6000
    noise = recording.Recording("noise", np.arange(n) / RATE_HZ,
                               rng.normal(0.0, noise_deg, (n, len(JOINTS))), {})
    sigma_a = processing.smooth(noise, cutoff_hz=4.0).acceleration[500:-500].std(axis=0)
    model = Body.for_task(task).model
    data = mujoco.MjData(model)
    mass = np.zeros((model.nv, model.nv))
    worst = np.zeros(len(JOINTS))
    for q in lmodel.paper_to_qpos(angle):
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, mass)
        worst = np.maximum(worst, np.linalg.norm(mass * sigma_a, axis=1))
    return worst / np.sqrt(cycles)


def test_noisy_recording_recovers_the_moments(lift):
    """With 1° of white noise at 100 Hz the error is the noise that survives the filter in
    the accelerations (angle noise after filtering is ≈ 0.27°, worth < 2 N·m of gravity
    moment; velocity noise ≈ 3°/s is negligible in the Coriolis terms). Its expected RMS
    is `_moment_noise` (≈ 35, 22, 10, 2, 1 N·m, ankle to elbow): the ankle carries the
    inertia of the whole body above it. Over 40 noise seeds the RMS error stayed below 1.7
    times that; the test allows 2.5 times it plus the noise-free 1% of the peak."""
    problem, genes = lift
    rec, starts = synthesise(problem, genes, noise_deg=1.0, seed=7)
    found = measured.analyse(rec, problem.task)
    known = truth(problem, genes, found, starts)
    rms, peak = _moment_error(found, known)
    floor = _moment_noise(found.task, known.angle, noise_deg=1.0, cycles=3)
    assert np.all(rms <= 2.5 * floor + 0.01 * peak), (rms, floor)
    # angles: filtered noise 0.27° / √3 per sample; 1° bounds its peak over the lift.
    assert np.degrees(np.abs(found.report.angle - known.angle)).max() < 1.0


# -- files ---------------------------------------------------------------------------------------


def write_csv(rec: recording.Recording, path: Path) -> Path:
    rows = np.column_stack([rec.time_s, rec.angle_deg])
    header = ", ".join(recording.CSV_COLUMNS)
    np.savetxt(path, rows, delimiter=",", header=header, comments="", fmt="%.10g")
    return path


def test_csv_round_trip(lift, tmp_path):
    problem, genes = lift
    rec, _ = synthesise(problem, genes, noise_deg=1.0)
    back = recording.read(write_csv(rec, tmp_path / "lifts.csv"))
    np.testing.assert_allclose(back.time_s, rec.time_s, atol=1e-12)
    np.testing.assert_allclose(back.angle_deg, rec.angle_deg, rtol=1e-9)
    assert back.rate_hz == pytest.approx(RATE_HZ)
    assert back.mapping["knee"] == "knee_deg"


def _mot(path: Path, columns: dict[str, np.ndarray], *, degrees: bool = True) -> Path:
    names = list(columns)
    lines = ["Coordinates", "version=1", f"nRows={len(columns['time'])}",
             f"nColumns={len(names)}", f"inDegrees={'yes' if degrees else 'no'}", "endheader",
             "\t".join(names)]
    lines += ["\t".join(f"{columns[n][r]:.10g}" for n in names)
              for r in range(len(columns["time"]))]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _opensim_columns(paper: np.ndarray, *, knee_negative: bool, foot_tilt_deg: float = 0.0
                     ) -> dict[str, np.ndarray]:
    """Rajagopal / gait2392 coordinates whose chain gives these 5-link paper angles: right and
    left differ by ±2°, the lumbar extension is 10°, the pelvis tilt follows from the shank
    (pelvis_tilt = shank − 90 − hip_flexion + knee flexion), and the foot tilts by
    foot_tilt_deg (ankle_angle = 90 − shank + tilt)."""
    t = np.arange(len(paper)) / RATE_HZ
    lumbar = np.full(len(t), 10.0)
    flexion = 180.0 - paper[:, 1]
    hip = 180.0 - paper[:, 2] + lumbar
    cols = {"time": t, "pelvis_tilt": paper[:, 0] - 90.0 - hip + flexion,
            "lumbar_extension": lumbar}
    for side, offset in (("r", 2.0), ("l", -2.0)):
        cols[f"ankle_angle_{side}"] = 90.0 - paper[:, 0] + foot_tilt_deg + offset
        cols[f"knee_angle_{side}"] = (-flexion if knee_negative else flexion) + offset
        cols[f"hip_flexion_{side}"] = hip + offset
        cols[f"arm_flex_{side}"] = paper[:, 3] + offset
        cols[f"elbow_flex_{side}"] = 180.0 - paper[:, 4] + offset
    return cols


@pytest.mark.parametrize(("model", "degrees"), [("gait2392", True), ("rajagopal", False)])
def test_opensim_chain_maps_onto_the_paper_angles(lift, tmp_path, model, degrees):
    problem, genes = lift
    rec, _ = synthesise(problem, genes, noise_deg=0.0)
    cols = _opensim_columns(rec.angle_deg, knee_negative=model == "gait2392")
    if not degrees:
        cols = {k: v if k == "time" else np.radians(v) for k, v in cols.items()}
    path = _mot(tmp_path / "ik.mot", cols, degrees=degrees)
    five = recording.read(path, lumbar=False)
    assert five.joints == JOINTS
    np.testing.assert_allclose(five.angle_deg, rec.angle_deg, atol=1e-6)
    sign = "negative" if model == "gait2392" else "positive"
    assert five.mapping["knee"].endswith(f"(knee flexion {sign}))")
    assert five.mapping["hip"] == "180 - mean(hip_flexion_r, hip_flexion_l) + lumbar_extension"
    assert any("lumped" in note for note in five.notes)
    # With pelvis and lumbar coordinates the lumbar model is the default: the hip is then
    # thigh-pelvis and the lumbar joint pelvis-thorax.
    six = recording.read(path)
    assert six.joints == LUMBAR_JOINTS
    expected = np.insert(rec.angle_deg, 3, 190.0, axis=1)  # lumbar = 180 + 10
    expected[:, 2] -= 10.0
    np.testing.assert_allclose(six.angle_deg, expected, atol=1e-6)
    np.testing.assert_allclose(six.foot_tilt_deg, 0.0, atol=1e-6)  # 10 digits in the file


def test_the_shank_comes_from_the_chain_not_the_tilting_foot(lift, tmp_path):
    problem, genes = lift
    rec, _ = synthesise(problem, genes, noise_deg=0.0)
    small = recording.read(_mot(tmp_path / "a.mot", _opensim_columns(
        rec.angle_deg, knee_negative=False, foot_tilt_deg=3.0)), lumbar=False)
    # A foot tilted by 3° leaves the shank (and the paper ankle) as it is, and is reported.
    np.testing.assert_allclose(small.angle_deg, rec.angle_deg, atol=1e-6)
    np.testing.assert_allclose(small.foot_tilt_deg, 3.0, atol=1e-6)
    assert not any("foot tilts" in note for note in small.notes)
    big = recording.read(_mot(tmp_path / "b.mot", _opensim_columns(
        rec.angle_deg, knee_negative=False, foot_tilt_deg=8.0)), lumbar=False)
    assert any("foot tilts up to 8.0 deg" in note for note in big.notes)


def test_opensim_one_side_and_no_lumbar(tmp_path):
    t = np.arange(40) / RATE_HZ
    one = np.ones(40)
    cols = {"time": t, "ankle_angle_l": 10 * one, "knee_angle_l": -30 * one,
            "hip_flexion_l": 40 * one, "arm_flex_l": 20 * one, "elbow_flex_l": 50 * one}
    rec = recording.read(_mot(tmp_path / "left.sto", cols))
    # No pelvis_tilt: the chain starts at the flat foot (shank = 90 − ankle_angle).
    np.testing.assert_allclose(rec.angle_deg[0], [80.0, 150.0, 140.0, 20.0, 130.0])
    assert rec.mapping["hip"] == "180 - hip_flexion_l"
    assert rec.joints == JOINTS and rec.foot_tilt_deg is None


def test_side_selection(tmp_path):
    t = np.arange(40) / RATE_HZ
    one = np.ones(40)
    cols = {"time": t, **{f"{stem}_{side}": value * one for side, k in (("r", 1), ("l", -1))
                          for stem, value in (("ankle_angle", 10 + 2 * k),
                                              ("knee_angle", 30 + 2 * k),
                                              ("hip_flexion", 40 + 2 * k),
                                              ("arm_flex", 20.0), ("elbow_flex", 50.0))}}
    path = _mot(tmp_path / "sides.mot", cols)
    right = recording.read(path, side="right").angle_deg[0]
    left = recording.read(path, side="left").angle_deg[0]
    mean = recording.read(path).angle_deg[0]
    np.testing.assert_allclose(right[:3], [78.0, 148.0, 138.0])
    np.testing.assert_allclose(left[:3], [82.0, 152.0, 142.0])
    np.testing.assert_allclose(mean[:3], [80.0, 150.0, 140.0])


def test_missing_arms_need_a_fixed_posture(tmp_path):
    t = np.arange(40) / RATE_HZ
    one = np.ones(40)
    cols = {"time": t, "pelvis_tilt": 0 * one, "ankle_angle_r": 10 * one,
            "knee_angle_r": -30 * one, "hip_flexion_r": 20 * one}
    path = _mot(tmp_path / "legs.mot", cols)
    with pytest.raises(ValueError) as err:
        recording.read(path)
    _one_line(err, "legs.mot", "no arm coordinates", "--arms 0 180")
    rec = recording.read(path, arms_deg=(15.0, 160.0))
    np.testing.assert_allclose(rec.angle_deg[0, 3:], [15.0, 160.0])
    assert any("arms fixed" in note for note in rec.notes)


def test_old_header_without_in_degrees_reads_as_opensim_does(tmp_path):
    t = np.arange(40) / RATE_HZ
    one = np.ones(40)
    coords = {"ankle_angle_r": 10 * one, "knee_angle_r": 30 * one, "hip_flexion_r": 40 * one,
              "arm_flex_r": 20 * one, "elbow_flex_r": 50 * one}
    text = ("Coordinates\nnRows=40\nnColumns=6\nendheader\n" + "\t".join(["time", *coords])
            + "\n" + "\n".join("\t".join(f"{v:g}" for v in (t[i], *(c[i] for c in
                                                                      coords.values())))
                                for i in range(40)) + "\n")
    (tmp_path / "old.mot").write_text(text, encoding="utf-8")
    mot = recording.read(tmp_path / "old.mot")  # version < 1, .mot: degrees
    np.testing.assert_allclose(mot.angle_deg[0], [80.0, 150.0, 140.0, 20.0, 130.0])
    assert "read in degrees" in mot.notes[0]
    (tmp_path / "old.sto").write_text(text, encoding="utf-8")
    with pytest.raises(ValueError) as err:  # .sto: radians, so 40 "rad" is 2292 deg: refused
        recording.read(tmp_path / "old.sto")
    _one_line(err, "old.sto", "inDegrees=yes")


def test_millisecond_rounded_60_hz_times_are_resampled(tmp_path):
    t = np.round(np.arange(120) / 60.0, 3)  # steps of 0.016 and 0.017 s
    one = np.ones(120)
    cols = {"time": t, "ankle_angle_r": 10 * one, "knee_angle_r": 30 * t,
            "hip_flexion_r": 40 * one, "arm_flex_r": 20 * one, "elbow_flex_r": 50 * one}
    rec = recording.read(_mot(tmp_path / "ms.mot", cols))
    assert rec.rate_hz == pytest.approx(60.0, rel=1e-3)
    np.testing.assert_allclose(np.diff(rec.time_s), np.diff(rec.time_s)[0], rtol=1e-9)
    np.testing.assert_allclose(rec.angle_deg[:, 1], 180.0 - 30.0 * (rec.time_s + t[0]),
                               atol=1e-9)  # a linear signal is resampled exactly
    assert any("resampled" in note for note in rec.notes)


def _walk(n: int = 400) -> dict[str, np.ndarray]:
    """Walking-like coordinates: the hips swing in opposite phase by ±25°."""
    t = np.arange(n) / RATE_HZ
    swing = 25.0 * np.sin(2 * np.pi * t)
    cols = {"time": t, "pelvis_tilt": np.zeros(n), "lumbar_extension": np.zeros(n)}
    for side, phase in (("r", 1.0), ("l", -1.0)):
        cols[f"hip_flexion_{side}"] = phase * swing
        cols[f"knee_angle_{side}"] = 20.0 + 20.0 * np.sin(2 * np.pi * t + phase)
        cols[f"ankle_angle_{side}"] = 5.0 * np.sin(2 * np.pi * t)
        cols[f"arm_flex_{side}"] = -phase * 0.5 * swing
        cols[f"elbow_flex_{side}"] = np.full(n, 20.0)
    return cols


def test_walking_is_refused(tmp_path):
    treadmill = _walk()
    with pytest.raises(ValueError) as err:
        recording.read(_mot(tmp_path / "walk.mot", treadmill))
    _one_line(err, "walk.mot", "opposite phase", "walking")
    overground = {**{k: v for k, v in _walk().items() if not k.startswith("hip_flexion_l")},
                  "pelvis_tx": 1.2 * np.arange(400) / RATE_HZ}
    with pytest.raises(ValueError) as err:
        recording.read(_mot(tmp_path / "over.mot", overground))
    _one_line(err, "over.mot", "the pelvis travels 4.79 m", "walking")


def test_a_jump_is_refused(tmp_path):
    n = 300
    t = np.arange(n) / RATE_HZ
    crouch = 60.0 * np.sin(np.pi * t / 3.0) ** 2
    cols = {"time": t, "pelvis_tilt": np.zeros(n), "pelvis_ty": 1.0 - 0.003 * crouch,
            "ankle_angle_r": 0.5 * crouch, "knee_angle_r": crouch, "hip_flexion_r": crouch,
            "arm_flex_r": np.zeros(n), "elbow_flex_r": np.zeros(n)}
    cols["pelvis_ty"][200:230] += 0.25  # flight
    with pytest.raises(ValueError) as err:
        recording.read(_mot(tmp_path / "jump.mot", cols))
    _one_line(err, "jump.mot", "the pelvis rises", "feet leave the ground")


def _one_line(err: pytest.ExceptionInfo, *words: str) -> None:
    text = str(err.value)
    assert "\n" not in text
    for word in words:
        assert word in text, text


def _table(n: int = 50) -> np.ndarray:
    t = np.arange(n) / RATE_HZ
    return np.column_stack([t, np.tile([60.0, 90.0, 90.0, 20.0, 150.0], (n, 1))])


def _write(path: Path, header: str, rows: np.ndarray) -> Path:
    np.savetxt(path, rows, delimiter=",", header=header, comments="", fmt="%.6g")
    return path


HEADER = ",".join(recording.CSV_COLUMNS)


def test_missing_column(tmp_path):
    path = _write(tmp_path / "a.csv", HEADER.replace("knee_deg", "knee"), _table())
    with pytest.raises(ValueError) as err:
        recording.read(path)
    _one_line(err, "a.csv", "no column knee_deg", "the header must name time_s")


def test_non_monotonic_time(tmp_path):
    rows = _table()
    rows[[10, 11], 0] = rows[[11, 10], 0]
    with pytest.raises(ValueError) as err:
        recording.read(_write(tmp_path / "b.csv", HEADER, rows))
    _one_line(err, "b.csv", "time_s does not increase at data row 12", "sort the rows")


def test_nan(tmp_path):
    rows = _table()
    rows[5:8, 3] = np.nan
    with pytest.raises(ValueError) as err:
        recording.read(_write(tmp_path / "c.csv", HEADER, rows))
    _one_line(err, "c.csv", "3 missing or non-finite values in hip_deg", "first at data row 6",
              "interpolate")


def test_too_short_to_filter(tmp_path):
    with pytest.raises(ValueError) as err:
        recording.read(_write(tmp_path / "d.csv", HEADER, _table(10)))
    _one_line(err, "d.csv", "10 samples are too short to filter", "at least 16 samples")


def test_uneven_sampling(tmp_path):
    rows = _table()
    rows[20:, 0] += 0.006  # a gap of 0.6 sample: more than jitter
    with pytest.raises(ValueError) as err:
        recording.read(_write(tmp_path / "e.csv", HEADER, rows))
    _one_line(err, "e.csv", "sample intervals range", "resample to a constant rate")
    rows = _table()
    rows[20, 0] += 0.003  # one stamp 0.3 sample late: jitter, resampled
    assert any("resampled" in n for n in recording.read(_write(tmp_path / "j.csv", HEADER,
                                                               rows)).notes)


def test_not_a_number_and_bad_files(tmp_path):
    path = tmp_path / "f.csv"
    path.write_text(HEADER + "\n0,1,2,x,4,5\n", encoding="utf-8")
    with pytest.raises(ValueError) as err:
        recording.read(path)
    _one_line(err, "f.csv", "column hip_deg: 'x' is not a number")
    with pytest.raises(ValueError) as err:
        recording.read(tmp_path / "g.txt")
    _one_line(err, "g.txt", "unknown file type '.txt'", ".csv or an OpenSim .mot/.sto")
    with pytest.raises(ValueError) as err:
        recording.read(tmp_path / "missing.csv")
    _one_line(err, "missing.csv", "no such file")
    (tmp_path / "h.mot").write_text("time\tknee_angle_r\n0\t1\n", encoding="utf-8")
    with pytest.raises(ValueError) as err:
        recording.read(tmp_path / "h.mot")
    _one_line(err, "h.mot", "no 'endheader' line")
    cols = {"time": np.arange(40) / RATE_HZ, "knee_angle_r": np.zeros(40)}
    with pytest.raises(ValueError) as err:
        recording.read(_mot(tmp_path / "i.mot", cols))
    _one_line(err, "i.mot", "no coordinate hip_flexion_r or hip_flexion_l, ankle_angle_r or "
              "ankle_angle_l", "gait2392")


def test_cutoff_above_nyquist(lift):
    problem, genes = lift
    rec, _ = synthesise(problem, genes, noise_deg=0.0)
    with pytest.raises(ValueError) as err:
        measured.analyse(rec, problem.task, processing=processing.Processing(cutoff_hz=60.0))
    _one_line(err, "synthetic.csv", "not below the Nyquist frequency 50 Hz", "lower the cutoff")


# -- result files ------------------------------------------------------------------------------


def test_result_files_round_trip(lift, tmp_path):
    problem, genes = lift
    rec, _ = synthesise(problem, genes, noise_deg=1.0)
    found = measured.analyse(rec, problem.task)
    out = tmp_path / "measured"
    written = pipeline.write_outputs(found, out, outputs=pipeline.Outputs(video=False,
                                                                          plots=False))
    data = results_file(written).to_dict()
    assert data == json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert data["source"] == "measured" and "verification" not in data
    assert data["optimizer"]["settings"] is None and data["optimizer"]["generations"] == 0
    assert [c["kept"] for c in data["measured"]["cycles"]] == [False, True, True, True, False]
    assert data["verdict"]["joints"].keys() == set(JOINTS)
    back = results.read(out).lift()
    assert back.source == "measured"
    assert back.measurement == found.measurement
    np.testing.assert_allclose(back.J, found.J, rtol=1e-12)
    np.testing.assert_allclose(back.report.moment, found.report.moment, atol=1e-9)
    # verify recomputes a measured lift from its saved states (no replays: it has no plan).
    again = reverify(out)
    assert again.verification is None and again.differences == () and again.passed


# -- command line ------------------------------------------------------------------------------


def _liftmj(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "liftmj", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=600)


def test_cli_measure_and_predict(lift, tmp_path):
    problem, genes = lift
    rec, _ = synthesise(problem, genes, noise_deg=1.0)
    csv_path = write_csv(rec, tmp_path / "lifts.csv")
    done = _liftmj("measure", str(csv_path), "--out", "m", "--no-video", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "peak |M|" in done.stdout
    # Each assumption is said once, in the summary (not also on stderr).
    said = done.stdout + done.stderr
    assert said.count("assumed subject age") == 1, said
    for name in ("results.json", "timeseries.csv", "trajectory.npz", "model.xml", "moments.png"):
        assert (tmp_path / "m" / name).is_file()
    assert not (tmp_path / "m" / "convergence.png").exists()
    done = _liftmj("measure", str(csv_path), "--out", "mp", "--predict", "--no-video",
                   "--no-plots", "--generations", "2", "--population", "8",
                   "--polish-evaluations", "0", "--figure-format", "svg", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "moment difference" in done.stdout
    for name in ("measured/results.json", "predicted/results.json", "comparison.json",
                 "compare_angles.svg", "compare_moments.svg"):
        assert (tmp_path / "mp" / name).is_file()
    comparison = json.loads((tmp_path / "mp" / "comparison.json").read_text())
    assert comparison["duration_s"]["measured"] == comparison["duration_s"]["predicted"]


def test_cli_bad_file_exits_2_and_writes_nothing(tmp_path):
    bad = _write(tmp_path / "bad.csv", HEADER.replace("hip_deg", "hip"), _table())
    done = _liftmj("measure", str(bad), "--out", "out", cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "bad.csv" in done.stderr
    assert not (tmp_path / "out").exists()
    done = _liftmj("measure", str(bad), "--duration", "2", cwd=tmp_path)
    assert done.returncode == 2 and "--duration is taken from the recording" in done.stderr
