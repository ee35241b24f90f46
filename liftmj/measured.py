"""Measured lifts: joint angles from a recording, processed as in the seed, analysed like a
prediction (inverse dynamics, strength, MUR, work, energy, balance, verdicts).

Input: a `liftmj.recording.Recording` (`read`: a CSV of `CSV_COLUMNS`, paper-convention
angles in degrees, or an OpenSim `.mot`/`.sto` mapped by `opensim_angles`). Processing (the
seed's section 2; details in docs/measured.md):

1. `smooth`: 4th-order Butterworth low-pass (`sosfiltfilt`, zero lag, `cutoff_hz` 4 Hz) of
   the angles, central differences (second-order Taylor series) for the velocities, the
   filter again, differences again for the accelerations, the filter again.
2. `split_cycles`: a lift is a rise of knee + hip (deg) from a prominent minimum (bent) to
   the next prominent maximum (upright) (`find_peaks`, `prominence_deg`; the recording's
   ends count as beyond both). It starts and ends where the rate of knee + hip crosses
   `onset` (5%) of its peak in that rise: well above the noise of the differentiated
   signal, so the bounds repeat from lift to lift and pauses are left out, with the slow
   first and last few percent of the motion (where the posture changes by under a degree).
3. `average_cycles`: the middle `keep` (3) lifts, time-normalised to `points` (128) and
   averaged; velocities and accelerations per unit normalised time, i.e. the derivatives of
   the averaged angles over the mean duration.

`measured_task` makes the averaged lift a `Task` (the template's subject, load and settings;
the measured duration and boundary conditions). Joint ranges the measured angles leave are
widened to admit them (rounded out to 0.1°) and reported: a measured motion is evidence of
the range, and the range penalty then measures only what a prediction could be blamed for.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np
from scipy import interpolate, signal

from liftmj.cost import Problem
from liftmj.recording import CSV_COLUMNS as CSV_COLUMNS
from liftmj.recording import FILTER_ORDER, Recording, _error
from liftmj.recording import opensim_angles as opensim_angles
from liftmj.recording import read as read
from liftmj.recording import read_csv as read_csv
from liftmj.recording import read_opensim as read_opensim
from liftmj.solve import Result
from liftmj.task import JOINTS, Task
from liftmj.trajectory import Samples

_KNEE, _HIP = JOINTS.index("knee"), JOINTS.index("hip")


@dataclasses.dataclass(frozen=True)
class Processing:
    """How a recording is filtered, split and averaged.

    Attributes:
        cutoff_hz: Low-pass cutoff, Hz (the seed's 4 Hz, from residual analysis).
        prominence_deg: Least rise (and fall) of knee + hip that counts as a lift, deg.
        onset: Fraction of the peak rate of knee + hip that starts and ends a lift.
        keep: Lifts averaged, taken from the middle of the recording (the seed's three).
        points: Samples of the time-normalised lift (the seed's 128).
    """

    cutoff_hz: float = 4.0
    prominence_deg: float = 30.0
    onset: float = 0.05
    keep: int = 3
    points: int = 128

    def __post_init__(self) -> None:
        for name, low, high in (("cutoff_hz", 0.0, np.inf), ("prominence_deg", 0.0, np.inf),
                                ("onset", 0.0, 1.0)):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and low < value < high):
                raise ValueError(f"{name} = {value!r} is invalid: expected a number in "
                                 f"({low:g}, {high:g})")
        for name, low in (("keep", 1), ("points", 9)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"{name} = {value!r} is invalid: expected a whole number "
                                 f">= {low}")


def smooth(rec: Recording, *, cutoff_hz: float) -> Samples:
    """Filtered angles and their filtered derivatives over the whole recording.

    Returns:
        Kinematics at `rec.time_s`: (n, 5) rad, rad/s, rad/s².
    """
    if not cutoff_hz < 0.5 * rec.rate_hz:
        raise _error(rec.path, f"the cutoff {cutoff_hz:g} Hz is not below the Nyquist "
                     f"frequency {0.5 * rec.rate_hz:g} Hz of this {rec.rate_hz:g} Hz recording",
                     "lower the cutoff")
    sos = signal.butter(FILTER_ORDER, cutoff_hz, fs=rec.rate_hz, output="sos")

    def low_pass(x: np.ndarray) -> np.ndarray:
        return signal.sosfiltfilt(sos, x, axis=0)

    angle = low_pass(np.radians(rec.angle_deg))
    velocity = low_pass(np.gradient(angle, rec.time_s, axis=0, edge_order=2))
    acceleration = low_pass(np.gradient(velocity, rec.time_s, axis=0, edge_order=2))
    return Samples(rec.time_s, angle, velocity, acceleration)


@dataclasses.dataclass(frozen=True)
class Cycle:
    """One lift in a recording.

    Attributes:
        start_s, end_s: Its first and last instant, s (between samples).
        rise_deg: Rise of knee + hip over the lift, deg.
    """

    start_s: float
    end_s: float
    rise_deg: float

    @property
    def duration_s(self) -> float:
        """Duration, s."""
        return self.end_s - self.start_s


def lift_signal(angle_rad: np.ndarray) -> np.ndarray:
    """knee + hip, deg, (n,): it rises in every lift, stoop (hip) or squat (both)."""
    return np.degrees(angle_rad[:, _KNEE] + angle_rad[:, _HIP])


def _crossing(t: np.ndarray, v: np.ndarray, i: int, level: float) -> float:
    """Time where v crosses `level` between samples i and i + 1 (linear interpolation)."""
    return float(t[i] + (level - v[i]) / (v[i + 1] - v[i]) * (t[i + 1] - t[i]))


def split_cycles(time_s: np.ndarray, angle_rad: np.ndarray, *, prominence_deg: float,
                 onset: float) -> tuple[Cycle, ...]:
    """The lifts of a recording (the rule of the module docstring).

    Args:
        time_s: (n,) s.
        angle_rad: (n, 5) filtered paper angles, rad.
        prominence_deg: Least prominence of the bent and upright extremes, deg.
        onset: A lift starts and ends where the lift signal's rate is this fraction of its
            peak rate in the lift.
    """
    s = lift_signal(angle_rad)
    v = np.gradient(s, time_s)
    lo, hi = [s.min() - 1.0], [s.max() + 1.0]  # the recording's ends count as beyond both
    tops = signal.find_peaks(np.concatenate([lo, s, lo]), prominence=prominence_deg)[0] - 1
    bottoms = signal.find_peaks(-np.concatenate([hi, s, hi]), prominence=prominence_deg)[0] - 1
    cycles = []
    for k, top in enumerate(tops):
        previous = tops[k - 1] if k else -1
        below = bottoms[(bottoms < top) & (bottoms > previous)]
        if not below.size:
            continue  # the recording starts bent: no complete lift before this top
        steep = below[-1] + int(np.argmax(v[below[-1]:top + 1]))
        level = onset * v[steep]
        slow_before = np.flatnonzero(v[below[-1]:steep] < level)
        slow_after = np.flatnonzero(v[steep:top + 1] < level)
        if not (slow_before.size and slow_after.size):
            continue  # the recording starts or ends during this lift
        first, last = below[-1] + int(slow_before[-1]), steep + int(slow_after[0]) - 1
        start_s, end_s = _crossing(time_s, v, first, level), _crossing(time_s, v, last, level)
        rise = np.interp([start_s, end_s], time_s, s)
        cycles.append(Cycle(start_s, end_s, float(rise[1] - rise[0])))
    return tuple(cycles)


def average_cycles(kin: Samples, cycles: tuple[Cycle, ...], *, points: int) -> Samples:
    """Time-normalise lifts to `points` samples and average them.

    Velocities and accelerations are rescaled to the mean duration D̄ before averaging
    (θ̇ · D_i / D̄, θ̈ · (D_i / D̄)²), so they are the derivatives of the averaged angles.

    Returns:
        Kinematics at linspace(0, D̄, points): (points, 5) rad, rad/s, rad/s².
    """
    splines = [interpolate.CubicSpline(kin.time_s, x, axis=0)
               for x in (kin.angle, kin.velocity, kin.acceleration)]
    mean_s = float(np.mean([c.duration_s for c in cycles]))
    u = np.linspace(0.0, 1.0, points)
    parts = []
    for c in cycles:
        t = c.start_s + u * c.duration_s
        scale = c.duration_s / mean_s
        parts.append([spline(t) * scale**order for order, spline in enumerate(splines)])
    angle, velocity, acceleration = np.mean(np.array(parts), axis=0)
    return Samples(np.linspace(0.0, mean_s, points), angle, velocity, acceleration)


def measured_task(template: Task, kin: Samples) -> tuple[Task, dict[str, dict[str, list]]]:
    """The task of a measured lift and the joint ranges widened to admit it.

    Returns:
        The task (the template with the measured duration, boundary conditions, ranges and
        samples = points − 1) and, per widened joint, its range `from` and `to` (deg).
    """
    deg = np.degrees(kin.angle)
    ranges, widened = dict(template.ranges_deg), {}
    for i, joint in enumerate(JOINTS):
        lo, hi = ranges[joint]
        new = (min(lo, np.floor(deg[:, i].min() * 10) / 10),
               max(hi, np.ceil(deg[:, i].max() * 10) / 10))
        if new != (lo, hi):
            ranges[joint] = new
            widened[joint] = {"from": [lo, hi], "to": list(new)}
    task = template.replace(
        duration_s=float(kin.time_s[-1]), start_deg=deg[0], end_deg=deg[-1],
        start_velocity_deg_s=np.degrees(kin.velocity[0]),
        end_velocity_deg_s=np.degrees(kin.velocity[-1]),
        start_acceleration_deg_s2=np.degrees(kin.acceleration[0]),
        end_acceleration_deg_s2=np.degrees(kin.acceleration[-1]),
        ranges_deg=ranges, samples=len(kin.time_s) - 1,
    )
    return task, widened


def result(task: Task, kin: Samples, *, wall_s: float = 0.0) -> Result:
    """The `Result` of a measured motion: its analysis at its own samples (no GA)."""
    problem = Problem(task, samples=len(kin.time_s) - 1)
    ev = problem.evaluate_kinematics(kin)
    return Result(task=task, genes=np.zeros(0), J=ev.J, terms=ev.terms,
                  violations=ev.violations, history=(), evaluations=0,
                  dynamics_samples=problem.dynamics_samples, wall_s=wall_s, seed=0, config=None,
                  stop_reason="measured", report=ev, source="measured")


@dataclasses.dataclass(frozen=True)
class Measurement:
    """A recording analysed.

    Attributes:
        recording: The recording.
        processing: The settings used.
        cycles: Every lift found.
        kept: Indices into `cycles` of the lifts averaged.
        widened: Joint ranges widened to admit the measured angles (see `measured_task`).
        result: The averaged lift analysed as a `Result` (source `measured`).
    """

    recording: Recording
    processing: Processing
    cycles: tuple[Cycle, ...]
    kept: tuple[int, ...]
    widened: dict[str, dict[str, list]]
    result: Result

    def section(self) -> dict[str, Any]:
        """The `measured` section of results.json."""
        rec = self.recording
        return {
            "file": rec.path, "rate_hz": rec.rate_hz, "samples": len(rec.time_s),
            "mapping": rec.mapping, "processing": dataclasses.asdict(self.processing),
            "filter": f"Butterworth order {FILTER_ORDER} low-pass, sosfiltfilt (zero lag), "
                      "after the angles and after each differentiation",
            "cycles": [dataclasses.asdict(c) | {"duration_s": c.duration_s, "kept": i in self.kept}
                       for i, c in enumerate(self.cycles)],
            "widened_ranges_deg": self.widened,
        }


def analyse(rec: Recording, template: Task, *, processing: Processing = Processing()
            ) -> Measurement:
    """Filter, split, average and analyse a recording.

    Args:
        rec: The recording.
        template: Subject, load, strength and settings (its lift is replaced by the measured).
        processing: Filter, cycle and averaging settings.

    Raises:
        ValueError: too few lifts, a cutoff above Nyquist, or an averaged lift that is not a
            valid task; the message names the file.
    """
    start = time.perf_counter()
    kin = smooth(rec, cutoff_hz=processing.cutoff_hz)
    cycles = split_cycles(rec.time_s, kin.angle, prominence_deg=processing.prominence_deg,
                          onset=processing.onset)
    keep = processing.keep
    if len(cycles) < keep:
        raise _error(rec.path, f"{len(cycles)} lifts found (a rise of knee + hip of at least "
                     f"{processing.prominence_deg:g} deg from bent to upright), {keep} needed",
                     "record more lifts, keep fewer or lower the prominence")
    first = (len(cycles) - keep) // 2
    kept = tuple(range(first, first + keep))
    avg = average_cycles(kin, tuple(cycles[i] for i in kept), points=processing.points)
    try:
        task, widened = measured_task(template, avg)
    except ValueError as e:
        raise _error(rec.path, f"the averaged lift is not a valid task ({e})",
                     "check the units (degrees) and the angle convention") from None
    res = result(task, avg)
    return Measurement(rec, processing, cycles, kept, widened,
                       dataclasses.replace(res, wall_s=time.perf_counter() - start))
