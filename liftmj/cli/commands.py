"""The liftmj command line: parsed arguments (`liftmj.cli.parser`) to library calls, and
printing; the work is in the library.

Commands: `lift` (one lift, from flags, a case file or the paper's nine questions),
`batch` (a plan of cases on a process pool or a Dask cluster), `verify` and `render` (on a
saved result folder), `model` (write the scaled MJCF), `measure` (analyse a recorded lift,
optionally against a prediction) and `compare` (a measured and a predicted result folder).
Bad input gets one line on stderr naming the field, the value and what is accepted, and
exit status 2; `--debug` shows the traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from liftmj._check import InputError, fail
from liftmj._threads import available_cpus
from liftmj.cli.parser import UsageError, build_parser

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130

#: Each task flag's destination and the task's (table, key) it sets (`--box` sets two, see
#: `task_from_args`); `liftmj model` has only the body's flags.
_TASK_KEYS: dict[str, tuple[str, str]] = {
    "mass": ("subject", "mass_kg"), "height": ("subject", "stature_m"),
    "age": ("subject", "age_years"), "gender": ("subject", "gender"),
    "load": ("load", "mass_kg"), "duration": ("lift", "duration_s"),
    "start": ("lift", "start_deg"), "end": ("lift", "end_deg"),
    "strength": ("strength", "kind"), "strength_form": ("strength", "form"),
    "objective": ("cost", "objective"), "samples": ("cost", "samples"),
    "basis": ("trajectory", "basis"), "basis_size": ("trajectory", "basis_size"),
    "free_end_acceleration": ("trajectory", "free_end_acceleration"),
    "frequency": ("niosh", "frequency_per_min"), "work_duration": ("niosh", "duration_h"),
    "coupling": ("niosh", "coupling"), "lumbar": ("model", "lumbar"),
    "balance": ("model", "balance"), "anthropometry": ("model", "anthropometry"),
    "segments": ("model", "segments"),
}


def task_from_args(args: argparse.Namespace) -> Any:
    """The task of `--case` and the task flags (flags win); the sample if neither is given."""
    from liftmj.task import Task

    case = getattr(args, "case", None)
    data = (Task.from_toml(case) if case else Task.sample()).to_dict()
    for dest, (table, key) in _TASK_KEYS.items():
        value = getattr(args, dest, None)
        if value is not None:
            data[table][key] = value
    box = getattr(args, "box", None)
    if box is not None:
        data["load"]["depth_m"], data["load"]["height_m"] = box
    return Task.from_dict(data)


def _given(args: argparse.Namespace) -> bool:
    return any(getattr(args, n, None) is not None for n in ("case", "box", *_TASK_KEYS))


def _ga_config(args: argparse.Namespace) -> Any:
    from liftmj.optimise.ga import GAConfig

    changes: dict[str, Any] = {k: getattr(args, k)
                               for k in ("generations", "population", "finish_iterations")
                               if getattr(args, k) is not None}
    if args.polish_evaluations is not None:
        if args.polish_evaluations < 0:
            raise fail("--polish-evaluations", args.polish_evaluations,
                       "a whole number >= 0 (0 turns the polish off)")
        if args.polish_evaluations == 0:
            changes["polish"] = None
        else:
            changes["polish_evaluations"] = args.polish_evaluations
    return GAConfig.default().replace(**changes)


def _outputs(args: argparse.Namespace) -> Any:
    from liftmj.pipeline import Outputs

    return Outputs(video=not args.no_video, plots=not args.no_plots, fps=args.fps,
                   size=args.size, figure_format=args.figure_format)


def _bars(*, quiet: bool) -> Any:
    """The progress display: a bar per phase on stderr (`liftmj.views.progress.Bars`) when
    stderr is a terminal and not --quiet; nothing otherwise, so that a log or a pipe gets
    the one-line messages only."""
    from liftmj.views.progress import Bars

    return Bars(file=sys.stderr, enabled=not quiet and sys.stderr.isatty())


def _checked(read: Any) -> Any:
    """Call read(); an InputError there is bad user input (exit 2), not a failure."""
    try:
        return read()
    except InputError as e:
        raise UsageError(str(e)) from e


def cmd_lift(args: argparse.Namespace) -> int:
    from liftmj._check import whole
    from liftmj.cli import prompts
    from liftmj.io import outdir

    _checked(lambda: whole("--seed", args.seed, (0, 2**64 - 1)))
    out = Path(args.out or ("renders/lift" if _given(args) or args.interactive
                            else "renders/sample"))
    _checked(lambda: outdir.check(out, outdir.Kind.RESULT, overwrite=args.overwrite))
    if args.interactive:
        task = _checked(lambda: prompts.ask_task(sys.stdin, sys.stdout, task_from_args(args)))
    else:
        task = _checked(lambda: task_from_args(args))
    ga_config = _checked(lambda: _ga_config(args))
    outputs = _checked(lambda: _outputs(args))
    from liftmj import pipeline
    from liftmj.io.results import results_file
    from liftmj.optimise.solve import check_budget
    from liftmj.views import summary

    _checked(lambda: check_budget(task, ga_config, args.seed))
    start = time.perf_counter()
    with _bars(quiet=args.quiet) as bars:
        assessed = _checked(lambda: pipeline.run(
            task, out, seed=args.seed, ga_config=ga_config, outputs=outputs, progress=bars,
            log=lambda m: print(m, file=sys.stderr), overwrite=args.overwrite))
    if not args.quiet:
        print(summary.table(results_file(assessed), wall_s=time.perf_counter() - start))
        print(f"outputs: {out}/")
    return EXIT_OK


def cmd_batch(args: argparse.Namespace) -> int:
    from liftmj import batch
    from liftmj._check import whole
    from liftmj.io import outdir
    from liftmj.optimise.solve import SEED_BOUNDS

    _checked(lambda: whole("--seed", args.seed, SEED_BOUNDS))
    ga_config = _checked(lambda: _ga_config(args))
    outputs = _checked(lambda: _outputs(args))
    plan = _checked(lambda: batch.Plan.from_toml(args.plan, max_cases=args.max_cases))
    if plan.invalid and not args.quiet:  # said before the first case runs, not after hours
        print(f"liftmj: {len(plan.invalid)} of {len(plan.cases)} cases have invalid values "
              "and become error rows:", file=sys.stderr)
        for case in plan.invalid:
            print(f"  {case.name}: {case.error}", file=sys.stderr)
    out = Path(args.out or Path("renders") / Path(args.plan).stem)
    _checked(lambda: outdir.check(out, outdir.Kind.BATCH, overwrite=args.overwrite))
    cpus = available_cpus()
    if args.workers is not None and args.scheduler:
        raise UsageError("--workers and --scheduler exclude each other: the cluster has its "
                         "own workers")
    if args.workers is not None and args.workers > 4 * cpus:
        raise UsageError(f"--workers = {args.workers} is invalid: expected at most {4 * cpus} "
                         f"(4 per core of this machine's {cpus}; each worker holds a model)")
    if args.scheduler:
        executor = _checked(lambda: batch.DaskExecutor(args.scheduler,
                                                       timeout_s=args.scheduler_timeout))
    else:
        executor = batch.LocalExecutor(args.workers or cpus)
    with executor, _bars(quiet=args.quiet) as bars:
        result = _checked(lambda: batch.run_plan(
            plan, out, executor=executor, seed=args.seed, ga_config=ga_config,
            outputs=outputs, resume=args.resume, progress=bars, overwrite=args.overwrite))
    if not args.quiet:
        print(f"{len(result.rows) - result.failed} ok, {result.failed} failed; "
              f"summary: {out / 'summary.csv'}")
    return EXIT_FAILED if result.failed else EXIT_OK


def cmd_verify(args: argparse.Namespace) -> int:
    from liftmj.reverify import reverify
    from liftmj.views import summary

    found = _checked(lambda: reverify(args.dir))
    if found.verification is not None:  # its verdict is the whole check's
        print(summary.verification(dataclasses.replace(found.verification,
                                                       passed=found.passed)))
    if found.differences:
        print(("verification: FAILED\n" if found.verification is None else "")
              + "  the saved files differ from their recomputation:")
        for d in found.differences:
            print(f"  {d}")
        print(f"liftmj: verification FAILED: {found.differences[0]}", file=sys.stderr)
    elif found.passed:
        print(f"recomputed from the task and genes: every number in {', '.join(found.compared)} "
              "agrees")
    else:
        print("liftmj: verification FAILED: the forward replay does not reproduce the plan",
              file=sys.stderr)
    return EXIT_OK if found.passed else EXIT_FAILED


def cmd_render(args: argparse.Namespace) -> int:
    from liftmj import pipeline

    with _bars(quiet=False) as bars:
        info = _checked(lambda: pipeline.rerender(args.dir, fps=args.fps, size=args.size,
                                                  log=lambda m: print(m, file=sys.stderr),
                                                  progress=bars))
    if not info.rendered:
        return EXIT_FAILED
    print(f"rendered {info.frames} frames at {info.render_fps:.1f} frames/s "
          f"({info.backend}) to {args.dir}/lift.mp4 and stroboscope.png")
    return EXIT_OK


def cmd_model(args: argparse.Namespace) -> int:
    from liftmj.body import Body
    from liftmj.io import outdir

    task = _checked(lambda: task_from_args(args))
    out = Path(args.out)
    if out.suffix.lower() != ".xml":
        raise UsageError(f"--out = {args.out!r} is invalid: expected a file name ending in .xml")
    xml = Body.for_task(task).xml()
    _checked(lambda: outdir.write_file(out, xml, overwrite=args.overwrite,
                                       liftmj_prefix=xml.split("\n", 1)[0]))
    print(f"wrote {out}")
    return EXIT_OK


def _assumed(args: argparse.Namespace, template: Any) -> tuple[str, ...]:
    """The subject and load values neither a flag nor the case file gave (the sample's)."""
    if args.case:
        return ()
    sub, load = template.subject, template.load
    values = (("mass", f"subject mass {sub.mass_kg:g} kg"),
              ("height", f"subject stature {sub.stature_m:g} m"),
              ("age", f"subject age {sub.age_years:g} years"),
              ("gender", f"subject gender {sub.gender}"),
              ("load", f"load {load.mass_kg:g} kg"))
    return tuple(f"assumed {text} (the paper's sample; give --{flag})"
                 for flag, text in values if getattr(args, flag) is None)


def cmd_measure(args: argparse.Namespace) -> int:
    from liftmj import pipeline
    from liftmj.analysis import measured
    from liftmj.io import outdir
    from liftmj.io.results import results_file
    from liftmj.motion import processing, recording
    from liftmj.motion.ground import read_ground
    from liftmj.views import summary

    for flag in ("duration", "start", "end", "samples"):
        if getattr(args, flag) is not None:
            raise UsageError(f"--{flag} is taken from the recording in `liftmj measure`; "
                             "leave it out")
    template = _checked(lambda: task_from_args(args))
    settings = _checked(lambda: processing.Processing(
        cutoff_hz=args.cutoff, prominence_deg=args.prominence, onset=args.onset,
        keep=args.keep))
    outputs = _checked(lambda: _outputs(args))
    ga_config = _checked(lambda: _ga_config(args))
    out = Path(args.out or "renders/measured")
    kind = outdir.Kind.MEASURE if args.predict else outdir.Kind.RESULT
    _checked(lambda: outdir.check(out, kind, overwrite=args.overwrite))
    rec = _checked(lambda: recording.read(
        args.file, knee_flexion=args.knee_flexion, side=args.side, lumbar=args.lumbar,
        arms_deg=None if args.arms is None else tuple(args.arms)))
    ground = None if args.grf is None else _checked(lambda: read_ground(args.grf))
    found = _checked(lambda: measured.analyse(rec, template, processing=settings,
                                              assumed=_assumed(args, template), ground=ground))
    assert found.measurement is not None

    def log(message: str) -> None:
        print(message, file=sys.stderr)

    if args.predict and not args.quiet:  # (without --predict the summary below lists them)
        for line in (*found.measurement.assumed, *found.measurement.notes,
                     *found.measurement.warnings):
            log(f"liftmj: {line}")
    for joint, change in found.measurement.widened.items():
        log(f"liftmj: note: {joint} range widened from {list(change['from'])} to "
            f"{list(change['to'])} deg to admit the measured angles")
    if not args.predict:
        assessed = _checked(lambda: pipeline.write_outputs(found, out, outputs=outputs, log=log,
                                                           overwrite=args.overwrite))
        if not args.quiet:
            print(summary.table(results_file(assessed)))
            print(f"outputs: {out}/")
        return EXIT_OK
    with _bars(quiet=args.quiet) as bars:
        data = _checked(lambda: pipeline.measure_and_predict(
            found, out, samples=template.samples, seed=args.seed, ga_config=ga_config,
            outputs=outputs, log=log, progress=bars, overwrite=args.overwrite))
    if not args.quiet:
        print(summary.comparison(data))
        print(f"outputs: {out}/ (measured/, predicted/, comparison.json)")
    return EXIT_OK


def cmd_compare(args: argparse.Namespace) -> int:
    from liftmj import pipeline
    from liftmj.io import outdir, results
    from liftmj.views import summary

    _checked(lambda: outdir.check(args.out, outdir.Kind.COMPARE, overwrite=args.overwrite))
    measured = _checked(lambda: results.read(args.measured).lift())
    predicted = _checked(lambda: results.read(args.predicted).lift())
    print(summary.comparison(_checked(lambda: pipeline.write_comparison(
        measured, predicted, args.out, overwrite=args.overwrite))))
    print(f"outputs: {args.out}/")
    return EXIT_OK


_COMMANDS = {"lift": cmd_lift, "batch": cmd_batch, "verify": cmd_verify, "render": cmd_render,
             "model": cmd_model, "measure": cmd_measure, "compare": cmd_compare}


def _check_gl_environment() -> None:
    """Fail early, in one line, where `import mujoco` itself would crash.

    mujoco reads MUJOCO_GL when it is imported: an unknown value raises there, and
    `osmesa` without libOSMesa raises deep inside PyOpenGL. liftmj picks its render backend
    itself (gl.py), so an unset MUJOCO_GL is fine.
    """
    import ctypes.util

    value = os.environ.get("MUJOCO_GL", "")
    if value.lower() == "osmesa" and not ctypes.util.find_library("OSMesa"):
        raise UsageError(
            "MUJOCO_GL = 'osmesa' but libOSMesa is not installed: install it (Debian: apt-get "
            "install libosmesa6), or set MUJOCO_GL=egl, or unset MUJOCO_GL"
        )
    if value.strip():
        try:
            import mujoco  # noqa: F401
        except Exception as e:
            raise UsageError(
                f"MUJOCO_GL = {value!r} is invalid: expected egl, osmesa, glfw or disable, or "
                f"MUJOCO_GL unset (mujoco: {_one_line(e)})") from None


class Terminated(KeyboardInterrupt):
    """SIGTERM (or SIGHUP), raised like Ctrl-C so that every clean-up runs."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _on_signal(signum: int, frame: Any) -> None:
    raise Terminated(signum)


def _install_signal_handlers() -> None:
    """SIGTERM and SIGHUP stop a run the way Ctrl-C does (temporary folders removed,
    finished batch cases kept), instead of killing the process mid-write."""
    import signal

    for name in ("SIGTERM", "SIGHUP"):
        signum = getattr(signal, name, None)
        if signum is not None and signal.getsignal(signum) in (signal.SIG_DFL, None):
            signal.signal(signum, _on_signal)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv  # accepted anywhere on the line
    argv = [a for a in argv if a != "--debug"]
    command = None
    try:
        _install_signal_handlers()
        _check_gl_environment()
        args = build_parser().parse_args(argv)
        command = args.command
        if args.command is None:
            raise UsageError("a command is needed: lift, batch, verify, render, model, "
                             "measure or compare (see liftmj --help)")
        from liftmj._warnings import captured_warnings

        with captured_warnings():  # MuJoCo's warnings never print nor write MUJOCO_LOG.TXT
            return _COMMANDS[args.command](args)
    except (UsageError, InputError) as e:
        if debug:
            raise
        print(f"liftmj: error: {_one_line(e)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt as e:
        what = "terminated" if isinstance(e, Terminated) else "interrupted"
        kept = ("finished cases are kept; --resume runs the rest" if command == "batch"
                else "nothing half-written is left")
        print(f"liftmj: {what}; {kept}", file=sys.stderr)
        return 128 + e.signum if isinstance(e, Terminated) else EXIT_INTERRUPTED
    except BrokenPipeError:  # the reader of our output went away (e.g. `| head`)
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_FAILED
    except MemoryError:
        if debug:
            raise
        print("liftmj: failed: out of memory (lower --population, --samples or --workers)",
              file=sys.stderr)
        return EXIT_FAILED
    except Exception as e:
        if debug:
            raise
        pipeline = sys.modules.get("liftmj.pipeline")
        failed = (OSError,) if pipeline is None else (OSError, pipeline.RunFailedError)
        if isinstance(e, failed):  # a failed run, not a bug
            print(f"liftmj: failed: {_one_line(e)}", file=sys.stderr)
            return EXIT_FAILED
        # A bug, not bad input: say so in one line.
        print(f"liftmj: internal error: {type(e).__name__}: {_one_line(e)} (rerun with --debug "
              "for the traceback, and please report it)", file=sys.stderr)
        return EXIT_FAILED


def _one_line(e: BaseException) -> str:
    return " ".join(str(e).split()) or type(e).__name__


if __name__ == "__main__":
    sys.exit(main())
