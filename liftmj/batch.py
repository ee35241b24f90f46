"""Batch studies: many lifting cases from one plan, on a process pool or a Dask cluster.

A plan is a TOML file with three tables (`liftmj batch PLAN.toml`):

    [defaults]                  # a case in exactly the case-file format (`liftmj.task`)
    subject = { mass_kg = 73.0, stature_m = 1.741 }

    [grid]                      # every combination is a case
    "load.mass_kg" = [6.8, 13.6]
    "lift.duration_s" = [2.0, 4.0]
    "lift.start_deg" = [[50, 5, 15, 40, 145], [80, 180, 40, 50, 170]]
    [grid.labels]               # optional: names for the values of a grid key
    "lift.start_deg" = ["squat", "stoop"]

    [[cases]]                   # explicit cases, each overriding the defaults
    name = "heavy-slow"
    load = { mass_kg = 20.5 }
    lift = { duration_s = 6.0 }

Rules:

- Grid keys are case-file keys, dotted where the case file nests (`"subject.mass_kg"`; TOML
  dotted keys without quotes work too). A key may also name a whole table (`"subject"`)
  with tables as values, which are merged into the defaults. Every grid value is a
  non-empty list; a one-element list fixes a value for that grid. `[[grid]]` (an array of
  grid tables) gives several factorials over the same defaults, e.g. one per gender.
- A grid case is named from its values, in key order: `mass_kg=6.8_duration_s=2_start_deg=
  stoop` (the last part of each dotted key, the full key where two keys share it; the label
  where `labels` gives one). Explicit cases are named by their `name`.
- Every case is validated before anything runs or is written. *Structural* errors abort the
  whole plan with a ValueError (nothing is written): unknown keys anywhere (with a
  did-you-mean), a grid value that is not a non-empty list, labels that do not match their
  grid key, a case without a name, duplicate case names, a plan with no cases. A case whose
  *values* are invalid (a negative mass, a posture outside the joint ranges, ...) becomes an
  `error` row of the summary and the other cases run.
- `strength.coefficients` paths are relative to the plan file's folder.

Each case is written by `liftmj.pipeline.run` to `OUT/<folder>/` (atomically: a temporary
`.<folder>.partial-*` folder renamed when complete); the folder is the case name made safe
(letters, digits and `._,=+-` only; no leading dot, no `..`, no separators; unique). The
summary, `summary.csv` and `summary.json`, has one row per case (see `ROW_COLUMNS`). A
case is *complete* when its folder holds a `results.json` for the same task; `resume=True`
skips complete cases and takes their rows from the saved `results.json`. Failed cases leave
no folder, so a resumed batch retries them.

Every case runs with the same `seed` (so cases differ only in their inputs, and a case gives
the same result on any executor). `Executor` is the interface to what runs the cases:
`LocalExecutor` (a local process pool) or `DaskExecutor` (a Dask distributed cluster).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import csv
import dataclasses
import difflib
import hashlib
import io
import itertools
import json
import math
import multiprocessing
import os
import re
import shutil
import signal
import tempfile
import time
import tomllib
from collections.abc import Callable, Iterable, Iterator, Mapping
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any, Protocol

import liftmj
from liftmj import task as ltask
from liftmj.ga import GAConfig
from liftmj.pipeline import Outputs
from liftmj.task import JOINTS, Task

__all__ = [
    "ROW_COLUMNS",
    "BatchSummary",
    "Case",
    "DaskExecutor",
    "Executor",
    "Job",
    "LocalExecutor",
    "Plan",
    "run_case",
    "run_plan",
]

Row = dict[str, Any]
Progress = Callable[[int, int, str], None]

_PLAN_KEYS = ("defaults", "grid", "cases")
_RESERVED_FOLDERS = {"summary.csv", "summary.json", "con", "prn", "aux", "nul",
                     *(f"com{i}" for i in range(1, 10)), *(f"lpt{i}" for i in range(1, 10))}
_MAX_FOLDER = 96
_DEFAULT_OUTPUTS = Outputs()
#: Environment variables that size the BLAS / OpenMP thread pools of a worker process.
_THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
               "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")


def _fail(field: str, value: Any, accepted: str) -> ValueError:
    return ltask._fail(field, value, accepted)


# ---------------------------------------------------------------------------------------------
# Plan
# ---------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Case:
    """One case of a plan.

    Attributes:
        name: The case name (from the grid values or the explicit `name`).
        folder: Its safe, unique folder name under the output folder.
        data: The case in the case-file form, as given (defaults merged with its overrides).
        task: The validated task, or None if its values are invalid.
        error: Why the values are invalid (one line), or None.
        labels: Grid key -> label of this case's value, for labelled grid keys.
    """

    name: str
    folder: str
    data: dict[str, Any]
    task: Task | None
    error: str | None = None
    labels: dict[str, str] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class Plan:
    """The validated cases of a batch study (see the module docstring for the format)."""

    cases: tuple[Case, ...]
    source: str | None = None

    @property
    def invalid(self) -> tuple[Case, ...]:
        """Cases whose values are invalid (they become error rows)."""
        return tuple(c for c in self.cases if c.task is None)

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> Plan:
        """Read and validate a plan file.

        Raises:
            ValueError: the file is missing or not TOML, or the plan is structurally invalid.
        """
        try:
            with open(path, "rb") as f:
                data = tomllib.load(f)
        except FileNotFoundError:
            raise _fail("plan file", os.fspath(path), "an existing TOML file") from None
        except IsADirectoryError:
            raise _fail("plan file", os.fspath(path), "a TOML file, not a folder") from None
        except tomllib.TOMLDecodeError as e:
            raise ValueError(f"plan file {os.fspath(path)!r} is not valid TOML: {e}") from None
        return cls.from_dict(data, base_dir=Path(path).resolve().parent,
                             source=os.fspath(path))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, base_dir: str | os.PathLike[str] = ".",
                  source: str | None = None) -> Plan:
        """Validate a plan given as a dict (the parsed TOML).

        Raises:
            ValueError: the plan is structurally invalid (one line naming the field).
        """
        if not isinstance(data, Mapping):
            raise _fail("plan", data, "a table with [defaults], [grid] and [[cases]]")
        _check_plan_keys(data)
        base = Path(base_dir)
        defaults = data.get("defaults", {})
        _check_case_keys("defaults", defaults)
        grids = _grids(data.get("grid"))
        explicit = data.get("cases", [])
        if not isinstance(explicit, list) or not all(isinstance(c, dict) for c in explicit):
            raise _fail("cases", explicit, "an array of tables ([[cases]]), each with a name")
        if not grids and not explicit:
            raise ValueError("plan has no cases: expected a [grid] table or [[cases]] entries")

        named: list[tuple[str, dict[str, Any], dict[str, str]]] = []
        short = _short_keys([key for grid in grids for key in grid.keys])
        for grid in grids:
            for combo in itertools.product(*(range(len(v)) for v in grid.values)):
                override: dict[str, Any] = {}
                parts, labels = [], {}
                for key, values, names, i in zip(grid.keys, grid.values, grid.labels, combo,
                                                 strict=True):
                    _deep_merge(override, _nest(key, values[i]))
                    text = names[i] if names is not None else _format_value(values[i])
                    if names is not None:
                        labels[key] = names[i]
                    parts.append(f"{short[key]}={text}")
                named.append(("_".join(parts), override, labels))
        for i, case in enumerate(explicit):
            case = dict(case)
            name = case.pop("name", None)
            field = f"cases[{i}].name"
            if not isinstance(name, str) or not name.strip():
                raise _fail(field, name, "a non-empty string naming the case")
            _check_case_keys(f"cases[{i}] ({name!r})", case)
            named.append((name.strip(), case, {}))

        seen: dict[str, int] = {}
        for i, (name, _, _) in enumerate(named):
            if name in seen:
                raise _fail("case name", name, "unique case names (two cases share this name)")
            seen[name] = i
        folders = _folders([name for name, _, _ in named])
        cases = []
        for (name, override, labels), folder in zip(named, folders, strict=True):
            merged = _deep_merge(_deep_copy(defaults), override)
            _resolve_paths(merged, base)
            try:
                task, error = Task.from_dict(_deep_copy(merged)), None
            except (ValueError, TypeError) as e:
                task, error = None, _one_line(e)
            cases.append(Case(name=name, folder=folder, data=merged, task=task, error=error,
                              labels=labels))
        return cls(cases=tuple(cases), source=source)


@dataclasses.dataclass(frozen=True)
class _Grid:
    keys: tuple[str, ...]
    values: tuple[list[Any], ...]
    labels: tuple[list[str] | None, ...]


def _check_plan_keys(data: Mapping[str, Any]) -> None:
    for key in data:
        if key not in _PLAN_KEYS:
            close = difflib.get_close_matches(key, _PLAN_KEYS, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ValueError(f"unknown plan key {key!r}{hint}; accepted: " + ", ".join(_PLAN_KEYS))


def _check_case_keys(where: str, data: Any) -> None:
    """Unknown case-file keys are structural errors (reuses the case-file schema)."""
    if not isinstance(data, dict):
        raise _fail(where, data, "a table in the case-file format")
    try:
        ltask._check_keys("", data, ltask._SCHEMA)
    except ValueError as e:
        raise ValueError(f"{where}: {e}") from None


def _grids(raw: Any) -> list[_Grid]:
    if raw is None:
        return []
    if isinstance(raw, dict):
        return [_grid("grid", raw)]
    if isinstance(raw, list) and raw and all(isinstance(g, dict) for g in raw):
        return [_grid(f"grid[{i}]", g) for i, g in enumerate(raw)]
    raise _fail("grid", raw, "a table ([grid]) or an array of tables ([[grid]]) of key = [values]")


def _grid(where: str, raw: dict[str, Any]) -> _Grid:
    raw = dict(raw)
    labels_raw = raw.pop("labels", {})
    entries: dict[str, Any] = {}
    _flatten_grid(where, "", raw, ltask._SCHEMA, entries)
    if not entries:
        raise _fail(where, raw, "at least one case-file key = [values]")
    keys = list(entries)
    for a, b in itertools.combinations(keys, 2):
        if a.startswith(b + ".") or b.startswith(a + "."):
            raise _fail(f"{where}.{a!r}", entries[a], f"a key that does not overlap {b!r}")
    values = []
    for key in keys:
        v = entries[key]
        if not isinstance(v, list) or not v:
            raise _fail(f"{where}.{key!r}", v, "a non-empty list of values (one case per value)")
        if ltask._SCHEMA.get(key) is not None:  # a whole table: its values are tables
            for i, item in enumerate(v):
                _check_case_keys(f"{where}.{key!r}[{i}]", {key: item})
        values.append(v)
    if not isinstance(labels_raw, dict):
        raise _fail(f"{where}.labels", labels_raw, "a table of grid key = [labels]")
    flat_labels: dict[str, Any] = {}
    _flatten_labels("", labels_raw, flat_labels)
    labels: list[list[str] | None] = []
    for key in flat_labels:
        if key not in entries:
            close = difflib.get_close_matches(key, keys, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ValueError(f"unknown key {where}.labels.{key!r}{hint}; accepted: grid keys "
                             + ", ".join(keys))
    for key, v in zip(keys, values, strict=True):
        names = flat_labels.get(key)
        if names is None:
            labels.append(None)
            continue
        field = f"{where}.labels.{key!r}"
        if (not isinstance(names, list) or len(names) != len(v)
                or not all(isinstance(n, str) and n.strip() for n in names)):
            raise _fail(field, names, f"a list of {len(v)} non-empty strings, one per value")
        if len(set(names)) != len(names):
            raise _fail(field, names, "distinct labels")
        labels.append([n.strip() for n in names])
    return _Grid(tuple(keys), tuple(values), tuple(labels))


def _flatten_grid(where: str, prefix: str, data: dict[str, Any], schema: dict[str, Any],
                  out: dict[str, Any]) -> None:
    """Grid entries by dotted key, checked against the case-file schema."""
    for key, value in data.items():
        parts = key.split(".")
        node: Any = schema
        path = prefix
        for j, part in enumerate(parts):
            if not isinstance(node, dict):
                raise ValueError(
                    f"unknown key {where}.{path + '.'.join(parts[j:])!r}: "
                    f"{path.rstrip('.')!r} is a value, not a table"
                )
            if part not in node:
                close = difflib.get_close_matches(part, list(node), n=1)
                hint = f" (did you mean {where}.{path + close[0]!r}?)" if close else ""
                raise ValueError(f"unknown key {where}.{path + part!r}{hint}; accepted: "
                                 + ", ".join(path + k for k in node))
            node = node[part]
            path = f"{path}{part}."
        full = path.rstrip(".")
        if isinstance(value, dict) and isinstance(node, dict):
            _flatten_grid(where, path, value, node, out)  # TOML dotted keys (unquoted)
        else:
            if full in out:
                raise _fail(f"{where}.{full!r}", value, "one entry per grid key")
            out[full] = value


def _flatten_labels(prefix: str, data: dict[str, Any], out: dict[str, Any]) -> None:
    for key, value in data.items():
        if isinstance(value, dict):
            _flatten_labels(f"{prefix}{key}.", value, out)
        else:
            out[prefix + key] = value


def _nest(dotted: str, value: Any) -> dict[str, Any]:
    out: Any = value
    for part in reversed(dotted.split(".")):
        out = {part: out}
    return out


def _deep_copy(data: Any) -> Any:
    if isinstance(data, dict):
        return {k: _deep_copy(v) for k, v in data.items()}
    if isinstance(data, list):
        return [_deep_copy(v) for v in data]
    return data


def _deep_merge(base: dict[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    """Merge override into base (in place): tables merge key by key, values replace."""
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            _deep_merge(base[key], value)
        else:
            base[key] = _deep_copy(value)
    return base


def _resolve_paths(data: dict[str, Any], base: Path) -> None:
    strength = data.get("strength")
    if isinstance(strength, dict) and isinstance(strength.get("coefficients"), str):
        path = Path(strength["coefficients"]).expanduser()
        if not path.is_absolute():
            strength["coefficients"] = os.fspath(base / path)


def _short_keys(keys: list[str]) -> dict[str, str]:
    """The last part of each dotted key, or the whole key where two keys share that part."""
    unique = list(dict.fromkeys(keys))
    last = [k.rsplit(".", 1)[-1] for k in unique]
    return {k: (s if last.count(s) == 1 else k) for k, s in zip(unique, last, strict=True)}


def _format_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return str(int(value)) if value.is_integer() and abs(value) < 1e15 else repr(value)
    if isinstance(value, list):
        return ",".join(_format_value(v) for v in value)
    if isinstance(value, dict):
        return ",".join(f"{k}={_format_value(v)}" for k, v in value.items())
    return str(value)


def safe_folder(name: str) -> str:
    """A case name as a safe folder name: no separators, no `..`, no leading dot."""
    s = re.sub(r"[^A-Za-z0-9._,=+-]+", "_", name)
    s = re.sub(r"\.{2,}", ".", s).strip("._-") or "case"
    if s.lower() in _RESERVED_FOLDERS or s.lower().split(".")[0] in _RESERVED_FOLDERS:
        s = "case-" + s
    if len(s) > _MAX_FOLDER:
        digest = hashlib.sha1(name.encode("utf-8")).hexdigest()[:10]
        s = s[: _MAX_FOLDER - 11].rstrip("._-") + "-" + digest
    return s


def _folders(names: list[str]) -> list[str]:
    """Safe folder names, unique also on case-insensitive file systems."""
    used: set[str] = set()
    out = []
    for name in names:
        base = safe_folder(name)
        folder, n = base, 1
        while folder.lower() in used:
            n += 1
            folder = f"{base}-{n}"
        used.add(folder.lower())
        out.append(folder)
    return out


def _one_line(e: BaseException) -> str:
    text = " ".join(str(e).split()) or repr(e)
    return text if isinstance(e, ValueError) else f"{type(e).__name__}: {text}"


# ---------------------------------------------------------------------------------------------
# Rows
# ---------------------------------------------------------------------------------------------


def _input_columns() -> tuple[str, ...]:
    cols = []
    for key in _flatten_inputs(Task.sample().to_dict()):
        cols.append(key)
        if key == "strength.kind":
            cols.append("strength.coefficients")
    return tuple(cols)


def _flatten_inputs(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """The case-file form as flat columns: lists of 5 angles by joint, ranges as low/high."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_flatten_inputs(value, name + "."))
        elif prefix == "ranges_deg." and isinstance(value, list | tuple):
            pair = list(value) if len(value) == 2 else [None, None]
            out[f"{name}.low"], out[f"{name}.high"] = pair
        elif isinstance(value, list | tuple):
            items = list(value) if len(value) == len(JOINTS) else [None] * len(JOINTS)
            for joint, v in zip(JOINTS, items, strict=True):
                out[f"{name}.{joint}"] = v
        else:
            out[name] = value
    return out


