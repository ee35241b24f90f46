"""Plain-text summaries (the command line's tables), from typed results: a result folder's
`ResultsFile`, a `Verification` and a `Comparison`."""

from __future__ import annotations

import textwrap

from liftmj.analysis import ergonomics
from liftmj.analysis.assess import format_value
from liftmj.analysis.compare import Comparison
from liftmj.analysis.verify import Verification
from liftmj.io.results import ResultsFile
from liftmj.records import Level


def verification(section: Verification) -> str:
    """The forward-dynamics check in a few lines."""
    lines = []
    for name, part in (("discrete", section.discrete), ("continuous", section.continuous),
                       ("strength_limited", section.strength_limited)):
        if part is None:
            continue
        line = (f"  {name:<17} {part.integrator:<20} h = {part.timestep_s * 1e3:.2f} ms"
                f"   max angle error {part.worst_deg:.3g} deg ({part.worst_joint})")
        shortfall = getattr(part, "first_shortfall_time_s", None)
        if shortfall is not None:
            line += (f"; falls 1 deg behind at {shortfall:.2f} s: the plan "
                     "needs more than the subject's strength")
        lines.append(line)
    saved = section.saved_files
    if saved is not None:
        lines.append(f"  saved files       moments vs model.xml {saved.moment_mismatch_rel:.2g} "
                     f"(relative), angles vs genes {saved.angle_mismatch_rad:.2g} rad: "
                     + ("consistent" if saved.passed else "INCONSISTENT"))
    verdict = "passed" if section.passed else "FAILED"
    return "verification: " + verdict + "\n" + "\n".join(lines)


def feasibility(data: ResultsFile) -> str:
    """Whether the lift keeps every constraint, in one line."""
    f = data.feasibility
    if f.feasible:
        return "feasible: every constraint within its tolerance"
    parts = [f"{name} {c.max_violation:.3g} {c.unit} at {c.at_s:.2f} s (tolerance {c.tolerance:g})"
             for name, c in f.constraints.items() if not c.ok]
    return "NOT FEASIBLE: " + "; ".join(parts)


def headline(data: ResultsFile) -> str:
    """The strength verdict in one line, naming the deciding joint and time."""
    return data.verdict.headline()


