"""The records that flow between the stages: plain, frozen data, no behaviour.

- `Kinetics`: what inverse dynamics gives at sampled states (moments, ground reaction, centre
  of pressure, centre of mass, joint points).
- `Evaluation`: one motion analysed at its sample instants: angles and their derivatives,
  moments, strength, MUR, power, kinetics, the cost's terms and the constraint violations.
- `OptimiserRun`: how a predicted lift was found (genes, GA history, levels, counts, seed).
- `Measurement`: where a measured lift came from (file, processing, cycles, widened ranges).
- `Lift`: a task and its motion, predicted (with an `OptimiserRun`) or measured (with a
  `Measurement`).
- `RenderInfo`: what the video renderer did, or why it drew nothing.

Arrays inside these records are read-only and mappings are `FrozenMap`s: a record, once
made, does not change.
"""

from __future__ import annotations

import dataclasses
import enum
from collections.abc import Mapping
from typing import Any

import numpy as np

from liftmj._frozen import FrozenMap, readonly
from liftmj._schema import OMIT_IF_NONE, Section
from liftmj.optimise.ga import GAConfig, Generation, StopReason
from liftmj.task import JOINTS, LUMBAR_JOINTS, Task


class Source(enum.StrEnum):
    """Where a lift's motion comes from."""

    PREDICTED = "predicted"
    MEASURED = "measured"


def _freeze(record: Any, arrays: tuple[str, ...] = (), maps: tuple[str, ...] = ()) -> None:
    """Make the named array fields read-only arrays and the mapping fields FrozenMaps."""
    for name in arrays:
        object.__setattr__(record, name, readonly(getattr(record, name)))
    for name in maps:
        object.__setattr__(record, name, FrozenMap(getattr(record, name)))


def _joint_names(n: int) -> tuple[str, ...]:
    """The joints of an n-joint model (5: the paper's, 6: with the lumbar joint)."""
    return LUMBAR_JOINTS if n == len(LUMBAR_JOINTS) else JOINTS


def task_line(task: Task) -> str:
    """The task in one line: subject, load, duration."""
    sub = task.subject
    return (f"{sub.gender} {sub.mass_kg:g} kg {sub.stature_m:g} m, load "
            f"{task.load.mass_kg:g} kg, {task.duration_s:g} s")


@dataclasses.dataclass(frozen=True, eq=False)
class Kinetics:
    """Inverse-dynamics results at sampled states; leading shape (...) as the input.

    Attributes:
        moment: (..., n) net joint moments, N·m; positive acts to increase the paper angle.
        ground_force: (..., 2) ground reaction on the foot [x, z], N.
        ground_moment: (...,) ground reaction moment about the y axis through the world
            origin (the floor below the ankle), N·m.
        cop_x: (...,) centre of pressure on the floor, m (x of the zero-moment point).
        l5s1_moment: (...,) net moment of the pelvis on the thorax at L5/S1, N·m (extension
            positive).
        l5s1_force: (..., 2) reaction force of the pelvis on the thorax at L5/S1 along the
            thorax's axes [forward (shear), up the spine (compression)], N.
        com: (..., 2) centre of mass of body and load [x, z], m.
        points: (..., 7, 2) ankle, knee, hip, L5/S1, shoulder, elbow and grip [x, z], m.
    """

    moment: np.ndarray
    ground_force: np.ndarray
    ground_moment: np.ndarray
    cop_x: np.ndarray
    l5s1_moment: np.ndarray
    l5s1_force: np.ndarray
    com: np.ndarray
    points: np.ndarray

    @property
    def load(self) -> np.ndarray:
        """(..., 2) load centre (the grip) [x, z], m."""
        return self.points[..., -1, :]


@dataclasses.dataclass(frozen=True, eq=False)
class Evaluation:
    """One motion analysed at its k + 1 sample instants.

    Attributes:
        time_s: (k+1,) s.
        angle, velocity, acceleration: (k+1, n) paper angles, rad, rad/s, rad/s² (n joints:
            the task's `joints`).
        moment: (k+1, n) net joint moments, N·m (positive increases the paper angle).
        strength: (k+1, n) strength in the moment's direction, N·m (> 0).
        strength_positive, strength_negative: (k+1, n) strength of the muscles acting to
            increase / decrease the angle, N·m.
        strength_edge: (k+1, n) bool, strength held at the edge of its measured range.
        mur: (k+1, n) muscular utilisation ratio |M| / S.
        power: (k+1, n) joint power M θ̇, W.
        kinetics: Ground reaction, centre of pressure, centre of mass and points.
        terms: Effort and each penalty (the J contributions).
        violations: Largest violation of each constraint type (its SI unit).
        violation_times_s: When each constraint's largest violation occurs, s.
        J: Total cost.
    """

    time_s: np.ndarray
    angle: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    moment: np.ndarray
    strength: np.ndarray
    strength_positive: np.ndarray
    strength_negative: np.ndarray
    strength_edge: np.ndarray
    mur: np.ndarray
    power: np.ndarray
    kinetics: Kinetics
    terms: Mapping[str, float]
    violations: Mapping[str, float]
    violation_times_s: Mapping[str, float]
    J: float

    def __post_init__(self) -> None:
        _freeze(self, ("time_s", "angle", "velocity", "acceleration", "moment", "strength",
                       "strength_positive", "strength_negative", "mur", "power"),
                ("terms", "violations", "violation_times_s"))
        object.__setattr__(self, "strength_edge", readonly(self.strength_edge, bool))

    def peak_mur(self) -> tuple[float, int, float]:
        """The largest MUR, its joint's column and its time, s."""
        k, j = np.unravel_index(int(np.argmax(self.mur)), self.mur.shape)
        return float(self.mur[k, j]), int(j), float(self.time_s[k])

    def __repr__(self) -> str:
        mur, joint, at_s = self.peak_mur()
        penalties = sum(v for name, v in self.terms.items() if name != "effort")
        return (f"Evaluation: {len(self.time_s)} instants over {self.time_s[-1]:g} s, "
                f"{self.angle.shape[1]} joints\n"
                f"  J = {self.J:.5g} (effort {self.terms.get('effort', float('nan')):.5g}, "
                f"penalties {penalties:.3g}); peak MUR {mur:.3g} at {at_s:.2f} s "
                f"({_joint_names(self.angle.shape[1])[joint]})")


