"""The command line's contract under hostile input and faults (issue 17).

Every run goes through the real command line (`python -m liftmj ...`, a subprocess in its
own folder) and is held to the contract: a failure is one line on stderr (exit 2 for bad
input, 1 for a failed run, 130/143 for SIGINT/SIGTERM), never a traceback; a user's files are
intact; nothing is written outside --out (no MUJOCO_LOG.TXT); no `.partial-*` / `.old-*`
leftovers; nothing takes 60 s. Independent runs go at most three at a time; one solved
result folder is shared by every verify/tamper case.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path

import numpy as np
import pytest

from liftmj.task import Task

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
TINY = ("--generations", "2", "--population", "8", "--polish-evaluations", "0")
FAST = (*TINY, "--no-video", "--no-plots", "--quiet")
LIMIT_S = 60.0
MARKER = ".liftmj-output"


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env.update(MUJOCO_GL="egl", MPLBACKEND="Agg")
    env.pop("LIFTMJ_DEBUG", None)
    env.update(extra)
    return env


@dataclasses.dataclass
class Run:
    """One command line: arguments, files to put in its folder, environment, stdin."""

    args: tuple[str, ...]
    files: Mapping[str, str | bytes] = dataclasses.field(default_factory=dict)
    env: Mapping[str, str] = dataclasses.field(default_factory=dict)
    stdin: str | None = None
    cwd: Path | None = None
    prepare: Callable[[Path], None] | None = None


@dataclasses.dataclass
class Done:
    cwd: Path
    code: int
    stdout: str
    stderr: str
    seconds: float
    before: dict[str, bytes]


def _tree(folder: Path) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*")}


def _files(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*")
            if p.is_file()}


def _setup(run: Run, cwd: Path) -> None:
    cwd.mkdir(parents=True, exist_ok=True)
    for name, content in run.files.items():
        path = cwd / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8")
    if run.prepare is not None:
        run.prepare(cwd)


def _default_sigint() -> None:
    # A shell starts a background job with SIGINT ignored, and a child inherits that (Python
    # then leaves it ignored, as a program should): the signal tests would see it ignored
    # whenever pytest itself runs in the background. Each run starts as a foreground one.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _popen(run: Run, cwd: Path) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "liftmj", *run.args], cwd=cwd,
                            env=_env(**run.env), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)


def run_all(runs: Mapping[str, Run], root: Path, *, at_once: int = 3) -> dict[str, Done]:
    """Run independent command lines, at most `at_once` at a time, each in its folder."""
    pending = list(runs.items())
    active: list[tuple[str, Path, dict[str, bytes], float, subprocess.Popen[str]]] = []
    done: dict[str, Done] = {}
    while pending or active:
        while pending and len(active) < at_once:
            name, run = pending.pop(0)
            cwd = run.cwd or root / name
            _setup(run, cwd)
            before = _files(cwd)
            proc = _popen(run, cwd)
            active.append((name, cwd, before, time.perf_counter(), proc))
        name, cwd, before, start, proc = active.pop(0)
        out, err = proc.communicate(runs[name].stdin or "", timeout=LIMIT_S * 2)
        done[name] = Done(cwd, proc.returncode, out, err, time.perf_counter() - start, before)
        # Nothing takes a minute (the time includes waiting for a core behind the others).
        assert done[name].seconds < LIMIT_S, (name, done[name].seconds)
    return done


def one_line(done: Done, code: int, *needles: str) -> str:
    """Assert a one-line failure with this exit status; returns the line."""
    assert done.code == code, (done.code, done.stdout, done.stderr)
    assert "Traceback" not in done.stderr and "Exception ignored" not in done.stderr, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("liftmj: "), lines[0]
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    assert done.seconds < LIMIT_S
    return lines[0]


def no_leftovers(folder: Path) -> None:
    assert not [p for p in _tree(folder) if ".partial-" in p or ".old-" in p], _tree(folder)
    assert not [p for p in _tree(folder) if p.endswith("MUJOCO_LOG.TXT")]


def _read_only(path: Path) -> bool:
    """Make a folder read-only, even for root (immutable); False if this system cannot."""
    path.mkdir(parents=True, exist_ok=True)
    path.chmod(0o555)
    if os.geteuid() != 0:
        return True
    done = subprocess.run(["chattr", "+i", str(path)], capture_output=True, check=False) \
        if shutil.which("chattr") else None
    return done is not None and done.returncode == 0


def _writable_again(path: Path) -> None:
    if shutil.which("chattr"):
        subprocess.run(["chattr", "-i", str(path)], capture_output=True, check=False)
    path.chmod(0o755)


# -- fake schedulers -----------------------------------------------------------------------------


@contextlib.contextmanager
def server(mode: str) -> Iterator[int]:
    """A local TCP server that is not a Dask scheduler: silent, garbage or HTTP."""
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(16)
    conns: list[socket.socket] = []
    stop = threading.Event()

    def serve() -> None:
        sock.settimeout(0.2)
        while not stop.is_set():
            try:
                conn, _ = sock.accept()
            except OSError:
                continue
            conns.append(conn)
            with contextlib.suppress(OSError):
                if mode == "garbage":
                    conn.sendall(b"\xff" * 4096)
                elif mode == "http":
                    conn.sendall(b"HTTP/1.1 200 OK\r\nContent-Length: 2\r\n\r\nok")

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield sock.getsockname()[1]
    finally:
        stop.set()
        thread.join()
        for c in conns:
            c.close()
        sock.close()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# -- inputs ---------------------------------------------------------------------------------------

SAMPLE = Task.sample()
CASE_VELOCITY = SAMPLE.to_toml().replace("start_velocity_deg_s = [\n    0.0,",
                                         "start_velocity_deg_s = [\n    1e300,")
CASE_ACCEL = SAMPLE.to_toml().replace("start_acceleration_deg_s2 = [\n    0.0,",
                                      "start_acceleration_deg_s2 = [\n    1e6,")
GARBAGE = bytes(range(256)) * 8
MILLION = "[grid]\n" + "\n".join(
    f'"{k}" = [{", ".join(str(v) for v in vals)}]' for k, vals in (
        ("subject.mass_kg", np.linspace(50, 100, 100).round(2)),
        ("load.mass_kg", np.linspace(0, 20, 100).round(2)),
        ("lift.duration_s", np.linspace(1, 5, 100).round(3)))) + "\n"
USER = {"notes.txt": "my notes\n"}
LIFT = ("lift", *FAST)


def _file_blocks(cwd: Path) -> None:
    (cwd / "blocker").write_text("a file\n")


def _folder_named_xml(cwd: Path) -> None:
    (cwd / "m.xml").mkdir()


def _case_folder(cwd: Path) -> None:
    (cwd / "casedir").mkdir()


BAD: dict[str, tuple[Run, tuple[str, ...]]] = {
    # 2: tracebacks before
    "seed-negative": (Run((*LIFT, "--seed", "-1")), ("seed = -1",)),
    "population-huge": (Run((*LIFT, "--population", "99999999999")),
                        ("population = 99999999999", "100000")),
    "case-is-a-folder": (Run((*LIFT, "--case", "casedir"), prepare=_case_folder),
                         ("casedir", "folder")),
    "coefficients-42": (Run((*LIFT, "--case", "c.toml"),
                            {"c.toml": "[strength]\ncoefficients = 42\n"}),
                        ("strength_coefficients = 42",)),
    "coefficients-not-toml": (Run((*LIFT, "--case", "c.toml"),
                                  {"c.toml": '[strength]\nform = "paper-quadratic"\n'
                                             'coefficients = "n.txt"\n',
                                   "n.txt": "not = toml = at all\n"}), ("n.txt", "TOML")),
    "coefficients-passwd": (Run((*LIFT, "--case", "c.toml"),
                                {"c.toml": '[strength]\ncoefficients = "/etc/passwd"\n'}),
                            ("/etc/passwd",)),
    "case-passwd": (Run((*LIFT, "--case", "/etc/passwd")), ("/etc/passwd", "TOML")),
    "out-too-long": (Run((*LIFT, "--out", "x" * 300)), ("--out", "at most")),
    "out-under-a-file": (Run((*LIFT, "--out", "blocker/sub"), prepare=_file_blocks),
                         ("--out", "blocker", "is a file")),
    "out-current-folder": (Run((*LIFT, "--out", "."), USER), ("--out = '.'", "--overwrite")),
    "model-out-folder": (Run(("model", "--out", "m.xml"), prepare=_folder_named_xml),
                         ("--out = 'm.xml'", "folder")),
    "mujoco-gl-bogus": (Run(LIFT, env={"MUJOCO_GL": "bogus"}), ("MUJOCO_GL = 'bogus'",)),
    "case-dev-zero": (Run((*LIFT, "--case", "/dev/zero")), ("/dev/zero", "MiB")),
    "samples-huge": (Run((*LIFT, "--samples", "100000")), ("samples = 100000", "10000")),
    "budget": (Run((*LIFT, "--samples", "10000", "--population", "20000")),
               ("population x (samples + 1)", "at most")),
    # 5: absurd inputs
    "start-velocity-1e300": (Run((*LIFT, "--case", "c.toml"), {"c.toml": CASE_VELOCITY}),
                             ("start_velocity_deg_s[ankle]", "7500", "limits.toml")),
    "start-acceleration-1e6": (Run((*LIFT, "--case", "c.toml"), {"c.toml": CASE_ACCEL}),
                               ("start_acceleration_deg_s2[ankle]", "200000")),
    "case-empty": (Run((*LIFT, "--case", "")), ("--case", "''")),
    "out-empty": (Run((*LIFT, "--out", "")), ("--out", "''")),
    "scheduler-empty": (Run(("batch", str(EXAMPLES / "small_plan.toml"), *FAST,
                             "--scheduler", "")), ("--scheduler", "''")),
    "batch-seed-negative": (Run(("batch", str(EXAMPLES / "small_plan.toml"), *FAST, "--seed",
                                 "-1", "--out", "b")), ("seed = -1",)),
    "case-binary": (Run((*LIFT, "--case", "g.toml"), {"g.toml": GARBAGE}),
                    ("g.toml", "not UTF-8")),
    "plan-binary": (Run(("batch", "g.toml", *FAST, "--out", "b"), {"g.toml": GARBAGE}),
                    ("g.toml", "not UTF-8")),
    "recording-binary": (Run(("measure", "g.csv", *FAST, "--out", "m"), {"g.csv": GARBAGE}),
                         ("g.csv", "not UTF-8")),
    "interactive-endless-line": (Run(("lift", "--interactive", *FAST), stdin="7" * 5000),
                                 ("at most 1000 characters",)),
    # 3: hangs
    "plan-million-cases": (Run(("batch", "p.toml", *FAST, "--out", "b"), {"p.toml": MILLION}),
                           ("1000000 cases", "--max-cases")),
    "plan-over-max-cases": (Run(("batch", str(EXAMPLES / "small_plan.toml"), *FAST,
                                 "--max-cases", "3", "--out", "b")), ("6 cases", "at most 3")),
    "scheduler-refused": (Run(("batch", str(EXAMPLES / "small_plan.toml"), *FAST,
                               "--scheduler", f"tcp://127.0.0.1:{_free_port()}", "--out",
                               "b")), ("scheduler", "refused")),
    "scheduler-not-an-address": (Run(("batch", str(EXAMPLES / "small_plan.toml"), *FAST,
                                      "--scheduler", "nonsense", "--out", "b")),
                                 ("scheduler = 'nonsense'",)),
    # 1: data loss
    "out-has-user-files": (Run((*LIFT, "--out", "d"), {"d/notes.txt": "mine\n"}),
                           ("--out = 'd'", "--overwrite", "notes.txt")),
    "out-is-a-file": (Run((*LIFT, "--out", "f.txt"), {"f.txt": "mine\n"}),
                      ("--out = 'f.txt'", "file")),
    "resume-into-user-folder": (Run(("batch", str(EXAMPLES / "small_plan.toml"), *FAST,
                                     "--resume", "--out", "o"),
                                    {"o/notes.txt": "mine\n", "o/summary.csv": "my table\n"}),
                                ("--out = 'o'", "--overwrite")),
    "model-over-a-user-file": (Run(("model", "--out", "m.xml"), {"m.xml": "<mine/>\n"}),
                               ("m.xml", "--overwrite")),
}


@pytest.fixture(scope="module")
def bad_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Done]:
    root = tmp_path_factory.mktemp("bad")
    runs = {name: run for name, (run, _) in BAD.items()}
    read_only = root / "ro-parent"
    if _read_only(read_only / "ro"):
        runs["out-read-only"] = Run((*LIFT, "--out", "ro/new"), cwd=read_only)
        runs["out-read-only-existing"] = Run((*LIFT, "--out", "ro"), cwd=read_only)
    with server("silent") as silent, server("garbage") as garbage, server("http") as http:
        plan = str(EXAMPLES / "small_plan.toml")
        for name, port in (("scheduler-silent", silent), ("scheduler-garbage", garbage),
                           ("scheduler-http", http)):
            runs[name] = Run(("batch", plan, *FAST, "--scheduler", f"tcp://127.0.0.1:{port}",
                              "--scheduler-timeout", "2", "--out", "b"))
        try:
            return run_all(runs, root)
        finally:
            _writable_again(read_only / "ro")


@pytest.mark.parametrize("name", BAD)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(bad_runs, name: str) -> None:
    done = bad_runs[name]
    one_line(done, 2, *BAD[name][1])
    assert done.stdout == "" or name.startswith("interactive")
    assert _files(done.cwd) == done.before, "a bad input changed or wrote a file"
    no_leftovers(done.cwd)


@pytest.mark.parametrize("name", ["scheduler-silent", "scheduler-garbage", "scheduler-http"])
def test_a_scheduler_that_is_not_one_is_refused_in_time(bad_runs, name: str) -> None:
    done = bad_runs[name]
    one_line(done, 2, "scheduler", "127.0.0.1")
    assert done.seconds < 15  # the 2 s timeout, plus start-up
    assert _files(done.cwd) == done.before


def test_a_read_only_folder_is_refused(bad_runs) -> None:
    if "out-read-only" not in bad_runs:
        pytest.skip("cannot make a read-only folder here")
    for name in ("out-read-only", "out-read-only-existing"):
        done = bad_runs[name]
        one_line(done, 2, "--out", "read-only")
        assert _tree(done.cwd) == {"ro"}


# -- runs that succeed -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def good_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Done]:
    root = tmp_path_factory.mktemp("good")
    runs = {
        "result": Run((*LIFT, "--out", "res")),
        "overwrite-keeps-user-files": Run((*LIFT, "--out", "d", "--overwrite"),
                                          {"d/notes.txt": "mine\n", "d/results.json": "mine\n"}),
        "current-folder-overwrite": Run((*LIFT, "--out", ".", "--overwrite"), USER),
        "warnings-captured": Run((*LIFT, "--case", "c.toml", "--out", "w"), {"c.toml": Task(
            duration_s=0.1, start_velocity_deg_s=(7500.0,) * 5, end_velocity_deg_s=(-7500.0,) * 5,
            start_acceleration_deg_s2=(2e5,) * 5, end_acceleration_deg_s2=(-2e5,) * 5).to_toml()}),
        "batch-two-workers": Run(("batch", "p.toml", *FAST, "--workers", "2", "--out", "b"),
                                 {"p.toml": "[grid]\n\"load.mass_kg\" = [5.0, 10.0]\n"}),
    }
    return run_all(runs, root)


def test_a_lift_writes_only_its_folder(good_runs) -> None:
    done = good_runs["result"]
    assert done.code == 0 and done.stderr == "", done.stderr
    assert _tree(done.cwd) >= {"res", f"res/{MARKER}", "res/results.json"}
    assert {p.split("/")[0] for p in _tree(done.cwd)} == {"res"}
    marker = json.loads((done.cwd / "res" / MARKER).read_text())
    assert marker["kind"] == "result" and "results.json" in marker["files"]


def test_overwrite_replaces_only_liftmj_files(good_runs) -> None:
    done = good_runs["overwrite-keeps-user-files"]
    assert done.code == 0, done.stderr
    assert (done.cwd / "d" / "notes.txt").read_text() == "mine\n"
    assert json.loads((done.cwd / "d" / "results.json").read_text())["J"] > 0  # replaced
    no_leftovers(done.cwd)
    here = good_runs["current-folder-overwrite"]
    assert here.code == 0, here.stderr
    assert (here.cwd / "notes.txt").read_text() == "my notes\n"
    assert (here.cwd / "results.json").is_file() and (here.cwd / MARKER).is_file()
    no_leftovers(here.cwd.parent)


def test_mujoco_warnings_go_into_results_json_and_nowhere_else(good_runs) -> None:
    done = good_runs["warnings-captured"]
    assert done.code == 0, done.stderr
    assert done.stderr == ""
    data = json.loads((done.cwd / "w" / "results.json").read_text())
    assert data["warnings"]["count"] >= 1
    assert any("MuJoCo" in m for m in data["warnings"]["messages"])
    assert {p.split("/")[0] for p in _tree(done.cwd)} == {"c.toml", "w"}


def test_a_batch_on_worker_processes_ends_without_shutdown_noise(good_runs) -> None:
    done = good_runs["batch-two-workers"]
    assert done.code == 0, done.stderr
    assert done.stderr == ""
    out = done.cwd / "b"
    assert {"summary.csv", "summary.json", MARKER} <= set(os.listdir(out))
    assert not (out / ".liftmj-lock").exists()
    no_leftovers(done.cwd)


# -- verify on tampered results --------------------------------------------------------------------


def _edit_json(key_path: tuple[str, ...], value: object) -> Callable[[Path], None]:
    def edit(folder: Path) -> None:
        data = json.loads((folder / "results.json").read_text())
        node = data
        for k in key_path[:-1]:
            node = node[k]
        node[key_path[-1]] = value(node[key_path[-1]]) if callable(value) else value
        (folder / "results.json").write_text(json.dumps(data, indent=2))
    return edit


def _edit_npz(change: Callable[[dict[str, np.ndarray]], None]) -> Callable[[Path], None]:
    def edit(folder: Path) -> None:
        arrays = dict(np.load(folder / "trajectory.npz"))
        change(arrays)
        np.savez(folder / "trajectory.npz", **arrays)  # type: ignore[arg-type]
    return edit


def _edit_cell(name: str, line: int, column: int, value: str) -> Callable[[Path], None]:
    def edit(folder: Path) -> None:
        lines = (folder / name).read_text().splitlines()
        sep = "," if name.endswith(".csv") else "\t"
        cells = lines[line].split(sep)
        cells[column] = value
        lines[line] = sep.join(cells)
        (folder / name).write_text("\n".join(lines) + "\n")
    return edit


def _set(name: str, content: str | bytes) -> Callable[[Path], None]:
    def edit(folder: Path) -> None:
        if isinstance(content, bytes):
            (folder / name).write_bytes(content)
        else:
            (folder / name).write_text(content)
    return edit


def _delete(name: str) -> Callable[[Path], None]:
    return lambda folder: (folder / name).unlink()


def _truncate(name: str) -> Callable[[Path], None]:
    return lambda folder: (folder / name).write_bytes((folder / name).read_bytes()[:2000])


def _genes(a: dict[str, np.ndarray]) -> None:
    a["genes"] = a["genes"] + 0.01


def _qfrc(a: dict[str, np.ndarray]) -> None:
    a["qfrc_inverse"][5, 1] += 3.0


def _replay(a: dict[str, np.ndarray]) -> None:
    a["replay_discrete_qpos"][10, 2] += 0.01


def _no_genes(a: dict[str, np.ndarray]) -> None:
    del a["genes"]


def _body_mass(folder: Path) -> None:
    text = (folder / "model.xml").read_text()
    (folder / "model.xml").write_text(text.replace('mass="', 'mass="1', 1))


def _no_section(folder: Path) -> None:
    data = json.loads((folder / "results.json").read_text())
    del data["niosh"]
    (folder / "results.json").write_text(json.dumps(data))


# name -> (tampering, file the one error line must name)
TAMPER: dict[str, tuple[Callable[[Path], None], str]] = {
    "timeseries-deleted": (_delete("timeseries.csv"), "timeseries.csv"),
    "timeseries-cell": (_edit_cell("timeseries.csv", 12, 20, "1.234"), "timeseries.csv"),
    "timeseries-nan": (_edit_cell("timeseries.csv", 12, 20, "nan"), "timeseries.csv"),
    "J": (_edit_json(("J",), 0.001), "results.json: J"),
    "subject-mass": (_edit_json(("task", "subject", "mass_kg"), 90.0), "results.json"),
    "load-mass": (_edit_json(("task", "load", "mass_kg"), 25.0), "results.json"),
    "peak-moment": (_edit_json(("joints", "hip", "peak_moment_Nm"), 1.0),
                    "joints.hip.peak_moment_Nm"),
    "safe": (_edit_json(("verdict", "joints", "hip", "strength"),
                        lambda v: "unsafe" if v != "unsafe" else "safe"),
             "verdict.joints.hip.strength"),
    "motion-mot": (_edit_cell("motion.mot", -3, 2, "12.5"), "motion.mot"),
    "moments-sto": (_edit_cell("moments.sto", -3, 2, "12.5"), "moments.sto"),
    "replay-qpos": (_edit_npz(_replay), "trajectory.npz: replay_discrete_qpos"),
    "genes": (_edit_npz(_genes), "results.json"),
    "qfrc-inverse": (_edit_npz(_qfrc), "trajectory.npz: qfrc_inverse"),
    "model-body-mass": (_body_mass, "model.xml"),
    "model-garbage": (_set("model.xml", GARBAGE), "model.xml"),
    "results-empty-table": (_set("results.json", "{}"), "results.json"),
    "results-list": (_set("results.json", "[]"), "results.json"),
    "results-no-section": (_no_section, "niosh"),
    "npz-truncated": (_truncate("trajectory.npz"), "trajectory.npz"),
    "npz-no-genes": (_edit_npz(_no_genes), "genes"),
    "plot-deleted": (_delete("angles.png"), "angles.png"),
}
# The same damage makes `render` refuse the folder as bad input (exit 2).
RENDER_DAMAGE = ("results-empty-table", "results-list", "results-no-section", "npz-truncated")


@pytest.fixture(scope="module")
def shared_result(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One solved result folder (plots, no video) shared by every verify case."""
    root = tmp_path_factory.mktemp("shared")
    done = run_all({"solve": Run(("lift", *TINY, "--no-video", "--quiet", "--out", "res"))},
                   root)["solve"]
    assert done.code == 0, done.stderr
    return done.cwd / "res"


