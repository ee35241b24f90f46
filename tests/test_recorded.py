"""Real recordings: a public motion-capture squat against the force-plate inverse dynamics of
the same trial, liftmj's own motion.mot read back, and force-plate files.

Data: `tests/data/opencap_squat/` (an excerpt of Uhlrich et al. 2022's OpenCap subject 2,
processed by AddBiomechanics, CC BY 4.0; see tests/data/README.md). The reference moments
are OpenSim's inverse dynamics with the trial's force plates and the subject's own
AddBiomechanics-fitted model (per side; flexion and dorsiflexion positive).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from liftmj.analysis import measured
from liftmj.body import Body
from liftmj.io import interchange
from liftmj.motion import ground, recording, storage
from liftmj.optimise import ga
from liftmj.optimise.solve import solve
from liftmj.records import Lift
from liftmj.task import LUMBAR_JOINTS, Load, Subject, Task

DATA = Path(__file__).resolve().parent / "data" / "opencap_squat"
SUBJECT = Subject(mass_kg=78.2, stature_m=1.96, age_years=25.0, gender="male")
TINY = ga.GAConfig.default().replace(population=8, generations=2, polish=None)
#: How far liftmj's moments at the bottom of the squat may be from the force-plate reference
#: (relative). Not the 20 % / 25 % the recordings issue asks for: with published segment
#: tables (Winter, de Leva) liftmj's trunk and arms are 25-30 % heavier than the subject's
#: AddBiomechanics-fitted model that produced the reference, which puts the hip and lumbar
#: moments 40-60 % high and the knee 50-55 % low at the bottom (docs/measured.md). These
#: bounds hold the mapping's correctness (signs, magnitudes) against regressions: the
#: foot-relative mapping of earlier versions put the knee's sign wrong and the ankle 4-25x.
BOUNDS = {"hip": 0.6, "knee": 0.6, "lumbar": 0.7, "ankle": 2.0}


def _reference() -> dict[str, np.ndarray]:
    """Both sides together, liftmj's signs (extension / plantarflexion positive)."""
    c = storage.read(str(DATA / "squats1_id_excerpt.sto"), coordinates=False).columns
    return {"time": c["time"],
            "hip": -(c["hip_flexion_r_moment"] + c["hip_flexion_l_moment"]),
            "knee": -(c["knee_angle_r_moment"] + c["knee_angle_l_moment"]),
            "ankle": -(c["ankle_angle_r_moment"] + c["ankle_angle_l_moment"]),
            "lumbar": c["lumbar_extension_moment"]}


@pytest.fixture(scope="module")
def squat() -> tuple[recording.Recording, Lift]:
    rec = recording.read(DATA / "squats1_ik_excerpt.mot")
    task = Task.sample().replace(subject=SUBJECT, load=Load(mass_kg=0.0))
    return rec, measured.analyse(rec, task)


def _averaged_reference(rec: recording.Recording, lift: Lift) -> dict[str, np.ndarray]:
    """The reference over the same lifts, time-normalised as liftmj averaged them."""
    ref, m = _reference(), lift.measurement
    assert m is not None
    u = lift.report.time_s / lift.report.time_s[-1]
    cycles = [m.cycles[i] for i in m.kept]
    return {k: np.mean([np.interp(rec.time_offset_s + c.start_s + u * c.duration_s,
                                  ref["time"], v) for c in cycles], axis=0)
            for k, v in ref.items() if k != "time"}


def test_recorded_squat_uses_the_lumbar_model_and_the_chain(squat) -> None:
    rec, lift = squat
    assert rec.joints == LUMBAR_JOINTS and lift.task.lumbar
    assert "pelvis_tilt" in rec.mapping["ankle"]  # the shank from the chain, not the foot
    assert rec.foot_tilt_deg is not None and np.abs(rec.foot_tilt_deg).max() < 5.0
    assert lift.measurement is not None and len(lift.measurement.kept) == 3


def test_recorded_squat_moments_at_the_bottom_against_force_plates(squat) -> None:
    rec, lift = squat
    ref = _averaged_reference(rec, lift)
    joints = lift.task.joints
    for joint, bound in BOUNDS.items():
        mine = lift.report.moment[0, joints.index(joint)]
        theirs = ref[joint][0]
        assert np.sign(mine) == np.sign(theirs), joint  # the same sign (extension)
        assert abs(mine / theirs - 1.0) < bound, (joint, mine, theirs)


@pytest.fixture(scope="module")
def own_model_squat() -> tuple[recording.Recording, Lift]:
    """The squat analysed with the subject's own segment parameters (their OpenSim model)."""
    rec = recording.read(DATA / "squats1_ik_excerpt.mot")
    task = Task.sample().replace(subject=SUBJECT, load=Load(mass_kg=0.0),
                                 segments=str(DATA / "subject2_skeleton.osim"))
    return rec, measured.analyse(rec, task)


def test_with_the_subjects_own_segments_the_bottom_matches_the_force_plates(
        own_model_squat) -> None:
    """The recordings issue's criterion: at the bottom the hip and knee within 20 % and the
    ankle within 25 % of the force-plate inverse dynamics, with its sign, and the implied
    centre of pressure inside the foot."""
    rec, lift = own_model_squat
    ref = _averaged_reference(rec, lift)
    joints = lift.task.joints
    for joint, bound in (("hip", 0.20), ("knee", 0.20), ("ankle", 0.25), ("lumbar", 0.20)):
        mine, theirs = lift.report.moment[0, joints.index(joint)], ref[joint][0]
        assert np.sign(mine) == np.sign(theirs), joint
        assert abs(mine / theirs - 1.0) < bound, (joint, mine, theirs)
    body = Body.for_task(lift.task)
    assert body.heel_x_m < lift.report.kinetics.cop_x[0] < body.toe_x_m
    # Through the rise too, the hip and lumbar moments follow the plates closely.
    for joint, rms_Nm in (("hip", 20.0), ("lumbar", 15.0)):
        mine = lift.report.moment[:, joints.index(joint)]
        assert np.sqrt(np.mean((mine - ref[joint]) ** 2)) < rms_Nm, joint


