"""Peer benchmark: liftmj's bases against OpenSim Moco on the pure-moment sample problem.

The problem: the sample task (1.5 s, its start and end angles, zero end speeds), objective
∫ Σ M² dt, joint ranges as the only constraints. liftmj solves it with its GA
(`liftmj.solve`, `GAConfig.default()`) in each basis, and, as a prototype of a local
polish, the GA's best refined by bounded least squares (`basis_study.refine`). Moco solves
it by direct collocation (CasADi + IPOPT, Hermite-Simpson) on the equivalent OpenSim model
(`liftmj.opensim_model.build`: same masses, centres of mass, inertias; pin joints;
CoordinateActuators of optimal force 1, so each control is a joint moment in N·m), with
MocoControlGoal (∫ Σ u² dt), the same duration, end angles, zero end speeds and joint
ranges as coordinate bounds; Moco does not fix end accelerations.

Every J in the table is computed by liftmj's own cost on liftmj's grid: Moco's angles and
speeds (and the accelerations its controls produce, by MuJoCo forward dynamics) are
interpolated onto the grid by cubic Hermite splines and evaluated with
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
from basis_study import SIZES, moment_task, refine
from scipy.interpolate import CubicHermiteSpline

from liftmj import model as lmodel
from liftmj import opensim_model
from liftmj.cost import Evaluation, Problem
from liftmj.solve import report_problem, solve
from liftmj.task import JOINTS, Task
from liftmj.trajectory import Samples


def basis_name(task: Task) -> str:
    """A short name of a task's basis (`poly7` for the paper's)."""
    if task.basis_size == 2 and not task.free_end_acceleration:
        return "poly7 (paper)"
    acc = "free" if task.free_end_acceleration else "fixed"
    return f"poly n={task.basis_size} acc {acc}"


def entry(solver: str, basis: str, wall_s: float, j: float, report: Evaluation,
          **extra: Any) -> dict[str, Any]:
    """One solver's row: wall time, J and peak |moment| per joint (report grid)."""
    peak = np.max(np.abs(report.moment), axis=0)
    return {"solver": solver, "basis": basis, "wall_s": wall_s, "J": j,
            "peak_moment_Nm": dict(zip(JOINTS, peak.round(3).tolist(), strict=True)), **extra}


def liftmj_entries(task: Task, seed: int, polish: bool) -> list[dict[str, Any]]:
    """The GA's solve of one basis and (optionally) its least-squares refinement."""
    result = solve(task, seed=seed)
    name = basis_name(task)
    rows = [entry("liftmj", name, result.wall_s, result.J, result.report,
                  evaluations=result.evaluations)]
    if polish:
        problem = Problem(task)
        start = time.perf_counter()
        genes, j = refine(problem, result.genes)
        wall = result.wall_s + time.perf_counter() - start
        rows.append(entry("liftmj+refine", name, wall, j, report_problem(task).evaluate(genes)))
    return rows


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
        path = opensim_model.coordinate_path(joint)
        problem.setStateInfo(path, osim.MocoBounds(*ranges[i]),
                             osim.MocoInitialBounds(start[i]), osim.MocoFinalBounds(end[i]))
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
    q = np.column_stack([np.asarray(solution.getStateMat(p)).ravel() for p in paths])
    qd = np.column_stack([np.asarray(solution.getStateMat(p.replace("/value", "/speed")))
                          .ravel() for p in paths])
    u = np.column_stack([np.asarray(solution.getControlMat(f"/forceset/{j}")).ravel()
                         for j in JOINTS])
    model = lmodel.for_task(task)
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
    """Moco's row, its J evaluated by liftmj's cost."""
    solution, wall = solve_moco(task, mesh_intervals, tolerance)
    problem, report = Problem(task), report_problem(task)
    ev = problem.evaluate_kinematics(moco_kinematics(task, solution, problem.planner.time_s))
    rep = report.evaluate_kinematics(moco_kinematics(task, solution, report.planner.time_s))
    return entry("moco", f"collocation, {mesh_intervals} mesh intervals (Hermite-Simpson)",
                 wall, ev.J, rep, moco_objective=float(solution.getObjective()),
                 iterations=int(solution.getNumIterations()), terms=ev.terms)


def print_table(rows: list[dict[str, Any]]) -> None:
    """Side-by-side table; J also relative to Moco's."""
    moco = next((r["J"] for r in rows if r["solver"] == "moco"), None)
    head = "".join(f"{j[:5]:>7}" for j in JOINTS)
    print(f"\n{'solver':<14}{'basis':<28}{'wall s':>8}{'J':>11}{'J/Moco':>8}  peak |M| N·m:"
          f"{head}")
    for r in rows:
        ratio = f"{r['J'] / moco:8.3f}" if moco else f"{'':>8}"
        peaks = "".join(f"{r['peak_moment_Nm'][j]:7.1f}" for j in JOINTS)
        print(f"{r['solver']:<14}{r['basis'][:27]:<28}{r['wall_s']:8.2f}{r['J']:11.5g}{ratio}"
              f"{'':>14}{peaks}")
    extra = [r for r in rows if r["solver"] == "moco"]
    if extra:
        print(f"Moco's own objective {extra[0]['moco_objective']:.6g}, "
              f"{extra[0]['iterations']} IPOPT iterations")
        ga = [r for r in rows if r["solver"] == "liftmj"]
        best = min(ga, key=lambda r: r["J"])
        gap = best["J"] / extra[0]["J"] - 1.0
        speed = extra[0]["wall_s"] / best["wall_s"]
        met = gap <= 0.05 and speed >= 5.0
        print(f"Goal (liftmj best basis within 5% of Moco's J at <= 1/5 its wall time): "
              f"{best['basis']}: J gap {100 * gap:+.1f}%, Moco/liftmj wall {speed:.1f}x "
              f"-> {'met' if met else 'not met'}")


def main(argv: list[str] | None = None) -> None:
    """Command line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--mesh-intervals", type=int, default=50)
    parser.add_argument("--tolerance", type=float, default=1e-4,
                        help="IPOPT convergence and constraint tolerance (Moco's default)")
    parser.add_argument("--no-refine", action="store_true", help="skip the refined rows")
    parser.add_argument("--no-moco", action="store_true", help="liftmj rows only")
    parser.add_argument("--json", metavar="PATH", help="also write the rows as JSON")
    args = parser.parse_args(argv)
    base = moment_task()
    rows: list[dict[str, Any]] = []
    for free in (False, True):
        for n in args.sizes:
            rows += liftmj_entries(base.replace(basis_size=n, free_end_acceleration=free),
                                   args.seed, not args.no_refine)
            print(f"  {rows[-1]['basis']}: done", flush=True)
    if not args.no_moco:
        rows.append(moco_entry(base, args.mesh_intervals, args.tolerance))
    print_table(rows)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
