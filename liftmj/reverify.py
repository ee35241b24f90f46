"""`liftmj verify`: recompute a saved result from its task and genes and compare every file.

`reverify(folder)` re-evaluates the lift from the saved task and genes (a measured lift: its
saved states), verifies and assesses it again (`liftmj.pipeline.reanalyse`), writes its result
files to a temporary folder and compares them with the saved ones (`liftmj.io.diff`); the
forward replays also run on the saved model.xml's own torques (`verify.check_saved`).
"""

from __future__ import annotations

import dataclasses
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from liftmj._check import RESULT_LIMIT, InputError, fail, read_text
from liftmj._warnings import captured_warnings
from liftmj.analysis import verify
from liftmj.body import Body
from liftmj.io import diff, outdir, results
from liftmj.pipeline import reanalyse


@dataclasses.dataclass(frozen=True)
class Reverification:
    """What `liftmj verify` found (`reverify`).

    Attributes:
        verification: The forward replays recomputed from the saved genes, with the saved
            files' own consistency (`saved_files`); None for a measured lift (no plan to
            replay) or when the folder could not be read that far.
        differences: The first difference of each file that differs from its recomputation
            (or is missing or unreadable), in `FILES` order.
        compared: The files compared.
    """

    verification: verify.Verification | None
    differences: tuple[diff.Difference, ...]
    compared: tuple[str, ...]

    @property
    def passed(self) -> bool:
        """No difference, and the replays (if any) passed."""
        return not self.differences and (self.verification is None or self.verification.passed)


def _wall_time(path: str) -> bool:
    return path.rsplit(".", 1)[-1].endswith("wall_s")


#: results.json keys that the task and the genes do not determine: the video's statistics
#: (recomputing them means rendering), the warnings of the original run, the version that
#: wrote it. Keys ending in `wall_s` (wall times) are not compared either.
UNDERIVED_KEYS = ("render", "warnings", "liftmj_version")


def reverify(out_dir: str | os.PathLike[str]) -> Reverification:
    """Recompute a saved result from its task and genes and compare every file with it.

    The lift is re-evaluated from the saved task and genes (for a measured lift, the saved
    states), verified and assessed again, and its result files are written to a temporary
    folder; results.json is compared key by key (except `UNDERIVED_KEYS` and wall times),
    timeseries.csv, motion.mot and moments.sto cell by cell, trajectory.npz array by array
    (replays included), model.xml line by line, each within `liftmj.io.diff`'s tolerances;
    every file the folder's marker lists must exist. The forward replays also run on the
    saved model.xml's own torques (`verify.check_saved`).

    Raises:
        InputError: out_dir is not a folder.
    """
    path = Path(out_dir)
    if not path.is_dir():
        raise fail("result folder", os.fspath(out_dir), "a folder written by `liftmj lift`")
    differences: list[diff.Difference] = []

    def failed(file: str, problem: str) -> Reverification:
        return Reverification(None, (diff.Difference(file, "", problem, ""),), ())

    try:
        folder = results.read(path)
    except InputError as e:
        return failed("results.json", _problem(e))
    try:
        lift = folder.lift()
        saved_arrays = folder.npz
    except InputError as e:
        return failed("trajectory.npz", _problem(e))
    except (ValueError, IndexError, KeyError) as e:
        return failed("trajectory.npz", f"its arrays do not fit the task ({_problem(e)})")
    section = None
    with captured_warnings():
        assessed = reanalyse(folder, lift)
        if assessed.verification is not None:
            try:
                saved = verify.check_saved(folder.model(), saved_arrays, lift.report)
            except InputError as e:
                differences.append(diff.Difference("model.xml", "", _problem(e), ""))
                saved = None
            section = dataclasses.replace(
                assessed.verification, saved_files=saved,
                passed=bool(assessed.verification.passed and saved is not None
                            and saved.passed))
        with tempfile.TemporaryDirectory(prefix="liftmj-verify-") as tmp:
            expected = Path(tmp)
            results.write(assessed, expected, body=Body.for_task(lift.task))
            differences += _compare_files(path, expected, saved_arrays)
    marker = outdir.read_marker(path)
    for name in (marker or {}).get("files", []):
        if not os.path.lexists(path / name) and all(d.file != name for d in differences):
            differences.append(diff.Difference(name, "", "is missing (the folder's "
                                               ".liftmj-output lists it)", ""))
    return Reverification(section, tuple(differences), results.FILES)


def _problem(e: BaseException) -> str:
    return " ".join(str(e).split())


def _compare_files(saved: Path, expected: Path, saved_arrays: Any) -> list[diff.Difference]:
    """The first difference of each result file (saved vs recomputed)."""
    found: list[diff.Difference | None] = []
    for name in results.FILES:
        if not (saved / name).is_file():
            found.append(diff.Difference(name, "", "is missing", ""))
            continue
        new = expected / name
        if name == "trajectory.npz":
            with np.load(new) as data:
                arrays = {k: data[k] for k in data.files}
            found.append(diff.arrays_diff(name, saved_arrays, arrays))
            continue
        try:
            text = read_text(name, saved / name, RESULT_LIMIT, "write the folder again")
        except InputError as e:
            found.append(diff.Difference(name, "", _problem(e), ""))
            continue
        if name == "results.json":
            saved_json = json.loads(text)  # parsed before by results.read
            expected_json = json.loads(new.read_text(encoding="utf-8"))
            for key in UNDERIVED_KEYS:
                if isinstance(saved_json, dict) and key in saved_json:
                    expected_json[key] = saved_json[key]
            found.append(diff.json_diff(name, saved_json, expected_json, skip=_wall_time))
        elif name in ("model.xml", "model.osim"):
            found.append(diff.text_diff(name, text, new.read_text(encoding="utf-8")))
        else:
            found.append(diff.table_diff(name, text, new.read_text(encoding="utf-8")))
    return [d for d in found if d is not None]
