"""The command line's parser: every command's arguments, their help and defaults.

`build_parser()` builds it; `DESCRIPTION` is what `liftmj --help` says to users. Building it
imports no MuJoCo or scipy, so --help, --version and usage errors stay fast; a usage error
is a `UsageError` (one line, exit 2 in `liftmj.cli.commands.main`).
"""

from __future__ import annotations

import argparse
from typing import Any, NoReturn

DESCRIPTION = (
    "Predict how a person lifts a load, and whether the lift is safe: the optimal motion of a "
    "planar human (foot on the ground) from a start to an end posture, its joint moments "
    "against joint strength, the low back at L5/S1, NIOSH, balance and a verdict per joint, "
    "with plots and a video. Also analyses recorded motion (OpenSim .mot/.sto or CSV) and "
    "compares it with a prediction. Angles are in degrees (the paper's convention), "
    "everything else in SI units. Start with `liftmj lift` (the paper's sample lift).")
#: Plan cases refused by default (`liftmj.batch.plan.MAX_CASES`; not imported here, so that
#: parsing the command line stays light).
MAX_CASES = 5000


class UsageError(Exception):
    """Bad input from the user: reported in one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (the usage is in --help)."""

    def error(self, message: str) -> NoReturn:
        # main() prefixes "liftmj: error:"; the command is named once, in the pointer to help.
        raise UsageError(f"{message} (see {self.prog} --help)")


def _size(text: str) -> tuple[int, int]:
    """WIDTHxHEIGHT as two whole numbers (their bounds are checked by `Outputs`)."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"size = {text} is invalid: expected WIDTHxHEIGHT in pixels, both even and at "
            "least 16 (H.264 needs even sizes), e.g. 1280x720"
        ) from None
    return w, h


def _text(text: str) -> str:
    """A non-empty string argument (an empty one is a mistake, not "not given")."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"{text!r} is invalid: expected a non-empty value")
    if "\0" in text:
        raise argparse.ArgumentTypeError(f"{text!r} is invalid: expected no NUL characters")
    return text


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0.1 <= value <= 3600:
        raise argparse.ArgumentTypeError(f"{text!r} is invalid: expected seconds in [0.1, 3600]")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is invalid: expected a whole number >= 1")
    return value


def _add_body_flags(p: argparse.ArgumentParser, sample: Any) -> argparse._ArgumentGroup:
    """The subject, the load and the body model: what `liftmj model` needs."""
    sub, load = sample.subject, sample.load
    g = p.add_argument_group("task (each overrides --case; default: the paper's sample)")
    g.add_argument("--case", type=_text, metavar="FILE.toml",
                   help="case file (the format of Task.to_toml, e.g. examples/sample.toml)")
    g.add_argument("--mass", type=float, metavar="KG",
                   help=f"subject body mass, kg (default {sub.mass_kg:g})")
    g.add_argument("--height", type=float, metavar="M",
                   help=f"subject stature, m (default {sub.stature_m:g})")
    g.add_argument("--age", type=float, metavar="YEARS",
                   help=f"subject age, years (default {sub.age_years:g})")
    g.add_argument("--gender", metavar="male|female", type=_text,
                   help=f"subject gender (default {sub.gender.value})")
    g.add_argument("--load", type=float, metavar="KG",
                   help=f"load mass, kg (default {load.mass_kg:g})")
    g.add_argument("--box", type=float, nargs=2, metavar=("DEPTH", "HEIGHT"),
                   help=f"load box sagittal depth and height, m (default {load.depth_m:g} "
                        f"{load.height_m:g})")
    g.add_argument("--lumbar", action=argparse.BooleanOptionalAction,
                   help="the 6-link model with a lumbar joint at L5/S1 (default: the paper's "
                        "5-link model; for measure: when the recording has pelvis and lumbar "
                        "coordinates)")
    g.add_argument("--anthropometry", metavar="winter|de-leva", type=_text,
                   help="segment-parameter table (default winter)")
    g.add_argument("--segments", metavar="MODEL.osim", type=_text,
                   help="the subject's own OpenSim model: its segment masses, centres of mass, "
                        "inertias and joint centres replace the table's (needs OpenSim)")
    return g


