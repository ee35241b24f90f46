"""The result folder: one writer, one reader, and a documented contract for other tools.

`write(assessed, out_dir)` writes

- `results.json` (`ResultsFile`, typed sections): liftmj version, `source` (`predicted` or
  `measured`), the task, J with its terms and violations, the optimiser's settings and
  counts (for a measured motion: settings and seed null, no generations), per-joint peaks,
  safety and work, energy, low back, NIOSH, balance, verdicts, and, where they apply, the
  verification, the recording (`measured`) and the video (`render`);
- `timeseries.csv`: the lift on the report grid, columns `timeseries_columns(joints)` then
  the assessment's (`liftmj.analysis.assess.COLUMNS`) (world frame: x forward, z up, origin on
  the floor below the ankle; positive moments act to increase the paper's angle);
- `trajectory.npz`: `time`, `qpos`, `qvel`, `qacc`, `qfrc_inverse` in the MuJoCo
  coordinates of `model.xml`, `joint_names`, `genes`, `coefficients` (the polynomial
  coefficients a_ij of θ_i(t) = Σ_j a_ij t^j, paper angles in rad, t in s; a measured
  motion has no genes and (5, 0) coefficients: its states are the measured ones; a
  `bspline` motion has (5, 0) coefficients and instead `spline_knots` (s) and
  `spline_control` (5, n) control points of paper angles, rad: the cubic
  `scipy.interpolate.BSpline(spline_knots, spline_control.T, 3)` is the motion), and the
  forward replays (`replay_<name>_time`, `_qpos`, `_ctrl`);
- `model.xml`: the scaled model; `mj_inverse` on the npz states reproduces `qfrc_inverse`;
- `model.osim`: the same model for OpenSim (`liftmj.io.osim_xml`), whose coordinates are
  those of `motion.mot`;
- `motion.mot` and `moments.sto`: the angles and moments as OpenSim motion files
  (`liftmj.io.interchange`).

`read(out_dir)` parses results.json strictly (a missing, unknown or mistyped key is an
error naming it) into a `ResultFolder`, which loads the arrays and re-evaluates the lift on
request. Every command that looks at a saved result (`verify`, `render`, `compare`, the
batch runner and the summaries) goes through it.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import json
import os
import re
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from liftmj._check import RESULT_LIMIT, FileFormatError, file_error, read_text
from liftmj._frozen import FrozenMap
from liftmj._schema import OMIT_IF_NONE, Section, json_ready
from liftmj._version import __version__
from liftmj.analysis import measured as lmeasured
from liftmj.analysis.assess import AssessedLift, Energy, Feasibility, JointSummary, Verdict
from liftmj.analysis.ergonomics import BalanceSection, LowBackSection
from liftmj.analysis.niosh import NioshResult
from liftmj.analysis.timeseries import columns as timeseries_columns
from liftmj.analysis.verify import Replay, Verification
from liftmj.body import Body
from liftmj.body.mjcf import paper_to_qpos, qpos_to_paper
from liftmj.io import interchange
from liftmj.io.osim_xml import model_osim
from liftmj.motion.trajectory import Planner, Samples
from liftmj.optimise.cost import Problem
from liftmj.optimise.ga import GAConfig, Generation, StopReason
from liftmj.optimise.solve import predicted
from liftmj.records import (
    Cycle,
    GroundComparison,
    Level,
    Lift,
    Measurement,
    OptimiserRun,
    RenderInfo,
    Source,
)
from liftmj.task import BasisKind, Task

#: The standard timeseries.csv columns of the paper's 5-link model.
TIMESERIES_COLUMNS: tuple[str, ...] = timeseries_columns()

#: The stop reason results.json gives a measured motion (it had no optimiser).
MEASURED_STOP_REASON = "measured"

#: The files every result folder holds.
FILES: tuple[str, ...] = ("results.json", "timeseries.csv", "trajectory.npz", "model.xml",
                          "model.osim",
                          "motion.mot", "moments.sto")


# -- results.json ------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Optimizer(Section):
    """The `optimizer` section: how the lift was found (empty for a measured motion).

    Attributes:
        settings: GA settings (None for a measured motion).
        seed: Seed (None for a measured motion).
        generations: GA generations after the initial population.
        stop_reason: Why the GA stopped, or `measured`.
        evaluations: Cost evaluations in all.
        dynamics_samples: Inverse-dynamics states evaluated in all.
        wall_s: Wall time of the optimisation (or of the measured analysis), s.
        history: Per GA generation: best, mean and worst J and evaluations.
        levels: The coarse-to-fine levels.
    """

    settings: GAConfig | None
    seed: int | None
    generations: int
    stop_reason: str
    evaluations: int
    dynamics_samples: int
    wall_s: float
    history: tuple[Generation, ...]
    levels: tuple[Level, ...]


@dataclasses.dataclass(frozen=True)
class SampleCounts(Section):
    """Intervals of the cost's grid and of the report grid."""

    cost: int
    report: int