_OUTPUT_COLUMNS: tuple[str, ...] = (
    "J", "stop_reason", "evaluations",
    *(f"{j}_{c}" for j in JOINTS for c in ("peak_moment_Nm", "peak_mur", "safe")),
    "all_joints_safe", "lowback_peak_compression_N", "lowback_verdict", "lifting_index",
    "balance_verdict", "verification_passed", "verification_max_error_deg",
    "verification_continuous_max_error_deg",
)
_INPUT_COLUMNS = _input_columns()

#: Columns of summary.csv / summary.json, in order; `label.<grid key>` columns (one per
#: labelled grid key of the plan) come before the inputs.
ROW_COLUMNS: tuple[str, ...] = (
    "case", "status", "error", *_OUTPUT_COLUMNS, "wall_s", "resumed", "folder", "seed",
    *_INPUT_COLUMNS,
)


def _get(data: Any, *path: str) -> Any:
    for key in path:
        if not isinstance(data, Mapping) or key not in data:
            return None
        data = data[key]
    return data


def _max(values: Any) -> float | None:
    if not isinstance(values, Mapping):
        return None
    nums = [float(v) for v in values.values() if isinstance(v, int | float)]
    return max(nums) if nums else None


def result_columns(results: Mapping[str, Any]) -> dict[str, Any]:
    """The summary's output columns from a results.json (None where a section is missing)."""
    row: dict[str, Any] = {
        "J": _get(results, "J"),
        "stop_reason": _get(results, "optimizer", "stop_reason"),
        "evaluations": _get(results, "optimizer", "evaluations"),
    }
    for j in JOINTS:
        row[f"{j}_peak_moment_Nm"] = _get(results, "joints", j, "peak_moment_Nm")
        row[f"{j}_peak_mur"] = _get(results, "joints", j, "peak_mur")
        row[f"{j}_safe"] = _get(results, "joints", j, "safe")
    row["all_joints_safe"] = _get(results, "verdict", "all_joints_safe")
    row["lowback_peak_compression_N"] = _get(results, "lowback", "peak_compression_N")
    row["lowback_verdict"] = _get(results, "lowback", "verdict")
    row["lifting_index"] = _get(results, "verdict", "lifting_index")
    row["balance_verdict"] = _get(results, "balance", "verdict")
    row["verification_passed"] = _get(results, "verification", "passed")
    row["verification_max_error_deg"] = _max(
        _get(results, "verification", "discrete", "max_error_deg"))
    row["verification_continuous_max_error_deg"] = _max(
        _get(results, "verification", "continuous", "max_error_deg"))
    return row