def _add_task_flags(p: argparse.ArgumentParser, *, recorded: bool = False) -> None:
    """The task's flags; `recorded` (measure): the motion's own (duration, postures,
    samples) are taken from the recording, so they are hidden (and refused when given)."""
    from liftmj.task import Task

    sample = Task.sample()
    g = _add_body_flags(p, sample)

    def motion_help(text: str) -> str:
        return argparse.SUPPRESS if recorded else text

    g.add_argument("--duration", type=float, metavar="S",
                   help=motion_help(f"lift duration, s (default {sample.duration_s:g})"))
    start, end = (" ".join(f"{a:g}" for a in angles)
                  for angles in (sample.start_deg, sample.end_deg))
    g.add_argument("--start", type=float, nargs="+", metavar="DEG", help=motion_help(
        "start angles A K H S E: ankle knee hip shoulder elbow, degrees (the paper's "
        f"convention; 6 with --lumbar: ankle knee hip lumbar shoulder elbow; default {start})"))
    g.add_argument("--end", type=float, nargs="+", metavar="DEG",
                   help=motion_help(f"end angles, as --start (default {end})"))
    g.add_argument("--balance", metavar="cop|com", type=_text,
                   help="balance constraint: centre of pressure (default) or of mass over the "
                        "foot")
    g.add_argument("--strength", metavar="dynamic|static", type=_text, help="strength type")
    g.add_argument("--strength-form", metavar="anderson|paper-quadratic", type=_text,
                   help="strength model: the sources' own (default) or the paper's Eq. 2 fit")
    g.add_argument("--objective", metavar="mur|moment", type=_text,
                   help="mur: ∫Σ(M/S)² dt (the paper's); moment: ∫ΣM² dt (N²·m²·s)")
    g.add_argument("--samples", type=int, metavar="K", help=motion_help(
        f"integration intervals over the lift (default {sample.samples})"))
    g.add_argument("--basis", metavar="poly|bspline", type=_text,
                   help="trajectory family (poly: polynomial through interior angle knots; "
                        "bspline: cubic B-spline through interior control points)")
    g.add_argument("--basis-size", type=int, metavar="N",
                   help="free trajectory parameters per joint (2 = the paper's 7th order; "
                        "more than 4 are solved coarse to fine)")
    g.add_argument("--free-end-acceleration", action=argparse.BooleanOptionalAction,
                   help="do not fix start/end angular accelerations")
    g.add_argument("--frequency", type=float, metavar="PER_MIN",
                   help="NIOSH lifting frequency, lifts/min")
    g.add_argument("--work-duration", type=float, metavar="H", help="NIOSH work duration, h")
    g.add_argument("--coupling", metavar="good|fair|poor", type=_text, help="NIOSH hand coupling")