@dataclasses.dataclass(frozen=True)
class Level:
    """One level of a coarse-to-fine solve.

    Attributes:
        basis_size: Genes per joint at this level.
        J: Cost after the level, on its own samples (the last coarse-to-fine level's after
            the finish, `GAConfig.finish_iterations`, when there is one).
        evaluations: Cost evaluations (rows) the level used (the finish's included).
        wall_s: Wall time of the level, s.
        penalty_scale: The factor on the task's range, balance, penetration and floor penalty
            weights at this level (1; above 1 in a penalty-continuation round, where J is
            under the raised weights).
        strength_scale: The same for the strength penalty's weight.
        samples: Time intervals of its grid (`liftmj.optimise.solve.stages`: the GA's level
            `GA_SAMPLES`, or the task's grid for a GA without polish on the task's basis;
            coarser bases the task's, but no more than the default 60; never fewer than two
            per knot span of a bspline nor more than the task's; the task's basis the task's).
            None in a results.json written before levels recorded it.
    """

    basis_size: int
    J: float
    evaluations: int
    wall_s: float
    penalty_scale: float = 1.0
    strength_scale: float = 1.0
    samples: int | None = dataclasses.field(default=None, metadata=OMIT_IF_NONE)

    @property
    def continuation(self) -> bool:
        """Whether this is a penalty-continuation round (some weight raised)."""
        return (self.penalty_scale, self.strength_scale) != (1.0, 1.0)


@dataclasses.dataclass(frozen=True, eq=False)
class OptimiserRun:
    """How a predicted lift was found.

    Attributes:
        genes: (n_genes,) best genes (knot angles or control points), rad.
        J: Cost at the task's own integration samples (what the optimiser minimised).
        terms: J's parts: effort and each penalty.
        history: Per GA generation: best, mean, worst J and cumulative evaluations.
        levels: The coarse-to-fine levels (`liftmj.optimise.solve.stages`), the GA's first,
            then the penalty-continuation rounds; a single level for a GA without polish on
            the task's basis.
        evaluations: Cost evaluations (trajectories) in all.
        dynamics_samples: Inverse-dynamics states evaluated in all.
        wall_s: Wall time of the optimisation, s.
        seed: Seed of the random generator.
        config: GA settings of the first level.
        stop_reason: Why the GA stopped.
    """

    genes: np.ndarray
    J: float
    terms: Mapping[str, float]
    history: tuple[Generation, ...]
    levels: tuple[Level, ...]
    evaluations: int
    dynamics_samples: int
    wall_s: float
    seed: int
    config: GAConfig
    stop_reason: StopReason

    def __post_init__(self) -> None:
        _freeze(self, ("genes",), ("terms",))

    def __repr__(self) -> str:
        levels = [lv for lv in self.levels if not lv.continuation]
        rounds = len(self.levels) - len(levels)
        path = " -> ".join(f"{lv.basis_size}/{lv.samples or '?'} ({lv.J:.4g})" for lv in levels)
        more = f" + {rounds} continuation round(s)" if rounds else ""
        return (f"OptimiserRun: J = {self.J:.5g}, seed {self.seed}, {self.genes.size} genes\n"
                f"  GA {max(len(self.history) - 1, 0)} generations (stopped: "
                f"{self.stop_reason}), {self.evaluations} evaluations in {self.wall_s:.2f} s\n"
                f"  levels, basis/samples (J): {path}{more}")


