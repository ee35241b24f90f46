"""The PNG plots: every one is written, decodes, is large and not blank; energy is consistent."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from liftmj import pipeline
from liftmj._check import InputError
from liftmj.analysis.assess import AssessedLift
from liftmj.optimise import ga
from liftmj.optimise.solve import solve
from liftmj.records import Level
from liftmj.task import Task
from liftmj.views import convergence, plots, sagittal
from liftmj.views.figure import DPI

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def result() -> AssessedLift:
    """A quick (not converged) solution of the paper's sample task, assessed."""
    config = ga.GAConfig.default().replace(population=10, generations=3, polish=None)
    return pipeline.analyse(solve(Task.sample(), seed=0, ga_config=config),
                            strength_limited=False)


@pytest.fixture(scope="module")
def written(result: AssessedLift, tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """The plots of `result`, written once for the module."""
    return plots.write_all(result, tmp_path_factory.mktemp("plots"))


def assert_valid_png(path: Path) -> None:
    """A real, decodable, reasonably large PNG with visible content."""
    assert path.read_bytes()[:8] == PNG_MAGIC, path.name
    assert path.stat().st_size > 10_000, path.name
    image = iio.imread(path)
    assert image.ndim == 3 and min(image.shape[:2]) > 500, (path.name, image.shape)
    assert float(np.std(image[..., :3])) > 5.0, f"{path.name} looks blank"


def test_write_all_writes_every_plot(written: list[Path]) -> None:
    assert [p.name for p in written] == [f"{name}.png" for name in plots.PLOTS]
    for path in written:
        assert_valid_png(path)


def test_extra_plots_are_written(
    result: AssessedLift, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(plots, "PLOTS", {"mur": plots.Plot(plots.plot_mur)})  # keep it quick
    paths = plots.write_all(result, tmp_path, extra={"custom": plots.Plot(plots.plot_angles)})
    assert paths == [tmp_path / "mur.png", tmp_path / "custom.png"]
    assert_valid_png(paths[-1])


def test_replot_of_a_folder(result: AssessedLift, tmp_path: Path) -> None:
    pipeline.write_outputs(result.lift, tmp_path, outputs=pipeline.Outputs(video=False,
                                                                           plots=False))
    paths = pipeline.replot(tmp_path)
    assert {p.name for p in paths} == {f"{name}.png" for name in plots.PLOTS}
    for path in paths:
        assert path.parent == tmp_path
        assert_valid_png(path)
    marker = json.loads((tmp_path / ".liftmj-output").read_text())
    assert {p.name for p in paths} <= set(marker["files"])  # liftmj's: replaced next time
    assert not list(tmp_path.glob(".update.partial-*"))


def test_energy_curves_match_joint_work(result: AssessedLift) -> None:
    c = result.assessment.energy_curves
    n = len(result.lift.report.time_s)
    curves = (c.kinetic_J, c.potential_J, c.total_J, c.work_J)
    assert all(len(v) == n for v in curves)
    for v in curves:
        assert v[0] == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(c.total_J, c.kinetic_J + c.potential_J)
    assert c.total_J[-1] > 100.0  # the body stands up and lifts the load
    assert c.total_J[-1] == pytest.approx(c.work_J[-1], rel=5e-3)


# -- formats -------------------------------------------------------------------------------------


def test_png_plots_are_150_dpi(written: list[Path]) -> None:
    from PIL import Image

    for path in written:
        with Image.open(path) as image:
            assert image.info["dpi"] == pytest.approx((DPI, DPI), abs=0.05)  # pixels per metre
            assert DPI >= 150
    with Image.open(written[0]) as angles:  # a 10 x 6 inch figure
        assert angles.size == (10 * DPI, 6 * DPI)


@pytest.mark.parametrize(("fmt", "magic"), [("svg", b"<?xml"), ("pdf", b"%PDF-")])
def test_vector_plots_are_written_and_reproducible(
        result: AssessedLift, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fmt: str,
        magic: bytes) -> None:
    keep = ("moments", "convergence", "stroboscope_stick")  # a grid, a log axis, patches
    monkeypatch.setattr(plots, "PLOTS", {k: plots.PLOTS[k] for k in keep})
    first = plots.write_all(result, tmp_path / "a", fmt=fmt)
    second = plots.write_all(result, tmp_path / "b", fmt=fmt)
    assert [p.name for p in first] == [f"{k}.{fmt}" for k in keep]
    for a, b in zip(first, second, strict=True):
        data = a.read_bytes()
        assert data.startswith(magic) and len(data) > 10_000, a.name
        assert data == b.read_bytes(), f"{a.name} differs between two writes"
    if fmt == "svg":
        assert b"<svg" in first[0].read_bytes() and b"<image" not in first[0].read_bytes()


def test_an_unknown_figure_format_is_refused(result: AssessedLift, tmp_path: Path) -> None:
    with pytest.raises(InputError, match="png, svg, pdf"):
        plots.write_all(result, tmp_path, fmt="gif")
    assert not list(tmp_path.iterdir())


# -- convergence and the stick figures ---------------------------------------------------------


def test_convergence_stages_run_down_to_the_final_j(result: AssessedLift, tmp_path: Path) -> None:
    run = result.lift.run
    assert run is not None
    ga_end = run.history[-1].evaluations
    levels = (Level(4, 2.0, ga_end + 500, 1.0, samples=20), Level(8, 1.5, 3000, 2.0),
              Level(8, 1.6, 400, 1.0, 1.0, 10.0), Level(8, 1.55, 300, 1.0, 10.0, 100.0))
    rich = dataclasses.replace(run, levels=levels, J=1.45)
    stages = convergence.convergence_stages(rich)
    assert [j for _, j, _, _ in stages] == [2.0, 1.5, 1.6, 1.55, 1.45]
    assert [used for _, _, used, _ in stages] == [500, 3000, 400, 300, 0]
    labels = [label for label, *_ in stages]
    assert "basis 4" in labels[0] and "basis 8" in labels[1]
    # A level's samples when recorded (results.json before levels had them: none shown).
    assert "20 samples" in labels[0] and "samples" not in labels[1]
    assert "strength x10" in labels[2] and "penalties" not in labels[2]
    assert "penalties x10" in labels[3] and "strength x100" in labels[3]
    assert labels[-1] == "final J"
    plots.plot_convergence(dataclasses.replace(
        result, lift=dataclasses.replace(result.lift, run=rich)), tmp_path / "convergence.png")
    assert_valid_png(tmp_path / "convergence.png")


def test_stick_figures_at_eight_instants_first_and_last_included() -> None:
    assert list(sagittal.stick_instants(301)) == [0, 43, 86, 129, 171, 214, 257, 300]
    assert list(sagittal.stick_instants(3)) == [0, 1, 2]
    assert sagittal.STICK_INSTANTS == 8
