"""The command line, run as a subprocess (`python -m liftmj ...`) in a temporary folder.

The GA budget is tiny (3 generations of 8) so every lift takes a few seconds; one result
folder with plots and (small) video is written once per module and shared. Independent
subprocesses (bad inputs, verify, model) are started together; the remaining bad-input
classes and --help go through `cli.main` in this process, to keep the file fast.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import os
import re
import shutil
import subprocess
import sys
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path

import mujoco
import numpy as np
import pytest

from liftmj.body.posture import fit_sample_postures
from liftmj.cli.prompts import QUESTIONS
from liftmj.io.results import TIMESERIES_COLUMNS
from liftmj.task import JOINTS, Load, Niosh, Subject, Task

BUDGET = ("--generations", "3", "--population", "8", "--polish-evaluations", "0")
FAST = (*BUDGET, "--no-video", "--no-plots")
PLOTS = ("angles", "moments", "mur", "work", "energy", "load_path", "balance", "convergence")
RESULT_FILES = {"results.json", "timeseries.csv", "trajectory.npz", "model.xml", "model.osim",
                "motion.mot", "moments.sto"}
VIDEO_FILES = {"lift.mp4", "stroboscope.png"}
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
TIMEOUT_S = 180


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["MUJOCO_GL"] = "egl"
    env["MPLBACKEND"] = "Agg"
    env.pop("LIFTMJ_DEBUG", None)
    return env


@dataclasses.dataclass(frozen=True)
class Spec:
    """One command-line run: arguments, working folder, files to put there, stdin."""

    args: tuple[str, ...]
    cwd: Path
    files: Mapping[str, str] = dataclasses.field(default_factory=dict)
    stdin: str | None = None


def _prepare(spec: Spec) -> None:
    spec.cwd.mkdir(parents=True, exist_ok=True)
    for name, text in spec.files.items():
        path = spec.cwd / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")


def run_cli(*args: str, cwd: Path, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    """Run `python -m liftmj ARGS` in cwd and wait for it."""
    return subprocess.run([sys.executable, "-m", "liftmj", *args], cwd=cwd, env=_env(),
                          input=stdin, capture_output=True, text=True, timeout=TIMEOUT_S,
                          check=False)


def run_many(specs: Mapping[str, Spec], *, at_once: int = 4
             ) -> dict[str, subprocess.CompletedProcess[str]]:
    """Run independent command lines concurrently (at most `at_once` at a time)."""
    pending = list(specs.items())
    running: list[tuple[str, Spec, subprocess.Popen[str]]] = []
    done: dict[str, subprocess.CompletedProcess[str]] = {}

    def start(name: str, spec: Spec) -> None:
        _prepare(spec)
        proc = subprocess.Popen([sys.executable, "-m", "liftmj", *spec.args], cwd=spec.cwd,
                                env=_env(), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        running.append((name, spec, proc))

    while pending or running:
        while pending and len(running) < at_once:
            start(*pending.pop(0))
        name, spec, proc = running.pop(0)
        out, err = proc.communicate(spec.stdin or "", timeout=TIMEOUT_S)
        done[name] = subprocess.CompletedProcess(proc.args, proc.returncode, out, err)
    return done


def _tree(folder: Path) -> set[str]:
    """Every file and folder under `folder`, as relative POSIX paths (hidden ones too)."""
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*")}


def _one_error_line(proc: subprocess.CompletedProcess[str]) -> str:
    """The single stderr line of a usage error (asserting its form)."""
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("liftmj: error: "), lines[0]
    return lines[0]


# --------------------------------------------------------------------------------------------
# The shared result: `liftmj lift` with nothing but a small budget (and a small video).


@pytest.fixture(scope="module")
def sample_run(tmp_path_factory: pytest.TempPathFactory
               ) -> tuple[Path, subprocess.CompletedProcess[str]]:
    """`liftmj lift --generations 3 --population 8` (small video) in an empty folder."""
    cwd = tmp_path_factory.mktemp("sample")
    proc = run_cli("lift", *BUDGET, "--size", "320x180", "--fps", "10", cwd=cwd)
    assert proc.returncode == 0, proc.stderr
    return cwd, proc


@pytest.fixture(scope="module")
def sample_dir(sample_run: tuple[Path, subprocess.CompletedProcess[str]]) -> Path:
    return sample_run[0] / "renders" / "sample"


@pytest.fixture(scope="module")
def sample_data(sample_dir: Path) -> dict:
    return json.loads((sample_dir / "results.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def egl(sample_data: dict) -> dict:
    """The render section of the shared result; skips when no OpenGL backend worked."""
    section = sample_data.get("render", {})
    if not section.get("rendered"):
        pytest.skip(f"no offscreen rendering here: {section.get('reason')}")
    return section


def test_default_lift_writes_everything_to_renders_sample(sample_run, sample_dir) -> None:
    cwd, _ = sample_run
    expected = RESULT_FILES | {f"{p}.png" for p in PLOTS}
    assert expected <= set(os.listdir(sample_dir))
    for plot in PLOTS:
        assert (sample_dir / f"{plot}.png").read_bytes()[:8] == PNG_MAGIC, plot
    # Nothing outside the output folder, no temporary (.partial / .old) folders left.
    assert set(os.listdir(cwd)) == {"renders"}
    assert set(os.listdir(cwd / "renders")) == {"sample"}


def test_default_lift_prints_the_summary_and_where_the_files_are(sample_run) -> None:
    _, proc = sample_run
    out = proc.stdout
    assert re.match(r"verdict: (safe|UNSAFE|INDETERMINATE): ", out), out  # the headline first
    assert re.search(r"^optimiser: J = \S+", out, re.M), out  # the optimiser's line comes last
    assert out.index("verification:") < out.index("optimiser:")
    assert out.lower().index("feasible") < out.index("verification:")  # feasibility first
    assert re.search(r"^joint\s+peak \|M\| N·m\s+peak MUR\s+at s\s+strength\s+held", out,
                     re.M), out
    for joint in JOINTS:
        assert re.search(rf"^{joint}\s+-?\d", out, re.M), joint
    assert "energy change" in out
    assert "verification: passed" in out
    assert "; 3 generations" in out
    assert out.rstrip().splitlines()[-1] == "outputs: renders/sample/"


def test_default_lift_result_files_are_consistent(sample_dir, sample_data) -> None:
    assert sample_data["task"] == Task.sample().to_dict()
    settings = sample_data["optimizer"]["settings"]
    assert (settings["generations"], settings["population"]) == (3, 8)
    assert sample_data["optimizer"]["generations"] == 3
    assert sample_data["verification"]["passed"] is True
    assert set(sample_data["joints"]) == set(JOINTS)

    # The documented columns come first (assess.py appends its own, e.g. lowback_*).
    header = (sample_dir / "timeseries.csv").read_text(encoding="utf-8").splitlines()[0]
    assert tuple(header.split(","))[: len(TIMESERIES_COLUMNS)] == TIMESERIES_COLUMNS

    npz = np.load(sample_dir / "trajectory.npz")
    assert {"time", "qpos", "qvel", "qacc", "qfrc_inverse", "joint_names", "genes",
            "coefficients", "replay_discrete_time", "replay_discrete_qpos"} <= set(npz.files)
    model = mujoco.MjModel.from_xml_path(str(sample_dir / "model.xml"))
    assert model.nq == npz["qpos"].shape[1] == len(JOINTS)


def test_default_lift_with_video(sample_dir, egl) -> None:
    assert set(os.listdir(sample_dir)) >= VIDEO_FILES
    assert (sample_dir / "stroboscope.png").read_bytes()[:8] == PNG_MAGIC
    mp4 = (sample_dir / "lift.mp4").read_bytes()
    assert len(mp4) > 1000 and mp4[4:8] == b"ftyp"
    assert egl["frames"] == 16  # 1.5 s at 10 frames/s: t = 0, 0.1, ..., 1.5


def test_result_folder_permissions_follow_the_umask(sample_dir) -> None:
    umask = os.umask(0)
    os.umask(umask)
    assert sample_dir.stat().st_mode & 0o777 == 0o777 & ~umask


# --------------------------------------------------------------------------------------------
# Inputs: case file + flags, and the nine interactive questions.


def test_flags_override_the_case_file(tmp_path: Path) -> None:
    case = Task.sample().replace(
        subject=Subject(mass_kg=70.0, stature_m=1.80, age_years=40.0, gender="female"),
        load=Load(mass_kg=10.0, depth_m=0.4, height_m=0.25),
        duration_s=2.0, strength="static", niosh=Niosh(coupling="good"),
    )
    (tmp_path / "f.toml").write_text(case.to_toml(), encoding="utf-8")
    proc = run_cli("lift", "--case", "f.toml", "--mass", "80", *FAST, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    # With inputs the default output folder is renders/lift; nothing else is written.
    assert set(os.listdir(tmp_path)) == {"f.toml", "renders"}
    assert set(os.listdir(tmp_path / "renders")) == {"lift"}
    out = tmp_path / "renders" / "lift"
    assert set(os.listdir(out)) >= RESULT_FILES
    assert not any(name.endswith((".png", ".mp4")) for name in os.listdir(out))
    task = json.loads((out / "results.json").read_text(encoding="utf-8"))["task"]
    expected = case.replace(subject=dataclasses.replace(case.subject, mass_kg=80.0))
    # This 1.80 m woman's 0.40 x 0.25 m box does not fit the sample's postures: the start
    # posture is moved to the nearest valid one, and stderr says so.
    fitted, notes = fit_sample_postures(expected)
    assert notes and fitted != expected
    assert task == fitted.to_dict()
    assert all(note in proc.stderr for note in notes)
    assert proc.stdout.rstrip().endswith("outputs: renders/lift/")


def test_strength_form_flag_sets_the_task() -> None:
    from liftmj.cli.commands import task_from_args
    from liftmj.cli.parser import build_parser

    args = build_parser().parse_args(["lift", "--strength-form", "paper-quadratic"])
    assert task_from_args(args).strength_form == "paper-quadratic"
    assert task_from_args(build_parser().parse_args(["lift"])).strength_form == "anderson"


def test_model_flags_set_the_task() -> None:
    from liftmj.cli.commands import task_from_args
    from liftmj.cli.parser import build_parser

    args = build_parser().parse_args(["lift", "--lumbar", "--balance", "com", "--anthropometry",
                                      "de-leva", "--start", "54.6", "2.4", "19.7", "150", "43.6",
                                      "142.5"])
    task = task_from_args(args)
    assert task.lumbar and task.balance == "com" and task.anthropometry == "de-leva"
    assert task.start_deg == (54.6, 2.4, 19.7, 150.0, 43.6, 142.5)
    assert task.end_deg[3] == 180.0  # five sample angles given to the lumbar model
    default = task_from_args(build_parser().parse_args(["lift"]))
    assert not default.lumbar and default.balance == "cop"


def test_interactive_answers_from_a_pipe(tmp_path: Path) -> None:
    answers = [
        "72",                   # mass
        "",                     # height: default 1.65
        "8",                    # load
        "",                     # age: the default 25
        "Female",               # gender (case-insensitive)
        "2",                    # duration
        "",                     # start: default
        "[90, 175, 180, 35, 150]",  # end, with brackets and commas
        "",                     # strength: default dynamic
    ]
    proc = run_cli("lift", "--interactive", *FAST, "--out", "answers/run1", cwd=tmp_path,
                   stdin="\n".join(answers) + "\n")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    prompts = [q for _, q, *_ in QUESTIONS]
    assert {q: out.count(q + " (default ") for q in prompts} == {q: 1 for q in prompts}
    positions = [out.index(q) for q in prompts]
    assert positions == sorted(positions), "questions out of the paper's order"
    assert "(default 65)" in out and "(default 54.6 2.4 19.7 43.6 142.5)" in out
    assert set(os.listdir(tmp_path)) == {"answers"}
    task = json.loads((tmp_path / "answers/run1/results.json").read_text("utf-8"))["task"]
    sample = Task.sample()
    expected = sample.replace(
        subject=Subject(mass_kg=72.0, stature_m=1.65, age_years=25.0, gender="female"),
        load=Load(mass_kg=8.0), duration_s=2.0, end_deg=(90, 175, 180, 35, 150),
    )
    # The sample's start posture is kept if this body and box fit it, else moved (and said).
    fitted, notes = fit_sample_postures(expected)
    assert task == fitted.to_dict()
    assert all(note in proc.stderr for note in notes)


def test_interactive_piped_invalid_answer_stops_at_its_line(tmp_path: Path) -> None:
    proc = run_cli("lift", "--interactive", *FAST, "--out", "a", cwd=tmp_path,
                   stdin="72\n\n8\n10\n\n")
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1
    assert re.search(r"answer on input line 4 to 'Enter the age of the person \[years\]': "
                     r"subject\.age_years = 10(\.0)? is invalid", proc.stderr), proc.stderr
    assert not (tmp_path / "a").exists()


# --------------------------------------------------------------------------------------------
# Bad input: exit status 2, one line naming the field and the value, nothing written.

CASE_UNKNOWN_KEY = "[subject]\nmas_kg = 70.0\n"
LIFT = ("lift", *FAST)

# name -> (arguments, files in the folder, stdin, substrings the error line must contain)
BAD_INPUTS: dict[str, tuple[tuple[str, ...], dict[str, str], str | None, tuple[str, ...]]] = {
    "mass-not-a-number": ((*LIFT, "--mass", "abc"), {}, None, ("--mass", "'abc'")),
    "mass-negative": ((*LIFT, "--mass", "-5"), {}, None, ("subject.mass_kg = -5", "kg")),
    "mass-nan": ((*LIFT, "--mass", "nan"), {}, None, ("subject.mass_kg = nan",)),
    "height-3m": ((*LIFT, "--height", "3"), {}, None, ("subject.stature_m = 3", " m")),
    "age-10": ((*LIFT, "--age", "10"), {}, None, ("subject.age_years = 10", "years")),
    "gender": ((*LIFT, "--gender", "robot"), {}, None,
               ("subject.gender = 'robot'", "male, female")),
    "strength": ((*LIFT, "--strength", "strong"), {}, None,
                 ("strength = 'strong'", "dynamic, static")),
    "strength-form": ((*LIFT, "--strength-form", "cubic"), {}, None,
                      ("strength_form = 'cubic'", "anderson, paper-quadratic")),
    "objective": ((*LIFT, "--objective", "speed"), {}, None,
                  ("objective = 'speed'", "mur, moment")),
    "coupling": ((*LIFT, "--coupling", "tight"), {}, None,
                 ("niosh.coupling = 'tight'", "good, fair, poor")),
    "load-negative": ((*LIFT, "--load", "-1"), {}, None, ("load.mass_kg = -1", "kg")),
    "box-zero": ((*LIFT, "--box", "0", "0.2"), {}, None, ("load.depth_m = 0", " m")),
    "samples": ((*LIFT, "--samples", "2"), {}, None, ("samples = 2",)),
    "frequency-zero": ((*LIFT, "--frequency", "0"), {}, None, ("niosh.frequency_per_min = 0",)),
    "three-angles": ((*LIFT, "--start", "1", "2", "3"), {}, None, ("start_deg", "expected 5")),
    "start-outside-range": ((*LIFT, "--start", "0", "5", "15", "40", "145"), {}, None,
                            ("start_deg[ankle] = 0", "[40, 140] deg")),
    "end-outside-range": ((*LIFT, "--end", "90", "180", "180", "10", "200"), {}, None,
                          ("end_deg[elbow] = 200", "[30, 180] deg")),
    "duration-zero": ((*LIFT, "--duration", "0"), {}, None, ("duration_s = 0", " s")),
    "duration-negative": ((*LIFT, "--duration", "-1"), {}, None, ("duration_s = -1",)),
    "case-missing": ((*LIFT, "--case", "missing.toml"), {}, None,
                     ("case file", "'missing.toml'")),
    "case-unknown-key": ((*LIFT, "--case", "f.toml"), {"f.toml": CASE_UNKNOWN_KEY}, None,
                         ("'subject.mas_kg'", "did you mean 'subject.mass_kg'")),
    "case-not-toml": ((*LIFT, "--case", "f.toml"), {"f.toml": "mass = \n"}, None,
                      ("'f.toml'", "not valid TOML")),
    "size-no-x": ((*LIFT, "--size", "1280"), {}, None, ("--size", "size = 1280", "WIDTHxHEIGHT")),
    "size-words": ((*LIFT, "--size", "wide"), {}, None, ("--size", "size = wide")),
    "size-too-small": ((*LIFT, "--size", "10x10"), {}, None, ("size = 10x10",)),
    "fps-zero": ((*LIFT, "--fps", "0"), {}, None, ("--fps", "'0'")),
    "fps-too-high": ((*LIFT, "--fps", "1000"), {}, None, ("fps = 1000",)),
    "generations-zero": ((*LIFT, "--generations", "0"), {}, None, ("--generations", "'0'")),
    "unknown-flag": ((*LIFT, "--weight", "70"), {}, None, ("--weight",)),
    "interactive-input-ends": ((*LIFT, "--interactive"), {}, "70\n1.8\n", ("input ended",)),
    "interactive-no-input": ((*LIFT, "--interactive"), {}, "",
                             ("Enter the mass of the person [kg]", "input ended")),
    "model-mass": (("model", "--mass", "-5", "--out", "m.xml"), {}, None,
                   ("subject.mass_kg = -5",)),
    "model-out-not-xml": (("model", "--out", "m.txt"), {}, None, ("--out = 'm.txt'", ".xml")),
    "verify-missing-folder": (("verify", "nodir"), {}, None, ("'nodir'",)),
    "render-missing-folder": (("render", "nodir"), {}, None, ("'nodir'",)),
    "render-fps-zero": (("render", "res", "--fps", "0"), {}, None, ("--fps", "'0'")),
    "no-command": ((), {}, None, ("a command is needed: lift, batch, verify, render",)),
    "figure-format": ((*LIFT, "--figure-format", "gif"), {}, None,
                      ("figure_format = 'gif'", "png, svg, pdf")),
    "basis-unknown": ((*LIFT, "--basis", "spline"), {}, None,
                      ("basis = 'spline'", "poly, bspline")),
    "bspline-too-few-samples": ((*LIFT, "--basis", "bspline", "--basis-size", "30"), {}, None,
                                ("samples = 60", "at least 66", "basis_size")),
    "bspline-samples-flag-too-few": ((*LIFT, "--basis", "bspline", "--basis-size", "8",
                                      "--samples", "21"), {}, None,
                                     ("samples = 21", "at least 22")),
    "bspline-size-too-big": ((*LIFT, "--basis", "bspline", "--basis-size", "101",
                              "--samples", "1000"), {}, None,
                             ("basis_size = 101", "[1, 100]", "bspline")),
    "poly-size-too-big": ((*LIFT, "--basis-size", "13"), {}, None,
                          ("basis_size = 13", "[1, 12]", "poly")),
}
# These run as real subprocesses (one of each kind of failure: argparse, validation, case
# file, stdin, result folder); the rest go through `cli.main` in this process, the same code
# path without the interpreter start-up, to keep the file fast.
SUBPROCESS = ("mass-not-a-number", "mass-negative", "three-angles", "case-unknown-key",
              "size-no-x", "fps-zero", "interactive-input-ends", "interactive-no-input",
              "verify-missing-folder", "model-mass", "no-command")
IN_PROCESS = tuple(n for n in BAD_INPUTS if n not in SUBPROCESS)


def _commands() -> tuple[str, ...]:
    from liftmj.cli.parser import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return tuple(sub.choices)


COMMANDS = _commands()

# These finish their own assertions separately (xfail) or need longer runs.
EXTRA_RUNS: dict[str, tuple[tuple[str, ...], str | None]] = {
    "debug-first": (("--debug", "lift", *FAST, "--mass", "-5"), None),
    "debug-after-command": (("lift", *FAST, "--mass", "-5", "--debug"), None),
    "size-odd": (("lift", *BUDGET, "--no-plots", "--size", "321x181", "--fps", "5",
                  "--out", "odd"), None),
    "version": (("--version",), None),
    "bspline": (("lift", *FAST, "--basis", "bspline", "--basis-size", "6", "--out", "bs"), None),
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory
         ) -> dict[str, tuple[Path, subprocess.CompletedProcess[str]]]:
    """Every run of SUBPROCESS and EXTRA_RUNS, each in its own empty folder."""
    root = tmp_path_factory.mktemp("runs")
    specs = {name: Spec(BAD_INPUTS[name][0], root / name, *BAD_INPUTS[name][1:3])
             for name in SUBPROCESS}
    specs |= {name: Spec(args, root / name, {}, stdin)
              for name, (args, stdin) in EXTRA_RUNS.items()}
    procs = run_many(specs)
    return {name: (specs[name].cwd, proc) for name, proc in procs.items()}


def _check_bad_input(name: str, cwd: Path, proc: subprocess.CompletedProcess[str]) -> None:
    _, files, _, needles = BAD_INPUTS[name]
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    line = _one_error_line(proc)
    for needle in needles:
        assert needle in line, (needle, line)
    assert _tree(cwd) == set(files), "a bad input wrote something"
    if not name.startswith("interactive"):
        assert proc.stdout == ""


@pytest.mark.parametrize("name", SUBPROCESS)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(runs, name: str) -> None:
    _check_bad_input(name, *runs[name])


@pytest.mark.parametrize("name", IN_PROCESS)
def test_bad_input_in_process(name: str, tmp_path: Path, monkeypatch, capsys) -> None:
    from liftmj.cli import commands as cli

    args, files, stdin, _ = BAD_INPUTS[name]
    assert stdin is None
    _prepare(Spec(args, tmp_path, files))
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MUJOCO_GL", "egl")
    status = cli.main(list(args))
    captured = capsys.readouterr()
    _check_bad_input(name, tmp_path,
                     subprocess.CompletedProcess(args, status, captured.out, captured.err))


def test_figure_format_pdf_writes_every_plot_as_pdf(tmp_path: Path) -> None:
    from liftmj.cli import commands as cli
    from liftmj.views import plots

    out = tmp_path / "res"
    assert cli.main(["lift", *BUDGET, "--no-video", "--quiet", "--figure-format", "PDF",
                     "--out", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert {f"{name}.pdf" for name in plots.PLOTS} <= names
    assert not [n for n in names if n.endswith(".png")]
    assert all((out / f"{name}.pdf").read_bytes().startswith(b"%PDF-") for name in plots.PLOTS)


def test_wrong_number_of_angles_names_the_values(runs) -> None:
    line = _one_error_line(runs["three-angles"][1])
    assert re.search(r"1(\.0)?\D+2(\.0)?\D+3", line), line


def test_odd_video_size_is_a_usage_error(runs) -> None:
    cwd, proc = runs["size-odd"]
    assert proc.returncode == 2, proc.stderr
    line = _one_error_line(proc)
    assert "321" in line and "size" in line
    assert _tree(cwd) == set()


def test_debug_shows_a_traceback_for_a_bad_input(runs) -> None:
    cwd, proc = runs["debug-first"]
    assert proc.returncode != 0
    assert "Traceback (most recent call last)" in proc.stderr
    assert "subject.mass_kg = -5" in proc.stderr
    assert _tree(cwd) == set()


def test_debug_after_the_command(runs) -> None:
    _, proc = runs["debug-after-command"]
    assert "subject.mass_kg = -5" in proc.stderr, proc.stderr


def test_version(runs) -> None:
    _, proc = runs["version"]
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"liftmj {metadata.version('liftmj')}"


def test_bspline_lift_is_solved_coarse_to_fine_and_saved_as_a_spline(runs) -> None:
    cwd, proc = runs["bspline"]
    assert proc.returncode == 0, proc.stderr
    assert "verification: passed" in proc.stdout
    assert ("(coarse to fine: GA at basis 3 on 20 samples, then least squares at basis 6 on "
            "60 samples)" in proc.stdout)
    out = cwd / "bs"
    assert set(os.listdir(cwd)) == {"bs"}
    assert set(os.listdir(out)) == RESULT_FILES | {".liftmj-output"}
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    expected = Task.sample().replace(basis="bspline", basis_size=6)
    assert data["task"] == expected.to_dict()
    assert data["verification"]["passed"] is True
    # Levels 3 (the GA's, 15 genes) then 6; the last is the result.
    assert [level["basis_size"] for level in data["optimizer"]["levels"]] == [3, 6]
    assert data["optimizer"]["levels"][-1]["J"] == pytest.approx(data["J"], rel=1e-12)
    npz = np.load(out / "trajectory.npz")
    assert npz["genes"].shape == (5 * 6,)
    assert npz["coefficients"].shape == (len(JOINTS), 0)
    assert npz["spline_control"].shape == (len(JOINTS), 6 + 6)
    assert npz["spline_knots"].shape == (6 + 6 + 4,)


def test_console_script_version(tmp_path: Path) -> None:
    exe = shutil.which("liftmj") or str(Path(sys.executable).with_name("liftmj"))
    if not Path(exe).exists():
        pytest.skip("the liftmj console script is not installed next to this Python")
    proc = subprocess.run([exe, "--version"], cwd=tmp_path, env=_env(), capture_output=True,
                          text=True, timeout=TIMEOUT_S, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"liftmj {metadata.version('liftmj')}"


# The units each command's option help must mention (as whole words).
HELP_UNITS: dict[str, tuple[str, ...]] = {
    "top": ("lift", "batch", "verify", "render", "model"),
    "lift": ("kg", "m", "s", "degrees", "pixels", "frames per second", "lifts/min", "h"),
    "model": ("kg", "m"),
    "batch": ("pixels", "frames per second"),
    "render": ("pixels", "frames per second"),
    "verify": ("DIR",),
}


def test_the_commands_of_the_brief_exist() -> None:
    assert {"lift", "batch", "verify", "render", "model"} <= set(COMMANDS)


@pytest.mark.parametrize("command", ["top", *COMMANDS])
def test_help_mentions_units(command: str, capsys) -> None:
    """Each command's --help works; the ones with physical options name their units.

    In process (argparse prints the help and exits 0), to keep the file fast.
    """
    from liftmj.cli import commands as cli

    with pytest.raises(SystemExit) as exit_info:
        cli.main(["--help"] if command == "top" else [command, "--help"])
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: liftmj")
    text = " ".join(out.split())  # argparse wraps lines
    for unit in HELP_UNITS.get(command, ()):
        assert re.search(rf"(?<![\w/]){re.escape(unit)}(?![\w/])", text), (command, unit)


def _help(command: str, capsys) -> str:
    from liftmj.cli import commands as cli

    with pytest.raises(SystemExit):
        cli.main([command, "--help"])
    return " ".join(capsys.readouterr().out.split())


def test_help_shows_the_defaults_and_describes_positionals(capsys) -> None:
    """The defaults are the sample's and the GA's own (read here from the library)."""
    from liftmj.optimise.ga import GAConfig
    from liftmj.task import Task

    sample, ga = Task.sample(), GAConfig.default()
    text = _help("lift", capsys)
    for flag, default in (("--mass KG", f"{sample.subject.mass_kg:g}"),
                          ("--height M", f"{sample.subject.stature_m:g}"),
                          ("--load KG", f"{sample.load.mass_kg:g}"),
                          ("--duration S", f"{sample.duration_s:g}"),
                          ("--samples K", f"{sample.samples}"),
                          ("--generations N", f"{ga.generations}"),
                          ("--population N", f"{ga.population}"), ("--fps FPS", "30")):
        assert re.search(rf"{re.escape(flag)} [^-]*\(default {re.escape(default)}", text), flag
    assert "--box DEPTH HEIGHT" in text and "A K H S E" in text
    assert "PLAN.toml the plan" in _help("batch", capsys)
    assert "examples/small_plan.toml" in _help("batch", capsys)
    assert "DIR a result folder" in _help("verify", capsys)
    compare = _help("compare", capsys)
    assert "MEASURED result folder" in compare and "PREDICTED result folder" in compare


def test_model_help_offers_only_the_body(capsys) -> None:
    text = _help("model", capsys)
    assert "--mass" in text and "--box" in text and "--lumbar" in text
    for flag in ("--duration", "--start", "--objective", "--samples", "--frequency",
                 "--strength", "--generations", "--video"):
        assert flag not in text, flag


def test_measure_help_hides_what_the_recording_gives(capsys) -> None:
    text = _help("measure", capsys)
    for flag in ("--duration", "--start", "--end", "--samples"):
        assert flag not in text, flag
    assert "--mass" in text and "--segments" in text


def test_the_parser_stays_light() -> None:
    """--help, --version and usage errors need no scipy or MuJoCo (a fresh process)."""
    code = ("import sys; from liftmj.cli import commands; commands.build_parser(); "
            "print(sorted(m for m in ('scipy', 'mujoco') if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, check=True)
    assert proc.stdout.strip() == "[]", proc.stdout


def test_the_parser_refuses_the_plans_the_library_refuses() -> None:
    from liftmj.batch import plan
    from liftmj.cli import parser

    assert parser.MAX_CASES == plan.MAX_CASES  # kept apart so that parsing stays light


def test_top_level_help_is_for_users(capsys) -> None:
    from liftmj.cli import commands as cli

    with pytest.raises(SystemExit):
        cli.main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "whether the lift is safe" in text and "argument parsing" not in text


def test_a_parser_error_names_the_command_once(capsys) -> None:
    from liftmj.cli import commands as cli

    assert cli.main(["lift", "--box", "0.3"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("liftmj: error: argument --box: expected 2 arguments"), err
    assert err.count("liftmj lift") == 1 and err.endswith("(see liftmj lift --help)"), err


# --------------------------------------------------------------------------------------------
# model, verify, render.


def test_model_writes_a_loadable_model_with_the_masses(tmp_path: Path) -> None:
    specs = {
        "m80": Spec(("model", "--mass", "80", "--out", "m.xml"), tmp_path / "a"),
        "m80-load12": Spec(("model", "--mass", "80", "--load", "12", "--out", "sub/dir/m.xml"),
                           tmp_path / "b"),
    }
    procs = run_many(specs)
    for name, expected_total, expected_load, rel in (("m80", 85.0, 5.0, "m.xml"),
                                                     ("m80-load12", 92.0, 12.0, "sub/dir/m.xml")):
        proc, cwd = procs[name], specs[name].cwd
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.strip() == f"wrote {rel}"
        assert {p for p in _tree(cwd) if not (cwd / p).is_dir()} == {rel}
        model = mujoco.MjModel.from_xml_path(str(cwd / rel))
        assert model.body_mass.sum() == pytest.approx(expected_total, rel=1e-9)
        assert model.body("load").mass[0] == pytest.approx(expected_load, rel=1e-12)


def _scale_forearm_mass(folder: Path, factor: float) -> None:
    path = folder / "model.xml"
    text = path.read_text(encoding="utf-8")
    body = text.index('<body name="forearm"')
    start = text.index('mass="', body) + len('mass="')
    end = text.index('"', start)
    value = float(text[start:end])
    path.write_text(text[:start] + repr(value * factor) + text[end:], encoding="utf-8")


def _set_elbow_gear(folder: Path, gear: float) -> None:
    path = folder / "model.xml"
    text = path.read_text(encoding="utf-8")
    old = '<general name="elbow" joint="elbow" />'
    assert old in text
    path.write_text(text.replace(old, f'<general name="elbow" joint="elbow" gear="{gear}" />'),
                    encoding="utf-8")


@pytest.fixture(scope="module")
def verify_runs(sample_dir: Path, tmp_path_factory: pytest.TempPathFactory
                ) -> dict[str, tuple[Path, subprocess.CompletedProcess[str]]]:
    """`liftmj verify` on copies of the shared result: intact and tampered."""
    root = tmp_path_factory.mktemp("verify")
    for name in ("intact", "gear", "forearm"):
        shutil.copytree(sample_dir, root / name / "res")
    _set_elbow_gear(root / "gear" / "res", 1.1)      # the elbow motor 10% stronger
    _scale_forearm_mass(root / "forearm" / "res", 1.1)  # the forearm 10% heavier
    specs = {name: Spec(("verify", "res"), root / name) for name in ("intact", "gear", "forearm")}
    before = {name: _tree(spec.cwd) for name, spec in specs.items()}
    procs = run_many(specs)
    for name, spec in specs.items():
        assert _tree(spec.cwd) == before[name], "verify wrote into the folder"
    return {name: (specs[name].cwd, proc) for name, proc in procs.items()}


def test_verify_passes_on_a_written_result(verify_runs) -> None:
    _, proc = verify_runs["intact"]
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("verification: passed")
    for name in ("discrete", "continuous", "strength_limited"):
        assert re.search(rf"^  {name}\s", proc.stdout, re.M), name


def test_verify_fails_when_the_motor_gear_is_tampered(verify_runs) -> None:
    """model.xml's elbow motor gets gear 1.1: the replay's torques are 10% off."""
    _, proc = verify_runs["gear"]
    assert proc.returncode == 1, proc.stderr
    assert proc.stdout.startswith("verification: FAILED")


def test_verify_fails_when_the_forearm_mass_is_tampered(verify_runs) -> None:
    """model.xml's forearm inertial mass x1.1: the saved torques no longer match."""
    _, proc = verify_runs["forearm"]
    assert proc.returncode == 1, proc.stdout


