"""Plain-text summaries of a result (the command line's tables), from results.json content."""

from __future__ import annotations

from typing import Any

from liftmj.task import JOINTS


def _fmt(value: Any, spec: str = ".3g") -> str:
    return "n/a" if value is None else format(value, spec)


def verification(section: dict[str, Any]) -> str:
    """The forward-dynamics check in a few lines."""
    lines = []
    for name in ("discrete", "continuous", "strength_limited"):
        if name not in section:
            continue
        part = section[name]
        worst = max(part["max_error_deg"].values())
        line = (f"  {name:<17} {part['integrator']:<20} h = {part['timestep_s'] * 1e3:.2f} ms"
                f"   max angle error {worst:.3g} deg ({part['worst_joint']})")
        if part.get("first_shortfall_time_s") is not None:
            line += (f"; falls 1 deg behind at {part['first_shortfall_time_s']:.2f} s: the plan "
                     "needs more than the subject's strength")
        lines.append(line)
    if "saved_files" in section:
        saved = section["saved_files"]
        lines.append(f"  saved files       moments vs model.xml {saved['moment_mismatch_rel']:.2g} "
                     f"(relative), angles vs genes {saved['angle_mismatch_rad']:.2g} rad: "
                     + ("consistent" if saved["passed"] else "INCONSISTENT"))
    verdict = "passed" if section["passed"] else "FAILED"
    return "verification: " + verdict + "\n" + "\n".join(lines)


def table(data: dict[str, Any], *, wall_s: float | None = None) -> str:
    """The summary table printed after a lift."""
    joints = data["joints"]
    verdicts = data.get("verdict", {}).get("joints", {})
    rows = [f"J = {data['J']:.5g}   (" + ", ".join(
        f"{k} {v:.3g}" for k, v in data["terms"].items()) + ")",
        "",
        f"{'joint':<9}{'peak |M| N·m':>13}{'peak MUR':>10}{'safe':>6}{'fatigue':>9}"
        f"{'net work J':>12}"]
    for j in JOINTS:
        row = joints[j]
        fatigue = verdicts.get(j, {}).get("fatigue_warning")
        rows.append(f"{j:<9}{row['peak_moment_Nm']:>13.1f}{row['peak_mur']:>10.2f}"
                    f"{'yes' if row['safe'] else 'NO':>6}"
                    f"{('warn' if fatigue else '-') if fatigue is not None else 'n/a':>9}"
                    f"{row['net_work_J']:>12.1f}")
    e = data["energy"]
    rows += ["", f"energy change {e['total_change_J']:.1f} J (kinetic {e['kinetic_change_J']:.1f}, "
             f"potential {e['potential_change_J']:.1f}); joint work {e['joint_work_J']:.1f} J"]
    if "lowback" in data:
        lb = data["lowback"]
        rows.append(f"low back (hip-level L5/S1 estimate): peak compression "
                    f"{lb['peak_compression_N']:.0f} N, shear {lb['peak_shear_N']:.0f} N: "
                    f"{lb['verdict']}")
    if "niosh" in data:
        n = data["niosh"]
        rows.append(f"NIOSH: lifting index {_fmt(n['origin']['LI'], '.2f')} at origin "
                    f"(RWL {n['origin']['RWL_kg']:.1f} kg), "
                    f"{_fmt(n['destination']['LI'], '.2f')} at destination "
                    f"(RWL {n['destination']['RWL_kg']:.1f} kg)")
    if "balance" in data:
        b = data["balance"]
        rows.append(f"balance: {b['verdict']} (smallest margin: COM {b['min_com_margin_m']:.3f} m,"
                    f" COP {b['min_cop_margin_m']:.3f} m)")
    edge = data.get("verdict", {}).get("strength_at_edge_joints")
    if edge:
        rows.append("note: strength held at the edge of its measured range at the "
                    + ", ".join(edge) + " (see strength_at_edge_fraction in results.json)")
    if "verification" in data:
        rows.append(verification(data["verification"]))
    opt = data["optimizer"]
    sizes = [level["basis_size"] for level in opt.get("levels", [])]
    levels = (f" (coarse to fine: GA at {sizes[0]} genes per joint, then least squares at "
              + ", ".join(map(str, sizes[1:])) + ")") if len(sizes) > 1 else ""
    rows.append(f"optimiser: {opt['generations']} generations{levels}, {opt['evaluations']} "
                f"evaluations, {opt['wall_s']:.2f} s"
                + (f"; total {wall_s:.1f} s" if wall_s else ""))
    return "\n".join(rows)