@dataclasses.dataclass(frozen=True)
class CycleRow(Section):
    """One lift found in a recording, as results.json lists it."""

    start_s: float
    end_s: float
    rise_deg: float
    duration_s: float
    kept: bool


@dataclasses.dataclass(frozen=True)
class MeasuredSection(Section):
    """The `measured` section: the recording and its processing (`records.Measurement`)."""

    file: str
    rate_hz: float
    samples: int
    mapping: Mapping[str, str]
    processing: Mapping[str, Any]
    filter: str
    cycles: tuple[CycleRow, ...]
    widened_ranges_deg: Mapping[str, Mapping[str, tuple[float, float]]]
    notes: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    assumed: tuple[str, ...] = ()
    ground: GroundComparison | None = None

    @classmethod
    def of(cls, m: Measurement) -> MeasuredSection:
        """The section of a measurement."""
        return cls(file=m.file, rate_hz=m.rate_hz, samples=m.samples, mapping=m.mapping,
                   processing=m.processing, filter=m.filter,
                   cycles=tuple(CycleRow(c.start_s, c.end_s, c.rise_deg, c.duration_s,
                                         i in m.kept) for i, c in enumerate(m.cycles)),
                   widened_ranges_deg=m.widened, notes=m.notes, warnings=m.warnings,
                   assumed=m.assumed, ground=m.ground)

    def measurement(self, wall_s: float) -> Measurement:
        """The measurement this section describes."""
        return Measurement(
            file=self.file, rate_hz=self.rate_hz, samples=self.samples, mapping=self.mapping,
            processing=self.processing, filter=self.filter,
            cycles=tuple(Cycle(c.start_s, c.end_s, c.rise_deg) for c in self.cycles),
            kept=tuple(i for i, c in enumerate(self.cycles) if c.kept),
            widened=self.widened_ranges_deg, wall_s=wall_s, notes=self.notes,
            warnings=self.warnings, assumed=self.assumed, ground=self.ground)


@dataclasses.dataclass(frozen=True)
class WarningsSection(Section):
    """The `warnings` section: what MuJoCo (and numpy) warned about while the lift was
    solved and analysed (present only if something did).

    Attributes:
        count: Warnings in all.
        messages: Distinct messages (MuJoCo's simulation time stripped) and how often each
            came, at most `MAX_WARNING_MESSAGES` of them.
    """

    count: int
    messages: Mapping[str, int]

    @classmethod
    def of(cls, messages: list[str] | tuple[str, ...]) -> WarningsSection | None:
        """The section of a list of warnings (None if empty)."""
        if not messages:
            return None
        counts: dict[str, int] = {}
        for m in messages:
            key = re.sub(r"\s*Time = [-+0-9.eE]+\.?\s*$", "", m)
            if key in counts or len(counts) < MAX_WARNING_MESSAGES:
                counts[key] = counts.get(key, 0) + 1
        return cls(count=len(messages), messages=counts)


#: Distinct warning messages results.json keeps.
MAX_WARNING_MESSAGES = 20


@dataclasses.dataclass(frozen=True)
class ResultsFile(Section):
    """results.json, typed: every section a stage wrote, in the order it is written."""

    liftmj_version: str
    source: Source
    task: Task
    J: float
    terms: Mapping[str, float]
    violations: Mapping[str, float]
    optimizer: Optimizer
    samples: SampleCounts
    joints: Mapping[str, JointSummary]
    energy: Energy
    lowback: LowBackSection
    niosh: NioshResult
    balance: BalanceSection
    feasibility: Feasibility
    verdict: Verdict
    verification: Verification | None = dataclasses.field(default=None, metadata=OMIT_IF_NONE)
    measured: MeasuredSection | None = dataclasses.field(default=None, metadata=OMIT_IF_NONE)
    render: RenderInfo | None = dataclasses.field(default=None, metadata=OMIT_IF_NONE)
    outputs_wall_s: float | None = dataclasses.field(default=None, metadata=OMIT_IF_NONE)
    warnings: WarningsSection | None = dataclasses.field(default=None, metadata=OMIT_IF_NONE)