@pytest.fixture(scope="module")
def verify_runs(shared_result: Path, tmp_path_factory: pytest.TempPathFactory
                ) -> dict[str, Done]:
    root = tmp_path_factory.mktemp("verify")
    runs: dict[str, Run] = {}
    for name, (tamper, _) in {"intact": (lambda f: None, ""), **TAMPER}.items():
        cwd = root / name
        shutil.copytree(shared_result, cwd / "res")
        tamper(cwd / "res")
        runs[name] = Run(("verify", "res"), cwd=cwd)
    for name in RENDER_DAMAGE:
        cwd = root / f"render-{name}"
        shutil.copytree(root / name, cwd)
        runs[f"render-{name}"] = Run(("render", "res", "--size", "64x48", "--fps", "5"),
                                     cwd=cwd)
    return run_all(runs, root)


def test_verify_passes_an_intact_result(verify_runs) -> None:
    done = verify_runs["intact"]
    assert done.code == 0, (done.stdout, done.stderr)
    assert done.stdout.startswith("verification: passed")
    assert "every number in results.json, timeseries.csv" in done.stdout
    assert _files(done.cwd) == done.before


@pytest.mark.parametrize("name", TAMPER)
def test_verify_fails_a_tampered_result_naming_the_file(verify_runs, name: str) -> None:
    done = verify_runs[name]
    line = one_line(done, 1, "verification FAILED", TAMPER[name][1])
    assert "passed" not in done.stdout
    assert _files(done.cwd) == done.before, "verify wrote into the folder"
    del line


