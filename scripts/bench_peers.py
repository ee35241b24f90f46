"""Peer benchmark: liftmj's bases against OpenSim Moco on the pure-moment sample problem.

The problem: the sample task (1.5 s, its start and end angles, zero end speeds), objective
∫ Σ M² dt, joint ranges as the only constraints. liftmj solves it with `liftmj.solve`
(`GAConfig.default()`; bases of more than 4 genes per joint coarse to fine: the GA on 4 or
fewer per joint, then least squares with the cost's Jacobian on each finer level) in each
basis: `poly` of 2–8 genes per joint and `bspline` of 8–32, each with end accelerations fixed
(the paper) and free; the richest free bases again with the quasi-Newton finish of their last
level (`GAConfig.finish_iterations`). A bspline task samples its cost at 4 instants per gene
and joint (at least the default 60 intervals). Moco solves it by direct collocation (CasADi + IPOPT,
Hermite-Simpson) on the equivalent OpenSim model (`liftmj.io.opensim_model.build`: same
masses, centres of mass, inertias; pin joints; CoordinateActuators of optimal force 1, so
each control is a joint moment in N·m), with MocoControlGoal (∫ Σ u² dt), the same duration,
end angles, zero end speeds and joint ranges as coordinate bounds; Moco does not fix end
accelerations.

Every J in the table is computed by liftmj's own cost on the same fine grid (the report
grid, 200 samples per second), so that no solver is judged on its own samples: Moco's
angles and speeds (and the accelerations its controls produce, by MuJoCo forward dynamics)
are interpolated onto it by cubic Hermite splines and evaluated with
`Problem.evaluate_kinematics`. Moco's own objective is printed as well.

    python scripts/bench_peers.py [--mesh-intervals 50] [--json out.json]

Needs `opensim` (the `bench` extra: `pip install liftmj[bench]`).
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import mujoco
import numpy as np
from basis_study import basis_task, moment_task
from scipy.interpolate import CubicHermiteSpline

from liftmj.body import Body
from liftmj.body import mjcf as lmodel
from liftmj.io import interchange, opensim_model, osim_xml
from liftmj.motion.trajectory import Samples
from liftmj.optimise.ga import GAConfig
from liftmj.optimise.solve import report_problem, solve
from liftmj.records import Evaluation
from liftmj.task import JOINTS, Task

#: Genes per joint of each family in the benchmark.
POLY_SIZES = (2, 4, 6, 8)
BSPLINE_SIZES = (8, 16, 24, 32)
#: The richest bases (free end accelerations) again with the quasi-Newton finish of their
#: last level (`GAConfig.finish_iterations`), at these iteration budgets.
FINISH_SIZES = (24, 32)
FINISH_ITERATIONS = (200, 400)


def basis_name(task: Task) -> str:
    """A short name of a task's basis (`poly7 (paper)` for the paper's)."""
    if task.basis == "poly" and task.basis_size == 2 and not task.free_end_acceleration:
        return "poly7 (paper)"
    acc = "free" if task.free_end_acceleration else "fixed"
    return f"{task.basis} n={task.basis_size} acc {acc}"


def entry(solver: str, basis: str, wall_s: float, report: Evaluation,
          **extra: Any) -> dict[str, Any]:
    """One solver's row: wall time, J and peak |moment| per joint, both on the report grid."""
    peak = np.max(np.abs(report.moment), axis=0)
    return {"solver": solver, "basis": basis, "wall_s": wall_s, "J": report.J,
            "peak_moment_Nm": dict(zip(JOINTS, peak.round(3).tolist(), strict=True)), **extra}


def tasks() -> list[Task]:
    """The liftmj bases of the benchmark, as tasks (`basis_study.basis_task`)."""
    return [basis_task("moment", basis, n, free) for free in (False, True)
            for basis, sizes in (("poly", POLY_SIZES), ("bspline", BSPLINE_SIZES))
            for n in sizes]


def finished() -> list[tuple[Task, int]]:
    """The runs with the finish: (task, iterations)."""
    return [(basis_task("moment", "bspline", n, True), iterations) for n in FINISH_SIZES
            for iterations in FINISH_ITERATIONS]