def results_file(assessed: AssessedLift, *, warnings: list[str] | tuple[str, ...] = ()
                 ) -> ResultsFile:
    """The content of results.json of an assessed lift (and the warnings of its run)."""
    lift, a = assessed.lift, assessed.assessment
    return ResultsFile(
        liftmj_version=__version__, source=lift.source, task=lift.task, J=lift.J,
        terms=lift.terms, violations=lift.violations, optimizer=_optimizer(lift),
        samples=SampleCounts(cost=lift.task.samples, report=len(lift.report.time_s) - 1),
        joints=a.joints, energy=a.energy, lowback=a.lowback.section(), niosh=a.niosh,
        balance=a.balance.section(), feasibility=a.feasibility, verdict=a.verdict,
        verification=assessed.verification,
        measured=None if lift.measurement is None else MeasuredSection.of(lift.measurement),
        render=assessed.render, outputs_wall_s=assessed.outputs_wall_s,
        warnings=WarningsSection.of(warnings),
    )


def _optimizer(lift: Lift) -> Optimizer:
    run = lift.run
    if run is None:
        return Optimizer(settings=None, seed=None, generations=0,
                         stop_reason=MEASURED_STOP_REASON, evaluations=0,
                         dynamics_samples=len(lift.report.time_s),
                         wall_s=0.0 if lift.measurement is None else lift.measurement.wall_s,
                         history=(), levels=())
    return Optimizer(settings=run.config, seed=run.seed,
                     generations=max(len(run.history) - 1, 0), stop_reason=run.stop_reason,
                     evaluations=run.evaluations, dynamics_samples=run.dynamics_samples,
                     wall_s=run.wall_s, history=run.history, levels=run.levels)


# -- writing ----------------------------------------------------------------------------------


def write_csv(path: Path, columns: tuple[str, ...], table: np.ndarray) -> None:
    """Write a numeric table with a header row (full float precision)."""
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(columns)
        w.writerows([repr(float(x)) for x in row] for row in table)


def _curves(lift: Lift) -> dict[str, np.ndarray]:
    """The planned motion in closed form: the power series of a `poly` basis (paper angles,
    rad, t in s), or a `bspline`'s knots (s) and control points (rad); empty if measured."""
    empty = np.zeros((len(lift.task.joints), 0))
    if lift.run is None:
        return {"coefficients": empty}
    planner = Planner(lift.task)
    if planner.basis.kind is BasisKind.POLY:
        return {"coefficients": planner.coefficients(lift.run.genes)}
    knots, control = planner.spline(lift.run.genes)
    return {"coefficients": empty, "spline_knots": knots, "spline_control": control}


def _replay_arrays(replays: Mapping[str, Replay]) -> dict[str, np.ndarray]:
    out = {}
    for name, r in replays.items():
        out[f"replay_{name}_time"] = r.time_s
        out[f"replay_{name}_qpos"] = r.qpos
        out[f"replay_{name}_ctrl"] = r.ctrl
    return out