@pytest.mark.parametrize("name", RENDER_DAMAGE)
def test_render_refuses_a_damaged_result(verify_runs, name: str) -> None:
    done = verify_runs[f"render-{name}"]
    one_line(done, 2, "res")
    assert _files(done.cwd) == done.before


# -- faults: signals, a killed worker, concurrent batches, stale locks, leftovers ------------------


def _wait_for(condition: Callable[[], bool], timeout: float = 40.0) -> bool:
    end = time.perf_counter() + timeout
    while time.perf_counter() < end:
        if condition():
            return True
        time.sleep(0.02)
    return False


def _partial(cwd: Path) -> bool:
    return any(".partial-" in p.name for p in cwd.iterdir())


def _signalled(cwd: Path, args: tuple[str, ...], signum: int, when: Callable[[], bool]
               ) -> tuple[int, str, float]:
    proc = _popen(Run(args), cwd)
    start = time.perf_counter()
    assert _wait_for(lambda: when() or proc.poll() is not None), "never reached the moment"
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=LIMIT_S)
    return proc.returncode, err, time.perf_counter() - start


def _children(pid: int) -> list[int]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        with contextlib.suppress(OSError, IndexError, ValueError):
            if int(stat.read_text().rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(stat.parent.name))
    return out


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_during_the_solve_leaves_nothing(tmp_path: Path, signum: int) -> None:
    (tmp_path / "user.txt").write_text("mine\n")
    # The GA searches a coarse grid (20 intervals) whatever --samples is: 40 × 400 solved
    # in 4.5 s here, about as long as the wait. 200 × 2000 runs the GA for about 20 s
    # (1435 generations before it stalled), far longer than the wait; the solve starts after
    # the imports (about 2 s). 400 samples keep population × samples within the smallest
    # machine's evaluation budget (`check_budget`).
    args = ("lift", "--generations", "2000", "--population", "200", "--samples", "400",
            "--no-video", "--no-plots", "--out", "res")
    proc = _popen(Run(args), tmp_path)
    time.sleep(5.0)
    assert proc.poll() is None
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=LIMIT_S)
    expected = 130 if signum == signal.SIGINT else 128 + signum
    one_line(Done(tmp_path, proc.returncode, "", err, 0.0, {}), expected, "nothing half-written")
    assert _tree(tmp_path) == {"user.txt"}


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_during_writing_leaves_the_old_result(shared_result: Path, tmp_path: Path,
                                                       signum: int) -> None:
    for attempt in range(2):
        shutil.rmtree(tmp_path / "res", ignore_errors=True)
        shutil.copytree(shared_result, tmp_path / "res")
        before = _files(tmp_path)
        code, err, seconds = _signalled(
            tmp_path, ("lift", *TINY, "--size", "640x360", "--out", "res"), signum,
            lambda: _partial(tmp_path))
        if code != 0 or attempt:
            break
        # Seen once in ~20 runs on a loaded machine: the run completed (exit 0) before the
        # signal took effect, so there was no writing left to interrupt. The result it left
        # must then be whole and new; the signal is tried once more.
        no_leftovers(tmp_path)
        assert _files(tmp_path) != before and (tmp_path / "res" / "results.json").is_file()
    expected = 130 if signum == signal.SIGINT else 128 + signum
    one_line(Done(tmp_path, code, "", err, seconds, {}), expected)
    assert _files(tmp_path) == before  # the previous result, untouched
    no_leftovers(tmp_path)


