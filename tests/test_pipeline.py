"""Tests of ``liftmj.pipeline``: one lift end to end, and the atomic result folder.

One full run (with the PNG plots, which take most of the time) is shared by the module; the
failure and replacement tests run without plots, or fail before any plot is drawn.
"""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import liftmj.views.plots
from liftmj import pipeline
from liftmj._check import InputError
from liftmj.analysis import assess, verify
from liftmj.io import results
from liftmj.optimise import ga
from liftmj.pipeline import Outputs
from liftmj.reverify import reverify
from liftmj.task import JOINTS, Task
from liftmj.views import plots, render

TINY = ga.GAConfig.default().replace(population=12, generations=4, polish=None)
NO_VIDEO = Outputs(video=False)
FAST = Outputs(video=False, plots=False)
SECTIONS = ("verification", "lowback", "niosh", "balance", "verdict")
REPLAYS = ("discrete", "continuous", "strength_limited")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
MP4_MIN_BYTES = 1_000
#: Linear interpolation of the 200 Hz report onto the replay's 400 Hz steps: ~h²θ̈/8 ≈ 4e-5 rad.
INTERP_ATOL_RAD = 1e-3


class BoomError(RuntimeError):
    """The failure injected in the middle of writing."""


def _strict_json(path: Path) -> dict:
    def reject(constant: str) -> None:
        raise ValueError(f"non-standard JSON constant {constant}")

    return json.loads(path.read_text(encoding="utf-8"), parse_constant=reject)


def _content(assessed: pipeline.AssessedLift) -> dict:
    """The results.json content of an assessed lift, as the writer forms it."""
    return results.results_file(assessed).to_dict()


def _leftovers(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if ".partial-" in p.name or ".old-" in p.name)


def _boom(*args: object, **kwargs: object) -> None:
    raise BoomError("plotting failed")


@pytest.fixture(scope="module")
def full(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    parent = tmp_path_factory.mktemp("pipeline")
    content = _content(pipeline.run(Task.sample(), parent / "out", ga_config=TINY,
                                    outputs=NO_VIDEO))
    return parent / "out", content


def test_run_writes_every_file(full: tuple[Path, dict]) -> None:
    out, _ = full
    names = {p.name for p in out.iterdir()}
    expected = {"results.json", "timeseries.csv", "trajectory.npz", "model.xml", "model.osim",
                "motion.mot",
                "moments.sto"}
    expected |= {f"{name}.png" for name in plots.PLOTS}
    assert names == expected | {".liftmj-output"}  # no video files: video is off
    for name in plots.PLOTS:
        data = (out / f"{name}.png").read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) > 10_000, name
    assert _leftovers(out.parent) == []


def test_results_json_has_every_section(full: tuple[Path, dict]) -> None:
    out, content = full
    data = _strict_json(out / "results.json")
    assert data == content
    for key in SECTIONS:
        assert isinstance(data[key], dict) and data[key], key
    assert data["verification"]["passed"] is True
    assert set(data["verification"]) >= {*REPLAYS, "passed", "note"}
    assert set(data["verdict"]["joints"]) == set(JOINTS)
    assert "render" not in data


def test_timeseries_has_standard_then_assessment_columns(full: tuple[Path, dict]) -> None:
    out, _ = full
    header = (out / "timeseries.csv").read_text(encoding="utf-8").splitlines()[0].split(",")
    assert tuple(header) == results.TIMESERIES_COLUMNS + assess.COLUMNS
    rows = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    data = _strict_json(out / "results.json")
    assert rows[:, header.index("l5s1_compression_N")].max() == pytest.approx(
        data["lowback"]["peak_compression_N"], rel=1e-12)


def test_trajectory_holds_the_replays(full: tuple[Path, dict]) -> None:
    out, content = full
    traj = np.load(out / "trajectory.npz")
    for name in REPLAYS:
        t, q, u = (traj[f"replay_{name}_{a}"] for a in ("time", "qpos", "ctrl"))
        assert q.shape == (len(t), len(JOINTS)) and u.shape == (len(t) - 1, len(JOINTS))
        assert t[-1] == pytest.approx(Task.sample().duration_s)
    # The stored discrete replay is the plan at its own times, to the documented tolerance.
    disc_t, disc_q = traj["replay_discrete_time"], traj["replay_discrete_qpos"]
    for i in range(len(JOINTS)):
        plan = np.interp(disc_t, traj["time"], traj["qpos"][:, i])
        assert np.abs(disc_q[:, i] - plan).max() < INTERP_ATOL_RAD
    assert content["verification"]["discrete"]["max_error_rad"] <= verify.DISCRETE_TOLERANCE_RAD


