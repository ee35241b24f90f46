"""Validation study: does liftmj behave like real lifts? (writes docs/validation.md and plots)

    python scripts/validation_study.py                  # run the 45-case study x 3 seeds
    python scripts/validation_study.py --from-cache     # tables and plots from the cached runs
    python scripts/validation_study.py --seeds 0 1 2 3 4 --workers 2

Runs the paper's experimental design (`examples/lido_factorial.toml`: men and women,
loads 6.8 / 13.6 / 20.5 kg (women not 20.5), techniques free / stoop / squat as start
postures with the box at the same place, lift times 2 / 4 / 6 s) with the default optimiser
(`GAConfig.default()`: short binary GA + least squares + penalty continuation) and
several seeds per case, so that the optimiser's noise is visible next to every figure; and
the paper's sample lift (`Task.sample()`, seed 0) with both strength forms.

Each run (case x seed) is `liftmj.optimise.solve.solve` + `liftmj.analysis.assess.assess`;
its raw numbers (peak joint and L5/S1 moments, MUR and the three-way strength verdicts with
their held fractions, L5/S1 compression and shear, feasibility, the box's depth in the body
and floor from `Body.load_depths`, balance, lifting index, J and its terms, the start
posture's levers, the load's path on 21 instants of normalised time for the optimum and for
the straight-line start individual) are cached one row per run in `renders/validation/
runs.csv`, the sample in `renders/validation/sample.json`. Everything else (the blocks of
docs/validation.md between its `<!-- BEGIN generated:... -->` markers, the findings with
their verdicts, the PNGs in docs/validation/) is computed from those caches
(`validation_analysis`, `validation_tables`, `validation_plots` beside this file), so
`--from-cache` regenerates the documentation without re-running anything.

The published directional findings (docs/sources.md) are tested as claims with criteria
fixed in `validation_analysis.findings`; liftmj is not tuned to pass them.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import multiprocessing as mp
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import validation_analysis as va
import validation_magnitudes as vm
import validation_plots as vp
import validation_tables as vt

ROOT = Path(__file__).resolve().parent.parent
PLAN = ROOT / "examples" / "lido_factorial.toml"
CACHE = ROOT / "renders" / "validation" / "runs.csv"
SAMPLE_CACHE = ROOT / "renders" / "validation" / "sample.json"
DOC = ROOT / "docs" / "validation.md"
FIG_DIR = ROOT / "docs" / "validation"

#: `Kinetics.points` rows.
ANKLE, KNEE, HIP, L5S1, SHOULDER, ELBOW, GRIP = range(7)
#: The strength forms the sample lift is solved with (the task's default first).
SAMPLE_FORMS = ("anderson", "paper-quadratic")


# ---------------------------------------------------------------------------------------------
# One run
# ---------------------------------------------------------------------------------------------


def _load_metrics(ev: Any, prefix: str) -> dict[str, float]:
    """The load's path on PATH_S: grip x and z (ankle at x = 0, floor at z = 0), hip x and
    L5/S1 x."""
    s = ev.time_s / ev.time_s[-1]
    pts = ev.kinetics.points
    series = {"grip_x": pts[:, GRIP, 0], "grip_z": pts[:, GRIP, 1], "hip_x": pts[:, HIP, 0],
              "l5s1_x": pts[:, L5S1, 0]}
    out: dict[str, float] = {}
    for name, values in series.items():
        path = np.interp(va.PATH_S, s, values)
        for i, v in enumerate(path):
            out[f"{prefix}_{name}_{i:02d}"] = float(v)
    return out


def _box_metrics(body: Any, ev: Any) -> dict[str, Any]:
    """How close the box comes to each barrier and to the floor (`Body.load_depths`).

    Depths are m, > 0 inside; their maximum over the lift is stored signed (a negative value
    is the closest clearance). A depth of at least the barrier's radius means a corner of the
    box reached the segment's line: alongside the one-sided shank, pelvis and thorax that
    is a box behind the body (through the legs), not a graze.
    """
    s = ev.time_s / ev.time_s[-1]
    depth, floor = body.load_depths(ev.kinetics.points)
    out: dict[str, Any] = {}
    through = []
    for i, b in enumerate(body.barriers):
        out[f"box_depth_{b.name}_m"] = float(np.max(depth[:, i]))
        if np.max(depth[:, i]) >= b.radius_m:
            through.append(b.name)
    out["box_depth_floor_m"] = float(np.max(floor))
    worst = np.max(np.concatenate([depth, floor[:, None]], axis=1), axis=1)
    out["box_depth_max_m"] = float(np.max(worst))
    out["box_depth_max_s"] = float(s[int(np.argmax(worst))])
    out["box_through"] = ";".join(through)
    out["grip_x_min_m"] = float(np.min(ev.kinetics.points[:, GRIP, 0]))
    return out


def _posture_metrics(ev: Any, load_kg: float) -> dict[str, float]:
    """The start posture's levers: thorax lean (L5/S1 -> shoulder, from vertical, deg), the
    load's horizontal lever about L5/S1 and the hip (m) and its share of the static L5/S1
    moment (the lift starts at rest, so the start moment is static)."""
    p = ev.kinetics.points[0]
    lean = np.degrees(np.arctan2(p[SHOULDER, 0] - p[L5S1, 0], p[SHOULDER, 1] - p[L5S1, 1]))
    lever = p[GRIP, 0] - p[L5S1, 0]
    return {"thorax_lean_0_deg": float(lean), "load_lever_l5s1_0_m": float(lever),
            "load_lever_hip_0_m": float(p[GRIP, 0] - p[HIP, 0]),
            "load_moment_l5s1_0_Nm": float(load_kg * 9.81 * lever),
            "l5s1_height_0_m": float(p[L5S1, 1]), "hip_height_0_m": float(p[HIP, 1])}


def _joint_metrics(ev: Any, assessment: Any, joints: tuple[str, ...]) -> dict[str, Any]:
    """Per joint: peak moment (and when, and at the start), MUR, verdict, held fraction."""
    s = ev.time_s / ev.time_s[-1]
    out: dict[str, Any] = {}
    for i, j in enumerate(joints):
        m = ev.moment[:, i]
        k = int(np.argmax(np.abs(m)))
        v = assessment.verdict.joints[j]
        out.update({
            f"{j}_peak_moment_Nm": float(abs(m[k])), f"{j}_peak_moment_signed_Nm": float(m[k]),
            f"{j}_peak_moment_s": float(s[k]), f"{j}_start_moment_Nm": float(abs(m[0])),
            f"{j}_start_strength_Nm": float(ev.strength[0, i]),
            f"{j}_peak_mur": float(v.peak_mur) if v.peak_mur is not None else float("inf"),
            f"{j}_peak_mur_s": float(v.peak_mur_at_s / ev.time_s[-1]),
            f"{j}_peak_mur_evaluated": (float(v.peak_mur_evaluated)
                                        if v.peak_mur_evaluated is not None else float("nan")),
            f"{j}_peak_mur_held": bool(ev.strength_edge[int(np.argmax(ev.mur[:, i])), i]),
            f"{j}_held_fraction": float(v.held_fraction),
            f"{j}_verdict": str(v.strength), f"{j}_fatigue": bool(v.fatigue_warning),
        })
    return out


def _lowback_metrics(low: Any, time_s: np.ndarray) -> dict[str, float]:
    """Peak L5/S1 moment, compression and shear, when they occur and their start values."""
    s = time_s / time_s[-1]
    out = {"l5s1_peak_moment_Nm": low.peak_moment_Nm,
           "l5s1_peak_compression_N": low.peak_compression_N,
           "l5s1_peak_shear_N": low.peak_shear_N}
    for name, series in (("moment", low.moment_Nm), ("compression", low.compression_N),
                         ("shear", np.abs(low.shear_N))):
        out[f"l5s1_peak_{name}_s"] = float(s[int(np.argmax(series))])
        out[f"l5s1_start_{name}"] = float(series[0])
    return out


def run_one(task: Any, seed: int, *, ga_config: Any = None, nthread: int | None = 1,
            meta: dict[str, Any] | None = None) -> dict[str, Any]:
    """Solve and assess one task; one flat row of raw numbers.

    Args:
        task: The `liftmj.Task`.
        seed: GA seed.
        ga_config: GA settings (None: `GAConfig.default()`).
        nthread: Threads of the batched dynamics.
        meta: Columns copied into the row first (case name, factors).
    """
    from liftmj.analysis.assess import assess
    from liftmj.body import Body
    from liftmj.optimise.cost import Problem
    from liftmj.optimise.solve import report_problem, solve

    start = time.perf_counter()
    lift = solve(task, seed=seed, ga_config=ga_config, nthread=nthread)
    body = Body.for_task(task)
    ev, run = lift.report, lift.run
    a = assess(lift, body)
    rounds = [lv for lv in run.levels if lv.continuation]
    row: dict[str, Any] = dict(meta or {})
    upper = sum(body.anthropometry.segments[n].mass_kg for n in ("thorax", "upper_arm",
                                                                  "forearm"))
    row.update(seed=seed, body_mass_kg=task.subject.mass_kg, upper_mass_kg=upper, J=lift.J,
               stop_reason=str(run.stop_reason), evaluations=run.evaluations,
               solve_wall_s=run.wall_s, continuation_rounds=len(rounds),
               penalty_scale_max=max([1.0, *(lv.penalty_scale for lv in rounds)]),
               strength_scale_max=max([1.0, *(lv.strength_scale for lv in rounds)]))
    for name, value in lift.terms.items():
        row[f"term_{name}"] = value
    cost_ev = Problem(task, body=body, nthread=nthread).evaluate(run.genes)
    for name, value in cost_ev.violations.items():
        row[f"viol_{name}"] = value  # on the task's cost samples
    for name, value in ev.violations.items():
        row[f"report_viol_{name}"] = value  # on the fine report grid (what feasibility judges)
    row["feasible"] = a.feasibility.feasible
    row["infeasible_constraints"] = ";".join(a.feasibility.failed)
    row.update(_box_metrics(body, ev))
    row.update(_joint_metrics(ev, a, task.joints))
    row.update(_lowback_metrics(a.lowback, ev.time_s))
    row.update(_posture_metrics(ev, task.load.mass_kg))
    verdict = a.verdict
    row.update(all_joints_safe=verdict.all_joints_safe,
               unsafe_joints=";".join(verdict.unsafe_joints),
               indeterminate_joints=";".join(verdict.indeterminate_joints),
               lowback_verdict=verdict.lowback, lifting_index=verdict.lifting_index,
               niosh_origin_H_cm=a.niosh.origin.H_cm, niosh_origin_V_cm=a.niosh.origin.V_cm,
               balance_verdict=a.balance.verdict, min_com_margin_m=a.balance.min_com_margin_m,
               min_cop_margin_m=a.balance.min_cop_margin_m)
    row.update(_load_metrics(ev, "opt"))
    # The GA's start individual: knot angles on the straight line from start to end angles.
    base = report_problem(task, nthread=nthread)
    base_ev = base.evaluate(base.planner.initial_genes())
    row.update(_load_metrics(base_ev, "line"))
    row["line_J"] = base_ev.J
    for i, j in enumerate(task.joints):
        row[f"line_{j}_peak_moment_Nm"] = float(np.max(np.abs(base_ev.moment[:, i])))
    row["wall_s"] = time.perf_counter() - start
    return row


def sample_report(form: str = "anderson", seed: int = 0, *,
                  ga_config: Any = None) -> dict[str, Any]:
    """The paper's sample lift (`Task.sample()`; default optimiser unless `ga_config`) with a
    strength form: its verdicts, and the evaluated strength window of each joint's peak-MUR
    direction."""
    from liftmj.analysis.assess import assess
    from liftmj.body import Body
    from liftmj.optimise.solve import solve
    from liftmj.task import Task

    task = Task.sample().replace(strength_form=form)
    lift = solve(task, seed=seed, ga_config=ga_config, nthread=1)
    body = Body.for_task(task)
    a, ev, st = assess(lift, body), lift.report, body.strength
    joints = {}
    for i, j in enumerate(task.joints):
        v = a.verdict.joints[j]
        k = int(np.argmax(ev.mur[:, i]))
        d = 0 if ev.moment[k, i] >= 0 else 1  # 0: the muscles that increase the angle
        joints[j] = dict(
            v.to_dict(), direction="positive" if d == 0 else "negative",
            angle_deg=float(np.degrees(ev.angle[k, i])),
            velocity_deg_s=float(np.degrees(ev.velocity[k, i])),
            moment_Nm=float(ev.moment[k, i]), strength_Nm=float(ev.strength[k, i]),
            held_at_peak=bool(ev.strength_edge[k, i]),
            window_deg=[float(np.degrees(st.theta_lo[d, i])),
                        float(np.degrees(st.theta_hi[d, i]))],
            trusted_deg_s=[float(-np.degrees(st.omega_eccentric[d, i])),
                           float(np.degrees(st.omega_join[d, i]))],
            peak_moment_Nm=a.joints[j].peak_moment_Nm)
    return {"form": str(task.strength_form), "seed": seed, "J": lift.J,
            "duration_s": task.duration_s, "start_deg": list(task.start_deg),
            "end_deg": list(task.end_deg), "feasible": a.feasibility.feasible,
            "infeasible": list(a.feasibility.failed),
            "limit_mur": 1.0 + a.feasibility.constraints["strength"].tolerance,
            "joints": joints, "lowback": {k: v for k, v in a.lowback.to_dict().items()
                                          if isinstance(v, (int, float, str))},
            "balance": a.balance.verdict, "lifting_index": a.verdict.lifting_index}


def _init_worker() -> None:
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"


def _job(args: tuple[Any, int, Any, dict[str, Any]]) -> dict[str, Any]:
    task, seed, config, meta = args
    try:
        return run_one(task, seed, ga_config=config, nthread=1, meta=meta)
    except Exception as e:  # one failed run must not lose the study
        return dict(meta, seed=seed, error=f"{type(e).__name__}: {e}")


def _sample_job(form: str) -> dict[str, Any]:
    return sample_report(form)


def plan_jobs(plan_path: Path) -> list[tuple[Any, dict[str, Any]]]:
    """(task, meta) of every case of the plan."""
    from liftmj.batch import Plan

    plan = Plan.from_toml(plan_path)
    out = []
    for case in plan.cases:
        if case.task is None:
            raise ValueError(f"{case.name}: {case.error}")
        t = case.task
        meta = {"case": case.name, "group": case.labels.get("subject", t.subject.gender),
                "gender": str(t.subject.gender), "load_kg": t.load.mass_kg,
                "technique": case.labels.get("lift.start_deg", "?"),
                "duration_s": t.duration_s}
        out.append((t, meta))
    return out


def run_study(plan_path: Path, seeds: list[int], workers: int, config: Any,
              log=print) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Every case x seed of a plan and the sample lift, in a process pool (one thread per
    worker); the rows and the sample reports."""
    jobs = [(task, seed, config, meta) for task, meta in plan_jobs(plan_path) for seed in seeds]
    rows: list[dict[str, Any]] = []
    start = time.perf_counter()
    with cf.ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn"),
                                initializer=_init_worker) as pool:
        samples = [pool.submit(_sample_job, form) for form in SAMPLE_FORMS]
        futures = [pool.submit(_job, j) for j in jobs]
        for n, fut in enumerate(cf.as_completed(futures), 1):
            rows.append(fut.result())
            if n % 10 == 0 or n == len(jobs):
                log(f"  {n}/{len(jobs)} runs, {time.perf_counter() - start:.0f} s")
        sample = [f.result() for f in samples]
    rows.sort(key=lambda r: (r["case"], r["seed"]))
    return rows, sample