def table(data: ResultsFile, *, wall_s: float | None = None) -> str:
    """The summary printed after a lift: the verdict first, then the joints, low back, NIOSH
    and balance with the thresholds they are judged by, feasibility, the forward-dynamics
    verification, and last how the optimiser found it."""
    verdicts = data.verdict.joints
    rows = [headline(data), "",
            f"{'joint':<9}{'peak |M| N·m':>13}{'peak MUR':>10}{'at s':>6}{'strength':>15}"
            f"{'held':>6}{'fatigue':>9}{'net work J':>12}"]
    for j, row in data.joints.items():
        v = verdicts[j]
        rows.append(f"{j:<9}{row.peak_moment_Nm:>13.1f}{format_value(v.peak_mur, '.2f'):>10}"
                    f"{v.peak_mur_at_s:>6.2f}{v.strength:>15}{v.held_fraction:>6.0%}"
                    f"{'warn' if v.fatigue_warning else '-':>9}{row.net_work_J:>12.1f}")
    rows += textwrap.wrap(
        f"MUR = |moment| / strength. strength: unsafe above MUR 1 (1% tolerance) where the "
        f"strength data hold, indeterminate where only held values exceed it. held: share "
        f"of the lift on strength held at the edge of the measured angles or speeds. "
        f"fatigue: MUR above {ergonomics.FATIGUE_MUR:g} for {ergonomics.FATIGUE_DURATION_S:g} "
        f"s or longer (a modelling choice).", width=92, initial_indent="  ",
        subsequent_indent="  ")
    e = data.energy
    rows += ["", f"energy change {e.total_change_J:.1f} J (kinetic {e.kinetic_change_J:.1f}, "
             f"potential {e.potential_change_J:.1f}); joint work {e.joint_work_J:.1f} J"]
    lb = data.lowback
    rows.append(f"low back (L5/S1): peak moment {lb.peak_moment_Nm:.0f} N·m, compression "
                f"{lb.peak_compression_N:.0f} N, shear {lb.peak_shear_N:.0f} N: {lb.verdict} "
                f"(NIOSH action limit {lb.action_limit_N:.0f} N, maximum permissible "
                f"{lb.maximum_limit_N:.0f} N)")
    n = data.niosh
    if data.task.load.mass_kg == 0.0:  # e.g. a recorded bodyweight squat: not a NIOSH task
        index = "no load (the lifting index of a zero load is 0 in any posture)"
    else:
        index = (f"lifting index {format_value(n.origin.LI, '.2f')} at origin, "
                 f"{format_value(n.destination.LI, '.2f')} at destination (above 1: the load "
                 "exceeds the recommended weight limit)")
    rows.append(f"NIOSH: {index}; RWL {n.origin.RWL_kg:.1f} kg at origin, "
                f"{n.destination.RWL_kg:.1f} kg at destination")
    b = data.balance
    rows.append(f"balance: {b.verdict} (smallest margin inside the foot: centre of mass "
                f"{b.min_com_margin_m:.3f} m, of pressure {b.min_cop_margin_m:.3f} m)")
    rows.append(feasibility(data))
    if data.verification is not None:
        rows.append(verification(data.verification))
    measured = data.measured
    if measured is not None:
        kept = sum(c.kept for c in measured.cycles)
        rows += [*measured.assumed, *measured.notes, *measured.warnings]
        rows.append(f"measured: {measured.file}, {kept} of {len(measured.cycles)} lifts "
                    f"averaged ({measured.rate_hz:g} Hz)")
        return "\n".join(rows)
    opt = data.optimizer
    base = [level for level in opt.levels if not level.continuation]
    rounds = len(opt.levels) - len(base)
    levels = (f" (coarse to fine: GA at basis {base[0].basis_size}{_grid(base[0])}, then "
              "least squares at "
              + ", ".join(f"basis {lv.basis_size}{_grid(lv)}" for lv in base[1:]) + ")"
              ) if len(base) > 1 else ""
    finish = (opt.settings.finish_iterations if opt.settings is not None
              and not opt.settings.keeps_raw_result(len(base)) else None)
    more = (f", finished by at most {finish} L-BFGS-B iterations" if finish else "")
    more += (f", then {rounds} penalty-continuation round{'s' * (rounds > 1)}"
             if rounds else "")
    rows.append(f"optimiser: J = {data.J:.5g}; {opt.generations} generations{levels}{more}, "
                f"{opt.evaluations} evaluations, {opt.wall_s:.2f} s"
                + (f"; total {wall_s:.1f} s" if wall_s else ""))
    return "\n".join(rows)


def _grid(level: Level) -> str:
    """" on N samples" of a level (unknown in results written before levels had them)."""
    return "" if level.samples is None else f" on {level.samples} samples"


def comparison(data: Comparison) -> str:
    """The comparison as printed: kinematic and kinetic differences side by side."""
    rows = [f"{'':<9}{'angle difference (deg)':>24} | {'moment difference (N·m)':>24}"
            f" | {'peak |M| (N·m)':>18}",
            f"{'joint':<9}{'RMS':>12}{'peak':>12} | {'RMS':>12}{'peak':>12} | "
            f"{'measured':>9}{'predicted':>10}"]
    for joint, row in data.joints.items():
        a, m = row.angle_deg, row.moment_Nm
        rows.append(f"{joint:<9}{a.rms_difference:>12.2f}{a.peak_difference:>12.2f} | "
                    f"{m.rms_difference:>12.1f}{m.peak_difference:>12.1f} | "
                    f"{m.peak_measured:>9.1f}{m.peak_predicted:>10.1f}")
    j = data.J
    ratio = "" if j.ratio is None else f", ratio {j.ratio:.3g}"
    rows += ["", f"J measured {j.measured:.5g}, predicted {j.predicted:.5g}: "
             f"difference {j.difference:+.5g}{ratio}", data.note]
    return "\n".join(rows)