def test_reverify_reproduces_the_stored_verification(full: tuple[Path, dict]) -> None:
    out, content = full
    found = reverify(out)
    assert found.differences == () and found.passed
    assert found.verification is not None
    again = found.verification.to_dict()
    for name in REPLAYS:
        assert again[name]["max_error_rad"] == content["verification"][name]["max_error_rad"]
    assert again["passed"] is content["verification"]["passed"] is True


def test_result_folder_has_ordinary_permissions(full: tuple[Path, dict]) -> None:
    out, _ = full
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(out.stat().st_mode) == 0o777 & ~umask


def test_failure_in_the_middle_leaves_nothing(tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(liftmj.views.plots, "write_all", _boom)
    with pytest.raises(BoomError):
        pipeline.run(Task.sample(), tmp_path / "out", ga_config=TINY, outputs=NO_VIDEO)
    assert list(tmp_path.iterdir()) == []


def test_existing_folder_is_replaced_only_on_success(tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("the user's")
    # A folder liftmj did not write is refused before anything runs.
    with pytest.raises(InputError, match="--overwrite"):
        pipeline.run(Task.sample(), out, ga_config=TINY, outputs=NO_VIDEO)
    with monkeypatch.context() as m:
        m.setattr(liftmj.views.plots, "write_all", _boom)
        with pytest.raises(BoomError):
            pipeline.run(Task.sample(), out, ga_config=TINY, outputs=NO_VIDEO, overwrite=True)
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
    assert _leftovers(tmp_path) == []
    # With overwrite the results go in beside the user's file, which is kept.
    content = _content(pipeline.run(Task.sample(), out, ga_config=TINY, outputs=NO_VIDEO,
                                    overwrite=True))
    assert (out / "notes.txt").read_text() == "the user's"
    assert _strict_json(out / "results.json") == content
    assert (out / "angles.png").exists()
    # A second run into liftmj's folder needs no overwrite; the plots it no longer writes
    # are removed, the user's file stays.
    content = _content(pipeline.run(Task.sample(), out, ga_config=TINY, outputs=FAST))
    assert (out / "notes.txt").read_text() == "the user's"
    assert not (out / "angles.png").exists()
    assert _strict_json(out / "results.json") == content
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_video_is_rendered(tmp_path: Path) -> None:
    try:
        render.select_backend()
    except render.RenderUnavailable as err:
        pytest.skip(f"no offscreen GL here: {err}")
    outputs = Outputs(video=True, plots=False, fps=10, size=(320, 240))
    content = _content(pipeline.run(Task.sample(), tmp_path / "out", ga_config=TINY,
                                    outputs=outputs))
    out = tmp_path / "out"
    assert (out / "lift.mp4").stat().st_size > MP4_MIN_BYTES
    assert (out / "stroboscope.png").read_bytes()[:8] == PNG_MAGIC
    assert content["render"]["rendered"] is True
    # Real time at the requested rate: a 1.5 s lift at 10 frames per second.
    assert content["render"]["frames"] == pytest.approx(1.5 * 10, abs=1)
    assert _strict_json(out / "results.json")["render"] == content["render"]


@pytest.mark.parametrize("polish", [True, False])
def test_the_summary_names_the_finish_only_where_it_ran(polish: bool) -> None:
    """With a polish the finish follows the least-squares level; after a raw GA (no polish,
    the task's basis) none runs, though the settings ask for one."""
    from liftmj.views import summary

    config = ga.GAConfig.default(generations=3, population=8, finish_iterations=5)
    if not polish:
        config = config.replace(polish=None)
    lift = pipeline.predict(Task.sample(), seed=0, ga_config=config)
    assessed = pipeline.analyse(lift, strength_limited=False)
    text = summary.table(results.results_file(assessed))
    assert ("finished by at most 5 L-BFGS-B iterations" in text) is polish, text


def test_a_run_without_plots_never_imports_matplotlib(tmp_path: Path) -> None:
    """matplotlib takes ~0.4 s to import: a lift without plots (as a batch worker with
    --no-plots runs it) and the batch machinery leave it unloaded; a replot loads it."""
    script = (
        "import sys\n"
        "from pathlib import Path\n"
        "from liftmj import batch, pipeline\n"
        "from liftmj.optimise import ga\n"
        "from liftmj.task import Task\n"
        "tiny = ga.GAConfig.default().replace(population=12, generations=4, polish=None)\n"
        "out = Path(sys.argv[1]) / 'lift'\n"
        "pipeline.run(Task.sample(), out, ga_config=tiny,\n"
        "             outputs=pipeline.Outputs(video=False, plots=False))\n"
        "before = 'matplotlib' in sys.modules\n"
        "pipeline.replot(out)\n"
        "print(before, 'matplotlib' in sys.modules, (out / 'angles.png').is_file())\n")
    done = subprocess.run([sys.executable, "-c", script, str(tmp_path)], capture_output=True,
                          text=True, check=True, env={**os.environ, "MUJOCO_GL": "egl"})
    assert done.stdout.split() == ["False", "True", "True"], done.stderr