def test_a_killed_run_leaves_leftovers_that_the_next_run_cleans(tmp_path: Path) -> None:
    proc = _popen(Run(("lift", *TINY, "--size", "640x360", "--out", "res")), tmp_path)
    assert _wait_for(lambda: _partial(tmp_path) or proc.poll() is not None)
    time.sleep(0.3)  # well into the writing (the video alone takes seconds)
    proc.kill()
    proc.communicate(timeout=LIMIT_S)
    assert _partial(tmp_path)  # SIGKILL cannot be cleaned up after
    done = run_all({"again": Run((*LIFT, "--out", "res"), cwd=tmp_path)}, tmp_path)["again"]
    assert done.code == 0, done.stderr
    no_leftovers(tmp_path)
    assert set(os.listdir(tmp_path)) == {"res"}


def test_a_killed_worker_is_retried_and_the_batch_completes(tmp_path: Path) -> None:
    plan = "[grid]\n\"load.mass_kg\" = [4.0, 6.0, 8.0, 10.0]\n"
    (tmp_path / "p.toml").write_text(plan)
    proc = _popen(Run(("batch", "p.toml", "--generations", "20", "--population", "16",
                       "--no-video", "--no-plots", "--quiet", "--workers", "2", "--out",
                       "b")), tmp_path)
    start = time.perf_counter()

    def busy_worker() -> bool:
        return any(".partial-" in p.name for p in (tmp_path / "b").glob(".*")) \
            if (tmp_path / "b").is_dir() else False

    assert _wait_for(lambda: busy_worker() or proc.poll() is not None)
    workers = [c for c in _children(proc.pid)
               if b"spawn_main" in Path(f"/proc/{c}/cmdline").read_bytes()]
    assert workers, "no worker process found"
    os.kill(workers[0], signal.SIGKILL)
    _, err = proc.communicate(timeout=LIMIT_S * 2)
    assert time.perf_counter() - start < LIMIT_S
    assert "Traceback" not in err and "Exception ignored" not in err, err
    assert proc.returncode in (0, 1), err
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert summary["cases"] == 4 and summary["ok"] + summary["failed"] == 4
    assert summary["ok"] >= 3  # the killed worker's case is retried (or, at worst, reported)
    no_leftovers(tmp_path)