def write(assessed: AssessedLift, out_dir: str | os.PathLike[str], *, body: Body) -> None:
    """Write results.json, timeseries.csv, trajectory.npz, model.xml, model.osim, motion.mot
    and moments.sto of an assessed lift to out_dir (created if missing).

    Args:
        assessed: The lift and what was said about it.
        out_dir: The folder.
        body: The lift's body (its model.xml).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    lift = assessed.lift
    (out / "model.xml").write_text(body.xml(), encoding="utf-8")
    (out / "model.osim").write_text(model_osim(lift.task), encoding="utf-8")
    ev = lift.report
    genes = np.zeros(0) if lift.run is None else lift.run.genes
    joints = lift.task.joints
    npz: dict[str, np.ndarray] = {
        "time": ev.time_s, "qpos": paper_to_qpos(ev.angle, joints), "qvel": ev.velocity,
        "qacc": ev.acceleration, "qfrc_inverse": ev.moment, "joint_names": np.array(joints),
        "genes": genes, **_curves(lift), **_replay_arrays(assessed.replays),
    }
    np.savez(out / "trajectory.npz", **npz)  # type: ignore[arg-type]
    write_csv(out / "timeseries.csv", *assessed.table())
    interchange.write(ev, out, joints=joints)
    content = json_ready(results_file(assessed, warnings=assessed.warnings).to_dict())
    (out / "results.json").write_text(json.dumps(content, indent=2) + "\n", encoding="utf-8")


# -- reading ----------------------------------------------------------------------------------


def _damaged(folder: Path, name: str, problem: str) -> FileFormatError:
    return file_error("result folder", os.fspath(folder), f"{name} {problem}",
                      "write it again with `liftmj lift --out DIR`")


@dataclasses.dataclass(frozen=True, eq=False)
class ResultFolder:
    """A result folder, read: its results.json typed, its arrays and lift on request.

    Attributes:
        path: The folder.
        file: results.json.
    """

    path: Path
    file: ResultsFile

    @property
    def task(self) -> Task:
        """The task of the lift."""
        return self.file.task

    @functools.cached_property
    def npz(self) -> Mapping[str, np.ndarray]:
        """trajectory.npz, loaded (every array, read-only)."""
        path = self.path / "trajectory.npz"
        try:
            with zipfile.ZipFile(path) as z:  # sizes first: a small file may inflate hugely
                inflated = sum(info.file_size for info in z.infolist())
            if max(inflated, path.stat().st_size) > RESULT_LIMIT:
                raise _damaged(self.path, "trajectory.npz", f"holds more than "
                               f"{RESULT_LIMIT >> 20} MiB (the limit of a result file)")
            with np.load(path) as data:
                return FrozenMap({k: data[k] for k in data.files})
        except FileNotFoundError:
            raise _damaged(self.path, "trajectory.npz", "is missing") from None
        except (OSError, ValueError, zipfile.BadZipFile, EOFError, KeyError) as e:
            raise _damaged(self.path, "trajectory.npz", f"is damaged ({_first_line(e)})"
                           ) from None

    def array(self, name: str) -> np.ndarray:
        """One array of trajectory.npz (an error naming it when missing)."""
        if name not in self.npz:
            raise _damaged(self.path, "trajectory.npz", f"has no array {name!r}")
        return self.npz[name]

    def model(self) -> mujoco.MjModel:
        """model.xml, compiled."""
        path = self.path / "model.xml"
        if not path.is_file():
            raise _damaged(self.path, "model.xml", "is missing")
        if path.stat().st_size > RESULT_LIMIT:
            raise _damaged(self.path, "model.xml", f"is larger than {RESULT_LIMIT >> 20} MiB")
        try:
            return mujoco.MjModel.from_xml_path(str(path))
        except ValueError as e:
            raise _damaged(self.path, "model.xml", f"does not load ({_first_line(e)})") from None

    def lift(self) -> Lift:
        """The lift, re-evaluated from the saved genes (or, measured, the saved states)."""
        task, opt = self.task, self.file.optimizer
        if self.file.source is Source.MEASURED:
            kin = Samples(self.array("time"), qpos_to_paper(self.array("qpos"), task.joints),
                          self.array("qvel"), self.array("qacc"))
            lift = lmeasured.evaluate(task, kin)
            if self.file.measured is None:
                return lift
            return dataclasses.replace(lift, measurement=self.file.measured.measurement(opt.wall_s))
        if opt.settings is None or opt.seed is None:
            raise _damaged(self.path, "results.json", "holds a predicted lift without "
                           "optimizer settings and seed")
        genes = self.array("genes")
        cost = Problem(task).evaluate(genes)
        run = OptimiserRun(
            genes=genes, J=cost.J, terms=cost.terms, history=opt.history, levels=opt.levels,
            evaluations=opt.evaluations, dynamics_samples=opt.dynamics_samples,
            wall_s=opt.wall_s, seed=opt.seed, config=opt.settings,
            stop_reason=StopReason(opt.stop_reason))
        return predicted(task, run)


def _first_line(e: BaseException) -> str:
    return " ".join(str(e).split()) or type(e).__name__


def read(out_dir: str | os.PathLike[str]) -> ResultFolder:
    """Open a result folder written by `write` (results.json is parsed and checked now).

    Raises:
        FileFormatError: the folder or results.json is missing, or results.json is damaged
            or lacks a section; the message names the file and the key.
    """
    out = Path(out_dir)
    if not out.is_dir():
        raise file_error("result folder", os.fspath(out), "is not a folder",
                         "give a folder written by `liftmj lift --out DIR`")
    if not (out / "results.json").is_file():
        raise _damaged(out, "results.json", "is missing")
    text = read_text("results file", out / "results.json", RESULT_LIMIT,
                     "write it again with `liftmj lift --out DIR`")
    try:
        data = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as e:
        raise _damaged(out, "results.json", f"is damaged ({_first_line(e)})") from None
    try:
        file = ResultsFile.from_dict(data, "results.json")
    except FileFormatError as e:
        raise file_error("result folder", os.fspath(out), str(e),
                         "write it again with `liftmj lift --out DIR`") from None
    return ResultFolder(path=out, file=file)