def liftmj_entry(task: Task, seed: int, finish: int | None = None) -> dict[str, Any]:
    """liftmj's solve of one basis (with `finish` L-BFGS-B iterations), J on the report grid."""
    result = solve(task, seed=seed, ga_config=GAConfig.default(finish_iterations=finish))
    name = basis_name(task) + ("" if finish is None else f" + finish {finish}")
    return entry("liftmj", name, result.run.wall_s, result.report,
                 evaluations=result.run.evaluations, samples=task.samples,
                 levels=[level.basis_size for level in result.run.levels])


def solve_moco(task: Task, mesh_intervals: int, tolerance: float) -> tuple[Any, float]:
    """Moco's solution of the pure-moment problem, and its wall time (s)."""
    osim = opensim_model.require_opensim()
    model = opensim_model.build(task, actuators=True)
    study = osim.MocoStudy()
    problem = study.updProblem()
    problem.setModelAsCopy(model)
    problem.setTimeBounds(0.0, task.duration_s)
    start = lmodel.paper_to_qpos(np.radians(task.start_deg))
    end = lmodel.paper_to_qpos(np.radians(task.end_deg))
    ranges = task.ranges_rad() - lmodel.UPRIGHT_RAD[:, None]
    for i, joint in enumerate(JOINTS):
        # OpenSim's coordinates are sign × liftmj's qpos (the common models' conventions).
        path, sign = opensim_model.coordinate_path(joint), osim_xml.coordinate_sign(joint)
        problem.setStateInfo(path, osim.MocoBounds(*sorted(sign * ranges[i])),
                             osim.MocoInitialBounds(sign * start[i]),
                             osim.MocoFinalBounds(sign * end[i]))
        problem.setStateInfo(path.replace("/value", "/speed"), osim.MocoBounds(-50.0, 50.0),
                             osim.MocoInitialBounds(0.0), osim.MocoFinalBounds(0.0))
    problem.addGoal(osim.MocoControlGoal("effort", 1.0))
    solver = study.initCasADiSolver()
    solver.set_num_mesh_intervals(mesh_intervals)
    solver.set_optim_convergence_tolerance(tolerance)
    solver.set_optim_constraint_tolerance(tolerance)
    solver.set_verbosity(0)
    solver.set_optim_ipopt_print_level(0)
    clock = time.perf_counter()
    solution = study.solve()
    wall = time.perf_counter() - clock
    if not solution.success():
        raise RuntimeError(f"Moco did not converge: {solution.getStatus()}")
    return solution, wall


def moco_kinematics(task: Task, solution: Any, time_s: np.ndarray) -> Samples:
    """Moco's motion on liftmj's grid (paper angles), by cubic Hermite interpolation.

    Accelerations at Moco's nodes are what its controls (joint moments) produce in
    liftmj's MuJoCo model (forward dynamics), i.e. Moco's explicit dynamics.
    """
    t = np.asarray(solution.getTimeMat()).ravel()
    paths = [opensim_model.coordinate_path(j) for j in JOINTS]
    signs = interchange.coordinate_signs(JOINTS)
    q = signs * np.column_stack([np.asarray(solution.getStateMat(p)).ravel() for p in paths])
    qd = signs * np.column_stack([np.asarray(solution.getStateMat(
        p.replace("/value", "/speed"))).ravel() for p in paths])
    u = signs * np.column_stack([np.asarray(solution.getControlMat(f"/forceset/{j}")).ravel()
                                 for j in JOINTS])
    model = Body.for_task(task).model
    data = mujoco.MjData(model)
    qdd = np.empty_like(q)
    for i in range(len(t)):
        data.qpos[:], data.qvel[:], data.ctrl[:] = q[i], qd[i], u[i]
        mujoco.mj_forward(model, data)
        qdd[i] = data.qacc
    keep = np.concatenate([[True], np.diff(t) > 1e-12])  # drop any repeated node
    angle = CubicHermiteSpline(t[keep], q[keep], qd[keep])
    speed = CubicHermiteSpline(t[keep], qd[keep], qdd[keep])
    time_s = np.clip(time_s, t[0], t[-1])
    return Samples(time_s=time_s, angle=lmodel.qpos_to_paper(angle(time_s)),
                   velocity=speed(time_s), acceleration=speed(time_s, 1))