def test_two_batches_into_one_folder(tmp_path: Path) -> None:
    plan = "[grid]\n\"load.mass_kg\" = [4.0, 6.0, 8.0]\n"
    (tmp_path / "p.toml").write_text(plan)
    first = _popen(Run(("batch", "p.toml", *FAST, "--workers", "1", "--out", "b")), tmp_path)
    assert _wait_for(lambda: (tmp_path / "b" / ".liftmj-lock").exists() or
                     first.poll() is not None)
    second = run_all({"second": Run(("batch", "p.toml", *FAST, "--seed", "1", "--workers", "1",
                                     "--out", "b"), cwd=tmp_path)}, tmp_path)["second"]
    line = one_line(second, 2, "--out = 'b'", "no other liftmj batch")
    assert f"pid {first.pid}" in line
    _, err = first.communicate(timeout=LIMIT_S)
    assert first.returncode == 0, err
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert summary["seed"] == 0 and summary["ok"] == 3
    seeds = {json.loads(p.read_text())["optimizer"]["seed"]
             for p in (tmp_path / "b").glob("*/results.json")}
    assert seeds == {0}
    # A lock left by a dead batch is stale: the next batch takes it over.
    (tmp_path / "b" / ".liftmj-lock").write_text(json.dumps({"pid": 999999, "host": "x"}))
    third = run_all({"third": Run(("batch", "p.toml", *FAST, "--workers", "1", "--resume",
                                   "--out", "b"), cwd=tmp_path)}, tmp_path)["third"]
    assert third.code == 0, third.stderr
    assert not (tmp_path / "b" / ".liftmj-lock").exists()


