"""Progress: `Step` records, the tqdm display (`Bars`), and what `liftmj lift` shows on a
terminal (a pseudo-terminal here): a bar per phase whose last J agrees with the summary,
nothing with --quiet, and nothing on stderr when it is not a terminal."""

from __future__ import annotations

import fcntl
import io
import json
import os
import pty
import re
import select
import struct
import subprocess
import sys
import termios
from pathlib import Path

import pytest

from liftmj.progress import Step, counter, report
from liftmj.views.progress import Bars

LIFT = ("lift", "--generations", "3", "--population", "8", "--no-video", "--out", "res")


def test_a_step_is_validated() -> None:
    with pytest.raises(ValueError, match="phase"):
        Step("", 0)
    with pytest.raises(ValueError, match=">= 0"):
        Step("GA", -1, 5)
    assert Step("GA", 3, 5, "generation", 1.5, "basis 2") == Step(
        phase="GA", done=3, total=5, unit="generation", J=1.5, note="basis 2")


def test_helpers_report_only_to_a_callback() -> None:
    steps: list[Step] = []
    report(steps.append, "plots", 1, 9, unit="plot", note="angles.png")
    tell = counter(steps.append, "polish", unit="evaluation", note="l-bfgs-b")
    assert tell is not None
    tell(21, 3.5)
    assert steps == [Step("plots", 1, 9, "plot", None, "angles.png"),
                     Step("polish", 21, None, "evaluation", 3.5, "l-bfgs-b")]
    assert counter(None, "polish") is None
    report(None, "plots", 1)  # no callback: nothing happens


def _final_lines(text: str) -> list[str]:
    """What a terminal shows at the end: the last state of each line."""
    lines = []
    for line in text.replace("\r\n", "\n").split("\n"):
        parts = [p for p in line.split("\r") if p.strip()]
        if parts:
            lines.append(parts[-1].strip())
    return lines


def test_bars_draw_one_line_per_phase_with_its_last_j() -> None:
    out = io.StringIO()
    with Bars(file=out) as bars:
        for g in range(4):
            bars(Step("GA", g, 3, "generation", 10.0 - g, "basis 2"))
        bars(Step("polish", 40, None, "evaluation", 2.5))
        bars(Step("polish", 80, None, "evaluation", 1.25))
        bars(Step("solved", 1, 1, J=1.25, note="the lift's J"))
    lines = _final_lines(out.getvalue())
    assert [line.split(":")[0] for line in lines] == ["GA", "polish", "solved"]
    assert "3/3" in lines[0] and "J 7" in lines[0] and "basis 2" in lines[0]
    assert "80 evaluations" in lines[1] and "J 1.25" in lines[1]
    assert "J 1.25" in lines[2] and "the lift's J" in lines[2]
    quiet = io.StringIO()
    with Bars(file=quiet, enabled=False) as bars:
        bars(Step("GA", 1, 3))
    assert quiet.getvalue() == ""


def _on_a_terminal(args: tuple[str, ...], cwd: Path) -> tuple[int, str]:
    """Run `python -m liftmj ARGS` with stderr on a 120-column pseudo-terminal."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))
    env = {**os.environ, "MUJOCO_GL": "egl", "MPLBACKEND": "Agg"}
    proc = subprocess.Popen([sys.executable, "-m", "liftmj", *args], cwd=cwd, env=env,
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=slave)
    os.close(slave)
    chunks = []
    while True:
        ready, _, _ = select.select([master], [], [], 1.0)
        if ready:
            try:
                data = os.read(master, 65536)
            except OSError:  # the child closed the terminal
                break
            if not data:
                break
            chunks.append(data)
        elif proc.poll() is not None:
            break
    os.close(master)
    return proc.wait(timeout=180), b"".join(chunks).decode("utf-8", "replace")


def test_lift_on_a_terminal_shows_every_phase_and_the_final_j(tmp_path: Path) -> None:
    code, text = _on_a_terminal(LIFT, tmp_path)
    assert code == 0, text
    lines = _final_lines(text)
    phases = [line.split(":")[0] for line in lines]
    assert phases == ["GA", "polish", "level 2/2",
                      *[p for p in phases if p.startswith("continuation")],
                      "solved", "verify", "plots"], lines
    assert "3/3" in lines[0]
    data = json.loads((tmp_path / "res" / "results.json").read_text())
    solved = next(line for line in lines if line.startswith("solved"))
    assert re.search(rf"J {data['J']:.5g}\b", solved), (solved, data["J"])


def test_quiet_prints_nothing_on_a_terminal(tmp_path: Path) -> None:
    code, text = _on_a_terminal((*LIFT, "--quiet"), tmp_path)
    assert code == 0 and text == "", text


def test_no_bars_when_stderr_is_not_a_terminal(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, "-m", "liftmj", *LIFT], cwd=tmp_path,
                          env={**os.environ, "MUJOCO_GL": "egl"}, capture_output=True,
                          text=True, timeout=180, check=False)
    assert done.returncode == 0 and done.stderr == "", done.stderr