def test_render_rerenders_a_result(sample_dir: Path, egl, tmp_path: Path) -> None:
    res = tmp_path / "res"
    shutil.copytree(sample_dir, res)
    for name in VIDEO_FILES:
        (res / name).unlink()
    before = _tree(tmp_path)
    proc = run_cli("render", "res", "--size", "160x90", "--fps", "5", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    # 1.5 s at 5 frames/s: t = 0, 0.2, ..., 1.4.
    assert proc.stdout.startswith("rendered 8 frames at "), proc.stdout
    assert "res/lift.mp4 and stroboscope.png" in proc.stdout
    assert _tree(tmp_path) == before | {f"res/{n}" for n in VIDEO_FILES}
    assert (res / "stroboscope.png").read_bytes()[:8] == PNG_MAGIC
    assert (res / "lift.mp4").read_bytes()[4:8] == b"ftyp"


def test_batch_names_invalid_cases_before_running(tmp_path: Path) -> None:
    (tmp_path / "p.toml").write_text(
        "[[cases]]\nname = 'ok'\n[[cases]]\nname = 'bad'\nsubject = { gender = 'robot' }\n",
        encoding="utf-8")
    proc = run_cli("batch", "p.toml", *FAST, "--out", "b", cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr  # a batch with a failed case exits 1
    first = proc.stderr.splitlines()[0]
    assert first == "liftmj: 1 of 2 cases have invalid values and become error rows:"
    assert "bad: subject.gender = 'robot' is invalid" in proc.stderr.splitlines()[1]
    with open(tmp_path / "b" / "summary.csv", newline="", encoding="utf-8") as f:
        rows = {r["case"]: r["status"] for r in csv.DictReader(f)}
    assert rows == {"ok": "ok", "bad": "error"}