def _case_row(case: Case, seed: int) -> Row:
    row: Row = dict.fromkeys(ROW_COLUMNS)
    row.update(case=case.name, folder=case.folder, seed=seed, resumed=False)
    for key, label in case.labels.items():
        row[f"label.{key}"] = label
    if case.task is not None:
        inputs = case.task.to_dict()
    else:
        inputs = _deep_merge(Task.sample().to_dict(), case.data)
    flat = _flatten_inputs(inputs)
    for key in _INPUT_COLUMNS:
        row[key] = flat.get(key)
    return row


def _error_row(case: Case, seed: int, message: str, wall_s: float | None = None) -> Row:
    row = _case_row(case, seed)
    row.update(status="error", error=message, wall_s=wall_s)
    return row


# ---------------------------------------------------------------------------------------------
# The worker
# ---------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Job:
    """Everything a worker needs to run one case (picklable).

    Attributes:
        case: The case (with a valid task).
        out_dir: Absolute path of the case folder to write.
        seed: GA seed.
        ga_config: GA settings (None: default).
        outputs: Which outputs to write.
        nthread: Threads of the case's batched dynamics (and BLAS).
    """

    case: Case
    out_dir: str
    seed: int
    ga_config: GAConfig | None
    outputs: Outputs
    nthread: int