# ---------------------------------------------------------------------------------------------
# The document
# ---------------------------------------------------------------------------------------------


def write_report(df: Any, sample: list[dict[str, Any]], doc: Path, fig_dir: Path) -> None:
    """The generated blocks of the doc, and the PNGs."""
    df = va.add_derived(df)
    rows, raw = va.findings(df)
    sections = {"run": vt.run_section(df), "findings": vt.findings_section(rows),
                "squat-stoop": vm.squat_stoop_section(df, raw), **vt.factor_sections(df),
                "verdicts": vm.verdicts_section(df), "gender": vm.gender_section(df),
                "magnitudes": vm.magnitudes_section(df), "sample": vm.sample_section(sample),
                "loadpath": vt.loadpath_section(raw), "seed-spread": vt.seed_spread_section(df),
                "cases": vt.cases_section(df)}
    fig_dir.mkdir(parents=True, exist_ok=True)
    vp.plot_factors(df, fig_dir / "factors.png")
    vp.plot_load_path(df, fig_dir / "load_path.png")
    vp.plot_lowback(df, fig_dir / "lowback.png")
    template = doc.read_text(encoding="utf-8") if doc.is_file() else "# Validation\n"
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text(vt.fill(template, sections), encoding="utf-8")
    print(f"wrote {doc} and {len(list(fig_dir.glob('*.png')))} plots in {fig_dir}")