@dataclasses.dataclass(frozen=True)
class Cycle:
    """One lift found in a recording.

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


@dataclasses.dataclass(frozen=True)
class GroundComparison:
    """A force-plate recording's ground reaction against the one the model implies, over the
    analysed (averaged, time-normalised) lift.

    Attributes:
        file: The force-plate file.
        vertical_rms_N: RMS difference of the vertical force, N.
        horizontal_rms_N: RMS difference of the forward force, N.
        cop_rms_m: RMS difference of the centre of pressure excursions (each about its mean
            over the lift: the plates' is in the laboratory frame, liftmj's forward of the
            ankle), m.
        vertical_rms_fraction: vertical_rms_N over body weight.
        measured_forward_N, measured_vertical_N, measured_cop_x_m: The plates' forward and
            vertical force and centre of pressure (laboratory frame) on the lift's samples.
    """

    file: str
    vertical_rms_N: float  # noqa: N815
    horizontal_rms_N: float  # noqa: N815
    cop_rms_m: float
    vertical_rms_fraction: float
    measured_forward_N: tuple[float, ...] = ()  # noqa: N815
    measured_vertical_N: tuple[float, ...] = ()  # noqa: N815
    measured_cop_x_m: tuple[float, ...] = ()


@dataclasses.dataclass(frozen=True)
class Measurement:
    """Where a measured lift came from and how it was processed.

    Attributes:
        file: The recording.
        rate_hz: Its sampling rate, Hz.
        samples: Its number of samples.
        mapping: How each paper angle was obtained from the file's columns.
        processing: The filter, cycle and averaging settings (names and values).
        filter: The filter, in words.
        cycles: Every lift found in the recording.
        kept: Indices into `cycles` of the lifts averaged.
        widened: Joint ranges widened to admit the measured angles: joint -> {"from": [lo,
            hi], "to": [lo, hi]} (deg).
        wall_s: Wall time of the analysis, s.
        notes: What reading the recording assumed, lumped or resampled, one line each.
        warnings: Why the analysis may not be trusted (the model does not fit the
            recording), one line each.
        assumed: Subject and load values that were not given and were taken from the
            sample, one line each.
        ground: The measured ground reaction against the implied one (with a force-plate
            file).
    """

    file: str
    rate_hz: float
    samples: int
    mapping: Mapping[str, str]
    processing: Mapping[str, Any]
    filter: str
    cycles: tuple[Cycle, ...]
    kept: tuple[int, ...]
    widened: Mapping[str, Mapping[str, tuple[float, float]]]
    wall_s: float
    notes: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    assumed: tuple[str, ...] = ()
    ground: GroundComparison | None = None

    def __post_init__(self) -> None:
        _freeze(self, (), ("mapping", "processing"))
        for name in ("notes", "warnings", "assumed"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        object.__setattr__(self, "widened", FrozenMap(
            {j: FrozenMap({k: tuple(v) for k, v in change.items()})
             for j, change in self.widened.items()}))


@dataclasses.dataclass(frozen=True, eq=False)
class Lift:
    """A task and its motion, analysed.

    Attributes:
        task: The task (for a measured lift: the measured duration, boundary conditions and
            ranges).
        source: Predicted (solved) or measured (a recording).
        report: The motion analysed on the report grid (predicted: REPORT_RATE_HZ rows per
            second; measured: its own samples).
        run: How the optimiser found it (predicted lifts only).
        measurement: Where it was recorded (measured lifts only).
    """

    task: Task
    source: Source
    report: Evaluation
    run: OptimiserRun | None = None
    measurement: Measurement | None = None

    def __post_init__(self) -> None:
        if (self.run is None) != (self.source is Source.MEASURED):
            raise ValueError("a lift has an optimiser run if and only if it is predicted")

    @property
    def J(self) -> float:  # noqa: N802 (the paper's symbol)
        """The cost: at the task's integration samples (predicted) or at the measured ones."""
        return self.run.J if self.run is not None else self.report.J

    @property
    def terms(self) -> Mapping[str, float]:
        """J's parts: effort and each penalty."""
        return self.run.terms if self.run is not None else self.report.terms

    @property
    def violations(self) -> Mapping[str, float]:
        """Largest violation of each constraint, on the report grid (nothing slips between
        the optimiser's samples)."""
        return self.report.violations

    def __repr__(self) -> str:
        mur, joint, at_s = self.report.peak_mur()
        how = (f"{len(self.run.history) - 1} GA generations, {self.run.evaluations} "
               f"evaluations" if self.run is not None else "measured")
        return (f"Lift ({self.source}): {task_line(self.task)}\n"
                f"  J = {self.J:.5g}; peak MUR {mur:.3g} ({self.task.joints[joint]}, "
                f"{at_s:.2f} s); {how}")


@dataclasses.dataclass(frozen=True)
class RenderInfo(Section):
    """What the renderer did.

    Attributes:
        rendered: Whether a video was written.
        reason: Why not (when not rendered).
        backend: GL backend used.
        frames: Frames written.
        render_fps: Frames rendered per second of wall time.
        duration_s: Duration of the video's motion, s.
    """

    rendered: bool
    reason: str | None = dataclasses.field(default=None, metadata=OMIT_IF_NONE)
    backend: str | None = dataclasses.field(default=None, metadata=OMIT_IF_NONE)
    frames: int | None = dataclasses.field(default=None, metadata=OMIT_IF_NONE)
    render_fps: float | None = dataclasses.field(default=None, metadata=OMIT_IF_NONE)
    duration_s: float | None = dataclasses.field(default=None, metadata=OMIT_IF_NONE)