def run_case(job: Job) -> Row:
    """Run one case and return its summary row; every exception becomes an error row."""
    from liftmj import pipeline

    start = time.perf_counter()
    case = job.case
    try:
        if case.task is None:
            raise ValueError(case.error or "invalid case")
        results = pipeline.run(case.task, job.out_dir, seed=job.seed, ga_config=job.ga_config,
                               outputs=job.outputs, nthread=job.nthread)
    except Exception as e:
        return _error_row(case, job.seed, _one_line(e), time.perf_counter() - start)
    row = _case_row(case, job.seed)
    row.update(result_columns(results))
    row.update(status="ok", wall_s=time.perf_counter() - start)
    return row


# ---------------------------------------------------------------------------------------------
# Executors
# ---------------------------------------------------------------------------------------------


class Future(Protocol):
    """What `Executor.submit` returns (concurrent.futures and Dask futures both fit)."""

    def result(self, timeout: float | None = None) -> Any: ...

    def cancel(self) -> bool: ...


class Executor(Protocol):
    """What runs the cases: submit work, collect it as it completes.

    `run_plan` owns no pool of its own; everything that differs between a local process pool
    and a cluster lives behind this interface.
    """

    def threads_per_case(self, cases: int) -> int:
        """Threads each case may use (its batched dynamics and BLAS), given `cases` to run."""
        ...

    def submit(self, fn: Callable[[Job], Row], job: Job) -> Future:
        """Start `fn(job)`; returns a future of its row."""
        ...

    def as_completed(self, futures: Iterable[Future]) -> Iterator[Future]:
        """Yield the futures as they finish."""
        ...

    def started(self) -> set[str]:
        """Folders of the cases whose worker began running them (for crash attribution)."""
        ...

    def recover(self) -> None:
        """Make the executor usable again after a worker crash broke it."""
        ...

    def stop(self) -> None:
        """Cancel pending work and stop running work now (Ctrl-C)."""
        ...

    def close(self) -> None:
        """Release the executor's resources."""
        ...