def test_recorded_squat_centre_of_pressure_stays_on_the_foot_at_the_bottom(squat) -> None:
    _, lift = squat
    body = Body.for_task(lift.task)
    cop = lift.report.kinetics.cop_x
    assert body.heel_x_m < cop[0] < body.toe_x_m
    # Over the rise it leaves the foot by at most a few centimetres (warned about).
    outside = np.maximum(body.heel_x_m - cop, cop - body.toe_x_m)
    assert outside.max() < 0.05


def test_motion_mot_reads_back(tmp_path: Path) -> None:
    lift = solve(Task.sample(), seed=0, ga_config=TINY)
    interchange.write(lift.report, tmp_path)
    back = recording.read(tmp_path / "motion.mot")
    assert back.joints == lift.task.joints
    np.testing.assert_allclose(back.angle_deg, np.degrees(lift.report.angle), atol=1e-9)
    assert "no pelvis_tilt" in back.mapping["ankle"]


def _plates(path: Path, time_s: np.ndarray, vertical: np.ndarray, forward: np.ndarray,
            cop: np.ndarray) -> Path:
    """An external-loads file of two plates sharing the load equally."""
    labels = ["time"]
    columns = [time_s]
    for side in ("r", "l"):
        for axis, values in (("vx", forward / 2), ("vy", vertical / 2), ("vz", 0 * time_s),
                             ("px", cop), ("py", 0 * time_s), ("pz", 0 * time_s)):
            labels.append(f"ground_force_{side}_{axis}")
            columns.append(values)
    interchange.write_storage(path, "GRF", time_s, tuple(labels[1:]),
                              np.column_stack(columns[1:]), in_degrees=False)
    return path


def test_force_plates_are_compared_with_the_implied_ground_reaction(squat, tmp_path) -> None:
    rec, lift = squat
    k, m = lift.report.kinetics, lift.measurement
    assert m is not None
    # Plates that measure exactly what the model implies, on the recording's own clock
    # (each lift's ground reaction laid at its place in the recording; the lab CoP offset
    # by 0.4 m, which the excursion comparison removes).
    t = rec.time_offset_s + rec.time_s
    vertical, forward, cop = (np.full_like(t, np.nan) for _ in range(3))
    for i in m.kept:
        c = m.cycles[i]
        inside = (t >= rec.time_offset_s + c.start_s) & (t <= rec.time_offset_s + c.end_s)
        u = (t[inside] - rec.time_offset_s - c.start_s) / c.duration_s
        s = lift.report.time_s / lift.report.time_s[-1]
        vertical[inside] = np.interp(u, s, k.ground_force[:, 1])
        forward[inside] = np.interp(u, s, k.ground_force[:, 0])
        cop[inside] = 0.4 + np.interp(u, s, k.cop_x)
    good = np.isfinite(vertical)
    vertical[~good], forward[~good], cop[~good] = Body.for_task(lift.task).weight_N, 0.0, 0.4
    same = _plates(tmp_path / "same.mot", t, vertical, forward, cop)
    task = Task.sample().replace(subject=SUBJECT, load=Load(mass_kg=0.0))
    found = measured.analyse(rec, task, ground=ground.read_ground(str(same)))
    g = found.measurement.ground
    assert g is not None
    # Not zero: the lifts differ from their average; small against body weight.
    assert g.vertical_rms_fraction < 0.05
    assert g.cop_rms_m < 0.02
    assert not any("force plates" in w for w in found.measurement.warnings)
    off = _plates(tmp_path / "off.mot", t, 1.4 * vertical, forward, cop)
    found = measured.analyse(rec, task, ground=ground.read_ground(str(off)))
    assert found.measurement.ground.vertical_rms_fraction > 0.15
    assert any("force plates" in w for w in found.measurement.warnings)


def _liftmj(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "liftmj", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=600)


def test_cli_measures_the_squat_and_says_what_it_assumed(tmp_path: Path) -> None:
    done = _liftmj("measure", str(DATA / "squats1_ik_excerpt.mot"), "--mass", "78.2",
                   "--height", "1.96", "--load", "0", "--no-video", "--no-plots", "--out", "sq",
                   cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "assumed subject age 25 years" in done.stdout
    assert "assumed subject mass" not in done.stdout
    assert "optimiser:" not in done.stdout  # a measured motion has no optimiser
    assert "lumbar" in done.stdout
    # Said once (in the summary), and a bodyweight squat gets no lifting index of 0.00.
    assert (done.stdout + done.stderr).count("assumed subject age") == 1
    assert "NIOSH: no load" in done.stdout and "lifting index 0.00" not in done.stdout


def test_cli_refuses_walking_in_one_line(tmp_path: Path) -> None:
    n = 300
    t = np.arange(n) / 100.0
    swing = 25.0 * np.sin(2 * np.pi * t)
    labels = ("pelvis_tilt", "hip_flexion_r", "knee_angle_r", "ankle_angle_r",
              "hip_flexion_l", "knee_angle_l", "ankle_angle_l")
    values = np.column_stack([0 * t, swing, 20 + 0 * t, 0 * t, -swing, 20 + 0 * t, 0 * t])
    interchange.write_storage(tmp_path / "walk.mot", "walk", t, labels, values, in_degrees=True)
    done = _liftmj("measure", "walk.mot", "--arms", "0", "180", "--out", "w", cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "walking" in done.stderr
    assert not (tmp_path / "w").exists()