def _add_run_flags(p: argparse.ArgumentParser) -> None:
    from liftmj.optimise.ga import GAConfig

    ga = GAConfig.default()
    g = p.add_argument_group("optimiser and outputs")
    g.add_argument("--seed", type=int, default=0,
                   help="random seed, a whole number >= 0 (default 0)")
    g.add_argument("--generations", type=_positive_int, metavar="N",
                   help=f"GA generation budget (default {ga.generations})")
    g.add_argument("--population", type=_positive_int, metavar="N",
                   help=f"GA population size (default {ga.population})")
    g.add_argument("--polish-evaluations", type=int, metavar="N",
                   help="cost evaluations of the local polish after the GA (0: none; default "
                        f"{ga.polish_evaluations})")
    g.add_argument("--finish-iterations", type=_positive_int, metavar="N",
                   help="finish the last level with up to N L-BFGS-B iterations on the "
                        "cost's gradient (default none; for a rich basis on the pure-moment "
                        "objective, where least squares stops early)")
    g.add_argument("--no-video", action="store_true", help="skip lift.mp4 and stroboscope.png")
    g.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    g.add_argument("--fps", type=_positive_int, default=30,
                   help="video frames per second (default 30)")
    g.add_argument("--size", type=_size, default=(1280, 720), metavar="WxH",
                   help="video size in pixels (default 1280x720)")
    g.add_argument("--figure-format", type=_text, default="png", metavar="png|svg|pdf",
                   help="file format of the plots: png (150 dpi) or the vector svg or pdf "
                        "(for papers); default png")
    g.add_argument("--quiet", action="store_true", help="no progress bars or summary")
    g.add_argument("--overwrite", action="store_true",
                   help="write into an existing folder that liftmj did not write (only the "
                        "files liftmj writes are replaced; no other file is deleted)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every command."""
    from liftmj._version import __version__

    parser = _Parser(prog="liftmj", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"liftmj {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    lift = sub.add_parser("lift", help="predict one lift and write every output")
    _add_task_flags(lift)
    _add_run_flags(lift)
    lift.add_argument("--interactive", action="store_true",
                      help="ask the paper's nine questions (answers may come from a pipe)")
    lift.add_argument("--out", type=_text, metavar="DIR",
                      help="output folder (default renders/sample, or renders/lift with inputs)")

    batch = sub.add_parser("batch", help="run a plan of cases (TOML) and write a summary")
    batch.add_argument("plan", type=_text, metavar="PLAN.toml",
                       help="the plan: [defaults] (a case), a [grid] of values and "
                            "[[cases]] (format: examples/small_plan.toml, README 'Command "
                            "line')")
    _add_run_flags(batch)
    batch.add_argument("--out", type=_text, metavar="DIR",
                       help="output folder (default renders/<plan name>)")
    batch.add_argument("--workers", type=_positive_int, help="local processes (default: all cores)")
    batch.add_argument("--scheduler", type=_text, metavar="tcp://HOST:PORT",
                       help="run on a Dask distributed cluster (needs liftmj[dask])")
    batch.add_argument("--scheduler-timeout", type=_seconds, default=10.0, metavar="S",
                       help="seconds to wait for the scheduler to answer (default 10)")
    batch.add_argument("--max-cases", type=_positive_int, default=MAX_CASES, metavar="N",
                       help=f"refuse a plan of more cases than this (default {MAX_CASES})")
    batch.add_argument("--resume", action="store_true", help="skip cases already complete")

    verify = sub.add_parser("verify", help="re-run the forward-dynamics check on a result folder")
    verify.add_argument("dir", type=_text, metavar="DIR",
                        help="a result folder written by liftmj lift or measure")
    render = sub.add_parser("render", help="re-render lift.mp4 and stroboscope.png of a result")
    render.add_argument("dir", type=_text, metavar="DIR",
                        help="a result folder written by liftmj lift or measure")
    render.add_argument("--fps", type=_positive_int, default=30,
                        help="video frames per second (default 30)")
    render.add_argument("--size", type=_size, default=(1280, 720), metavar="WxH",
                        help="video size in pixels (default 1280x720)")
    _add_measure_parsers(sub)
    model = sub.add_parser("model", help="write the scaled MJCF model of a subject and load")
    from liftmj.task import Task

    _add_body_flags(model, Task.sample())
    model.add_argument("--out", type=_text, metavar="model.xml", default="model.xml",
                       help="output file")
    model.add_argument("--overwrite", action="store_true",
                       help="replace an existing file that liftmj did not write")
    return parser


def _add_measure_parsers(sub: Any) -> None:
    measure = sub.add_parser("measure", help="analyse recorded lifts (CSV or OpenSim .mot/.sto)")
    measure.add_argument("file", type=_text, metavar="FILE",
                         help="CSV (time_s, ankle_deg, knee_deg, hip_deg, shoulder_deg, "
                              "elbow_deg) or OpenSim .mot/.sto")
    _add_task_flags(measure, recorded=True)
    _add_run_flags(measure)
    g = measure.add_argument_group("recording (see docs/measured.md)")
    g.add_argument("--cutoff", type=float, default=4.0, metavar="HZ",
                   help="Butterworth low-pass cutoff (default 4)")
    g.add_argument("--prominence", type=float, default=30.0, metavar="DEG",
                   help="least rise of knee + hip that is a lift (default 30)")
    g.add_argument("--onset", type=float, default=0.05, metavar="FRACTION",
                   help="a lift starts and ends at this fraction of its peak rate (default 0.05)")
    g.add_argument("--keep", type=_positive_int, default=3, metavar="N",
                   help="lifts averaged, from the middle of the recording (default 3)")
    g.add_argument("--knee-flexion", default="auto", choices=("auto", "negative", "positive"),
                   help="OpenSim knee_angle sign in flexion: negative (gait2392), positive "
                        "(Rajagopal) or auto (default)")
    g.add_argument("--side", default="mean", choices=("mean", "right", "left"),
                   help="OpenSim coordinates of one side, or the mean of both (default)")
    g.add_argument("--arms", type=float, nargs=2, metavar=("SHOULDER", "ELBOW"),
                   help="fixed arm posture (paper angles, deg) for a file without arm "
                        "coordinates, e.g. 0 180 for arms hanging straight")
    g.add_argument("--grf", type=_text, metavar="FILE.mot",
                   help="force plates of the same trial (OpenSim external loads: "
                        "*_force_vx/vy, *_force_px): compared with the implied ground reaction")
    g.add_argument("--predict", action="store_true",
                   help="also predict the measured task and compare (DIR/measured, "
                        "DIR/predicted, DIR/comparison.json)")
    measure.add_argument("--out", type=_text, metavar="DIR",
                         help="output folder (default renders/measured)")
    compare = sub.add_parser("compare", help="compare a measured and a predicted result folder")
    compare.add_argument("measured", type=_text, metavar="MEASURED",
                         help="result folder of liftmj measure (or measure --predict's "
                              "DIR/measured)")
    compare.add_argument("predicted", type=_text, metavar="PREDICTED",
                         help="result folder of liftmj lift (or DIR/predicted)")
    compare.add_argument("--out", type=_text, metavar="DIR", default="renders/compare",
                         help="folder for comparison.json and the plots (default renders/compare)")
    compare.add_argument("--overwrite", action="store_true",
                         help="write into an existing folder that liftmj did not write")