def _write_atomic(path: Path, write) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    write(tmp)
    os.replace(tmp, path)


def main(argv: list[str] | None = None) -> int:
    import pandas as pd

    from liftmj.optimise.ga import GAConfig

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plan", type=Path, default=PLAN)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--cache", type=Path, default=CACHE)
    parser.add_argument("--sample-cache", type=Path, default=SAMPLE_CACHE)
    parser.add_argument("--from-cache", action="store_true",
                        help="skip the runs: tables and plots from the cached runs")
    parser.add_argument("--generations", type=int, default=None,
                        help="override GAConfig.default()'s generations (reduced studies)")
    parser.add_argument("--polish-evaluations", type=int, default=None)
    parser.add_argument("--doc", type=Path, default=DOC)
    parser.add_argument("--fig-dir", type=Path, default=FIG_DIR)
    parser.add_argument("--no-doc", action="store_true", help="do not write the doc and plots")
    args = parser.parse_args(argv)

    if args.from_cache:
        df = pd.read_csv(args.cache, keep_default_na=False, na_values=[""])
        sample = json.loads(args.sample_cache.read_text(encoding="utf-8"))
        print(f"read {len(df)} runs from {args.cache} and the sample from {args.sample_cache}")
    else:
        changes = {}
        if args.generations is not None:
            changes["generations"] = args.generations
        if args.polish_evaluations is not None:
            changes["polish_evaluations"] = args.polish_evaluations
        config = GAConfig.default(**changes) if changes else None
        start = time.perf_counter()
        rows, sample = run_study(args.plan, args.seeds, args.workers, config)
        wall = time.perf_counter() - start
        df = pd.DataFrame(rows)
        df["study_wall_s"] = wall
        df["study_workers"] = args.workers
        _write_atomic(args.cache, lambda p: df.to_csv(p, index=False))
        _write_atomic(args.sample_cache,
                      lambda p: p.write_text(json.dumps(sample, indent=1), encoding="utf-8"))
        print(f"wrote {len(df)} runs to {args.cache} in {wall:.0f} s")
    if "error" in df and df["error"].notna().any():
        for _, r in df[df["error"].notna()].iterrows():
            print(f"  FAILED {r['case']} seed {r['seed']}: {r['error']}")
        df = df[df["error"].isna()]
    if not args.no_doc:
        write_report(df, sample, args.doc, args.fig_dir)
    return 0


if __name__ == "__main__":
    sys.exit(main())