# -- in process: a non-finite J is a failed run, never "ok" ----------------------------------------


def test_a_non_finite_cost_is_a_failed_run_and_an_error_row(tmp_path: Path, monkeypatch) -> None:
    from liftmj import pipeline
    from liftmj.batch import Case, Job, run_case
    from liftmj.optimise.ga import GAConfig

    real = pipeline.solve

    def solve_to_nan(task, **kw):
        lift = real(task, **kw)
        return dataclasses.replace(lift, run=dataclasses.replace(lift.run, J=float("nan")))

    monkeypatch.setattr(pipeline, "solve", solve_to_nan)
    config = GAConfig.default().replace(generations=1, population=4, polish=None)
    with pytest.raises(pipeline.RunFailedError, match="no finite cost"):
        pipeline.run(Task.sample(), tmp_path / "out", ga_config=config)
    assert list(tmp_path.iterdir()) == []
    case = Case(name="c", folder="c", data={}, task=Task.sample())
    row = run_case(Job(case=case, out_dir=os.fspath(tmp_path / "c"), seed=0, ga_config=config,
                       outputs=pipeline.Outputs(video=False, plots=False), nthread=1))
    assert row["status"] == "error" and "no finite cost" in row["error"]
    assert list(tmp_path.iterdir()) == []