_started_queue: Any = None


def _init_worker(started: Any, nthread: int) -> None:
    """Local pool worker: Ctrl-C is the main process's to handle; cap native threads."""
    global _started_queue
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _started_queue = started
    for name in _THREAD_ENV:
        os.environ[name] = str(nthread)


def _tracked(fn: Callable[[Job], Row], job: Job) -> Row:
    if _started_queue is not None:
        _started_queue.put(job.case.folder)
    return fn(job)


@contextlib.contextmanager
def _thread_env(nthread: int) -> Iterator[None]:
    """Spawned workers inherit the environment: size their BLAS pools before they start."""
    saved = {name: os.environ.get(name) for name in _THREAD_ENV}
    try:
        for name in _THREAD_ENV:
            os.environ.setdefault(name, str(nthread))
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


class LocalExecutor:
    """A local process pool (`concurrent.futures.ProcessPoolExecutor`, spawn context).

    Spawned (not forked) workers are safe with MuJoCo's and BLAS's threads. Each case gets
    `cpu_count // workers` threads (at least 1). A crashed worker process breaks the pool;
    `recover` makes a new one.
    """

    def __init__(self, workers: int | None = None, *, context: str = "spawn") -> None:
        cpus = os.cpu_count() or 1
        if workers is None:
            workers = cpus
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise _fail("workers", workers, "a whole number of worker processes >= 1")
        self.workers = workers
        self._cpus = cpus
        self._context = multiprocessing.get_context(context)
        self._pool: cf.ProcessPoolExecutor | None = None
        self._queue: Any = None
        self._started: set[str] = set()
        self._nthread = max(1, cpus // workers)

    def threads_per_case(self, cases: int) -> int:
        self._nthread = max(1, self._cpus // max(1, min(self.workers, cases)))
        return self._nthread

    def _ensure(self) -> cf.ProcessPoolExecutor:
        if self._pool is None:
            self._queue = self._context.SimpleQueue()  # put() writes at once: no lost message
            self._pool = cf.ProcessPoolExecutor(
                self.workers, mp_context=self._context, initializer=_init_worker,
                initargs=(self._queue, self._nthread),
            )
        return self._pool

    def submit(self, fn: Callable[[Job], Row], job: Job) -> Future:
        pool = self._ensure()
        with _thread_env(self._nthread):  # the pool spawns its processes inside submit
            return pool.submit(_tracked, fn, job)

    def as_completed(self, futures: Iterable[Future]) -> Iterator[Future]:
        return cf.as_completed(futures)  # type: ignore[arg-type]

    def started(self) -> set[str]:
        if self._queue is not None:
            with contextlib.suppress(OSError, ValueError, EOFError):
                while not self._queue.empty():
                    self._started.add(self._queue.get())
        return set(self._started)

    def recover(self) -> None:
        self.started()
        self._discard(kill=True)
        self._started.clear()

    def stop(self) -> None:
        self._discard(kill=True)

    def close(self) -> None:
        self._discard(kill=False)

    def _discard(self, *, kill: bool) -> None:
        pool, self._pool = self._pool, None
        if pool is not None:
            if kill:
                for proc in list(getattr(pool, "_processes", {}).values()):
                    with contextlib.suppress(Exception):
                        proc.terminate()
            pool.shutdown(wait=True, cancel_futures=True)
        if self._queue is not None:
            with contextlib.suppress(Exception):
                self._queue.close()
            self._queue = None

    def __enter__(self) -> LocalExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class DaskExecutor:
    """A Dask distributed cluster (optional extra `liftmj[dask]`).

    The output folder must be on a file system that the workers share with this process,
    at the same path. Each case runs in one Dask worker thread with `nthread` threads of its
    own (default 1: size the cluster's parallelism with the workers' `--nthreads`). Dask
    itself retries a case whose worker died; one that keeps killing workers fails with
    `KilledWorker`, which becomes its error row.

    Args:
        address: Scheduler address (`tcp://HOST:PORT`), or an existing `distributed.Client`.
        nthread: Threads per case.
    """

    def __init__(self, address: Any, *, nthread: int = 1) -> None:
        try:
            import distributed
        except ImportError:
            raise ValueError(
                "scheduler: the Dask executor needs dask.distributed; install it with "
                "pip install 'liftmj[dask]'"
            ) from None
        self._distributed = distributed
        if isinstance(address, distributed.Client):
            self.client, self._own = address, False
        else:
            if not isinstance(address, str) or not address:
                raise _fail("scheduler", address, "a scheduler address such as tcp://HOST:8786")
            try:
                self.client = distributed.Client(address, timeout=30)
            except (OSError, TimeoutError) as e:
                raise ValueError(
                    f"scheduler = {address!r} is unreachable: {_one_line(e)}"
                ) from None
            self._own = True
        self.nthread = nthread
        self._futures: list[Any] = []

    def threads_per_case(self, cases: int) -> int:
        return self.nthread

    def submit(self, fn: Callable[[Job], Row], job: Job) -> Future:
        future = self.client.submit(fn, job, pure=False,
                                    key=f"liftmj-case-{job.case.folder}-{os.urandom(4).hex()}")
        self._futures.append(future)
        return future

    def as_completed(self, futures: Iterable[Future]) -> Iterator[Future]:
        return iter(self._distributed.as_completed(list(futures)))

    def started(self) -> set[str]:
        return set()

    def recover(self) -> None:
        pass

    def stop(self) -> None:
        with contextlib.suppress(Exception):
            self.client.cancel(self._futures, force=True)
        self._futures = []

    def close(self) -> None:
        self._futures = []
        if self._own:
            self.client.close()

    def __enter__(self) -> DaskExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ---------------------------------------------------------------------------------------------
# The batch
# ---------------------------------------------------------------------------------------------


@dataclasses.dataclass
class BatchSummary:
    """The rows of a batch, in plan order.

    Attributes:
        rows: One row per finished case (see `ROW_COLUMNS`).
        total: Cases in the plan.
        ran: Cases run by this call (not resumed).
        interrupted: The batch was stopped (Ctrl-C) before every case finished.
        meta: Seed, GA settings, outputs and plan source, written to summary.json.
    """

    rows: list[Row]
    total: int
    ran: int = 0
    interrupted: bool = False
    meta: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def failed(self) -> int:
        """Rows with status `error`."""
        return sum(r["status"] == "error" for r in self.rows)

    @property
    def ok(self) -> int:
        """Rows with status `ok`."""
        return sum(r["status"] == "ok" for r in self.rows)

    @property
    def resumed(self) -> int:
        """Rows taken from complete case folders (`resume=True`)."""
        return sum(bool(r.get("resumed")) for r in self.rows)

    def columns(self) -> list[str]:
        """The summary's columns: ROW_COLUMNS with the plan's label columns before inputs."""
        labels = sorted({k for r in self.rows for k in r if k.startswith("label.")})
        at = ROW_COLUMNS.index("seed") + 1
        return [*ROW_COLUMNS[:at], *labels, *ROW_COLUMNS[at:]]

    def to_csv(self) -> str:
        """summary.csv: one row per case, flat column names, empty cells for missing values."""
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=self.columns(), lineterminator="\n")
        writer.writeheader()
        for row in self.rows:
            writer.writerow({k: "" if row.get(k) is None else _csv_cell(row.get(k))
                             for k in writer.fieldnames})
        return buf.getvalue()

    def to_json(self) -> str:
        """summary.json: counts, the run's settings, and the rows (same columns as the CSV)."""
        cols = self.columns()
        data = {
            "liftmj_version": liftmj.__version__,
            **self.meta,
            "cases": self.total,
            "ok": self.ok,
            "failed": self.failed,
            "resumed": self.resumed,
            "interrupted": self.interrupted,
            "rows": [{k: _json_value(r.get(k)) for k in cols} for r in self.rows],
        }
        return json.dumps(data, indent=2, allow_nan=False) + "\n"

    def write(self, out_dir: str | os.PathLike[str]) -> None:
        """Write summary.csv and summary.json into out_dir, each atomically."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        _atomic_write(out / "summary.csv", self.to_csv())
        _atomic_write(out / "summary.json", self.to_json())


def _csv_cell(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return "inf" if value > 0 else ("-inf" if value < 0 else "nan")
    return value


def _json_value(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _atomic_write(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.partial-", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _complete_row(case: Case, folder: Path, seed: int) -> Row | None:
    """The row of a complete case folder (results.json for the same task), else None."""
    try:
        saved = json.loads((folder / "results.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if case.task is None or not isinstance(saved, dict):
        return None
    if saved.get("task") != json.loads(json.dumps(case.task.to_dict())):
        return None  # the plan changed this case since: run it again
    row = _case_row(case, _get(saved, "optimizer", "seed") if "optimizer" in saved else seed)
    row.update(result_columns(saved))
    row.update(status="ok", resumed=True)
    return row


def _clean_partials(out: Path, folder: str) -> None:
    """Remove temporary folders an interrupted run left for a case (never the case itself)."""
    for tmp in out.glob(f".{glob_escape(folder)}.partial-*"):
        shutil.rmtree(tmp, ignore_errors=True)
    for tmp in out.glob(f".{glob_escape(folder)}.old-*"):
        shutil.rmtree(tmp, ignore_errors=True)


def glob_escape(text: str) -> str:
    """Escape glob metacharacters (safe folder names have none but `[`-free is not assumed)."""
    return re.sub(r"([*?\[\]])", r"[\1]", text)


def run_plan(
    plan: Plan,
    out_dir: str | os.PathLike[str],
    *,
    executor: Executor | None = None,
    seed: int = 0,
    ga_config: GAConfig | None = None,
    outputs: Outputs = _DEFAULT_OUTPUTS,
    resume: bool = False,
    progress: Progress | None = None,
    worker: Callable[[Job], Row] = run_case,
) -> BatchSummary:
    """Run every case of a plan and write summary.csv / summary.json under out_dir.

    Args:
        plan: The validated plan.
        out_dir: Output folder: one folder per case, and the summary files.
        executor: What runs the cases (default: a `LocalExecutor` on all cores, closed at the
            end). A given executor is not closed.
        seed: GA seed of every case.
        ga_config: GA settings (default `GAConfig.default()`).
        outputs: Which outputs each case writes.
        resume: Skip complete cases (their rows come from their saved results.json).
        progress: Called as progress(done, total, case name) after each case (resumed and
            invalid cases first).
        worker: The function that runs one case (default `run_case`; for tests and tools).

    Returns:
        The summary (also written). `summary.failed` counts the error rows.

    Raises:
        KeyboardInterrupt: after stopping the running cases and writing the summary of the
            finished ones.
    """
    out = Path(out_dir).resolve()
    if out.exists() and not out.is_dir():
        raise _fail("output folder", os.fspath(out_dir), "a folder (this is a file)")
    total = len(plan.cases)
    meta = {
        "plan": plan.source,
        "seed": seed,
        "ga": dataclasses.asdict(ga_config or GAConfig.default()),
        "outputs": {**dataclasses.asdict(outputs), "size": list(outputs.size)},
    }
    rows: dict[str, Row] = {}
    done = 0

    def finish(case: Case, row: Row) -> None:
        nonlocal done
        rows[case.folder] = row
        done += 1
        if progress is not None:
            progress(done, total, case.name)

    out.mkdir(parents=True, exist_ok=True)
    todo: list[Case] = []
    own = executor is None
    ex: Executor = LocalExecutor() if executor is None else executor
    summary = BatchSummary(rows=[], total=total, meta=meta)
    try:
        for case in plan.cases:
            _clean_partials(out, case.folder)
            if case.task is None:
                finish(case, _error_row(case, seed, case.error or "invalid case"))
                continue
            row = _complete_row(case, out / case.folder, seed) if resume else None
            if row is not None:
                finish(case, row)
            else:
                todo.append(case)
        nthread = ex.threads_per_case(len(todo))
        jobs = {c.folder: Job(case=c, out_dir=os.fspath(out / c.folder), seed=seed,
                              ga_config=ga_config, outputs=outputs, nthread=nthread)
                for c in todo}
        _run_jobs(ex, worker, jobs, lambda job, row: finish(job.case, row))
    except KeyboardInterrupt:
        ex.stop()
        for case in todo:
            if case.folder not in rows:
                _clean_partials(out, case.folder)
        summary.interrupted = True
        raise
    finally:
        if own:
            ex.close()
        summary.rows = [rows[c.folder] for c in plan.cases if c.folder in rows]
        summary.ran = sum(c.folder in rows for c in todo)
        summary.write(out)
    return summary


def _run_jobs(ex: Executor, worker: Callable[[Job], Row], jobs: dict[str, Job],
              finish: Callable[[Job, Row], None]) -> None:
    """Run jobs to completion; a crashed worker breaks only the cases it was running.

    After a pool breaks, cases that never started are run again on a recovered pool; cases
    that had started ("suspects") are retried one at a time at the end, and one that breaks
    the pool on its own is the culprit and gets an error row.
    """
    pending = dict(jobs)
    suspects: list[Job] = []
    rounds: dict[str, int] = {}
    while pending:
        futures: dict[Any, Job] = {}
        broken: list[Job] = []
        for job in pending.values():
            try:
                futures[ex.submit(worker, job)] = job
            except BrokenProcessPool:  # a worker died while we were still submitting
                broken.append(job)
        for future in ex.as_completed(futures):
            job = futures[future]
            try:
                row = future.result()
            except cf.CancelledError:
                continue
            except BrokenProcessPool:
                broken.append(job)
                continue
            except Exception as e:  # e.g. Dask's KilledWorker, an unpicklable result
                row = _error_row(job.case, job.seed, _one_line(e))
            pending.pop(job.case.folder)
            finish(job, row)
        if broken:
            started = ex.started()
            ex.recover()
            for job in broken:
                _clean_partials(Path(job.out_dir).parent, job.case.folder)
                rounds[job.case.folder] = rounds.get(job.case.folder, 0) + 1
                if job.case.folder in started or not started or rounds[job.case.folder] > 3:
                    pending.pop(job.case.folder)
                    suspects.append(job)
    for job in suspects:
        try:
            row = ex.submit(worker, job).result()
        except BrokenProcessPool:
            ex.recover()
            _clean_partials(Path(job.out_dir).parent, job.case.folder)
            row = _error_row(job.case, job.seed,
                             "worker process crashed while running this case "
                             "(killed, out of memory or a crash in native code)")
        except Exception as e:
            row = _error_row(job.case, job.seed, _one_line(e))
        finish(job, row)