def moco_entry(task: Task, mesh_intervals: int, tolerance: float) -> dict[str, Any]:
    """Moco's row, its J evaluated by liftmj's cost on the report grid."""
    solution, wall = solve_moco(task, mesh_intervals, tolerance)
    report = report_problem(task)
    rep = report.evaluate_kinematics(moco_kinematics(task, solution, report.planner.time_s))
    return entry("moco", f"collocation, {mesh_intervals} mesh intervals (Hermite-Simpson)",
                 wall, rep, moco_objective=float(solution.getObjective()),
                 iterations=int(solution.getNumIterations()), terms=dict(rep.terms))


#: Issue 19's goal: the best basis's J within 1 % of Moco's at no more than 1/10 of its time.
GOAL_J_RATIO, GOAL_SPEEDUP = 1.01, 10.0


def goal(rows: list[dict[str, Any]]) -> str:
    """The goal (GOAL_J_RATIO, GOAL_SPEEDUP), judged on these rows of one run."""
    moco = next(r for r in rows if r["solver"] == "moco")
    ours = [r for r in rows if r["solver"] == "liftmj"]
    best = min(ours, key=lambda r: r["J"])
    both = [r for r in ours if r["J"] <= GOAL_J_RATIO * moco["J"]
            and GOAL_SPEEDUP * r["wall_s"] <= moco["wall_s"]]
    what = (f"goal (J within {100 * (GOAL_J_RATIO - 1):g}% of Moco's at <= 1/{GOAL_SPEEDUP:g} "
            "its wall time)")
    lines = [f"best liftmj J: {best['basis']}: {100 * (best['J'] / moco['J'] - 1):+.1f}% "
             f"at {moco['wall_s'] / best['wall_s']:.1f}x less wall time than Moco"]
    if both:
        fastest = min(both, key=lambda r: r["wall_s"])
        lines.append(f"{what}: met by {len(both)} bases, e.g. {fastest['basis']}: "
                     f"{100 * (fastest['J'] / moco['J'] - 1):+.1f}%, "
                     f"{moco['wall_s'] / fastest['wall_s']:.1f}x faster")
    else:
        lines.append(f"{what}: not met")
    return "\n".join(lines)


def print_table(rows: list[dict[str, Any]]) -> None:
    """Side-by-side table; J also relative to Moco's."""
    moco = next((r["J"] for r in rows if r["solver"] == "moco"), None)
    head = "".join(f"{j[:5]:>7}" for j in JOINTS)
    print(f"\n{'solver':<8}{'basis':<36}{'wall s':>8}{'J':>11}{'J/Moco':>8}  peak |M| N·m:"
          f"{head}")
    for r in rows:
        ratio = f"{r['J'] / moco:8.3f}" if moco else f"{'':>8}"
        peaks = "".join(f"{r['peak_moment_Nm'][j]:7.1f}" for j in JOINTS)
        print(f"{r['solver']:<8}{r['basis'][:35]:<36}{r['wall_s']:8.2f}{r['J']:11.5g}{ratio}"
              f"{'':>14}{peaks}")
    if moco:
        extra = next(r for r in rows if r["solver"] == "moco")
        print(f"Moco's own objective {extra['moco_objective']:.6g}, "
              f"{extra['iterations']} IPOPT iterations")
        print(goal(rows))


def main(argv: list[str] | None = None) -> None:
    """Command line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--mesh-intervals", type=int, default=50)
    parser.add_argument("--tolerance", type=float, default=1e-4,
                        help="IPOPT convergence and constraint tolerance (Moco's default)")
    parser.add_argument("--no-moco", action="store_true", help="liftmj rows only")
    parser.add_argument("--json", metavar="PATH", help="also write the rows as JSON")
    args = parser.parse_args(argv)
    base = moment_task()
    rows: list[dict[str, Any]] = []
    for task, finish in [(task, None) for task in tasks()] + finished():
        rows.append(liftmj_entry(task, args.seed, finish))
        print(f"  {rows[-1]['basis']}: J {rows[-1]['J']:.6g}, {rows[-1]['wall_s']:.2f} s",
              flush=True)
    if not args.no_moco:
        rows.append(moco_entry(base, args.mesh_intervals, args.tolerance))
    print_table(rows)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
