"""Fit the paper's Eq. 2 strength polynomial to published strength surfaces.

Reads ``liftmj/data/strength_sources.toml`` (published numbers with sources) and writes
``liftmj/data/strength_coefficients.toml``: per gender, joint and moment direction, the
coefficients of

    S = scale * (b0 + b1 θ + b2 ω + b3 θ² + b4 ω² + b5 θ ω)

with θ the paper angle (rad), ω = d·θ̇ the concentric velocity (rad/s) of the muscle group
acting in direction d (+1: moment increases θ, −1: decreases it), scale = m g h for hip, knee
and ankle (Anderson et al. 2007 normalisation) and 1 N·m for shoulder and elbow. The paper's
Eq. 2 in θ̇ follows as β = (b0, b1, d·b2, b3, b4, d·b5). All strengths are ONE side; the
runtime code applies the both-sides factor.

Source surfaces:

* hip, knee, ankle: T/(m g h) = c1 cos(c2 (θa − c3)) f(ω), θa anatomical (rad). Concentric
  f as published. Eccentric (documented choice): Millard's plateau F = 1.1 + 0.2 c6 reached by
  the hyperbola f = 1 + (F − 1) u / (u + a), u = −ω, with a = (F − 1)/s so that the slope at
  ω = 0 equals the concentric one, s = (c5 − c4)/(2 c4 c5).
* shoulder, elbow: tabulated isometric torque times a Hill-type velocity factor
  f = (1 − ω/ωmax)/(1 + ω/(k ωmax)) (concentric) with k from the shoulder-flexion ratio
  f(50°/s) = 46.9/68.6, and the eccentric hyperbola above with its plateau F fixed by
  f(−50°/s) = 75.3/68.6 for shoulder flexion (slope-continuous at 0). k and F are used for all
  four arm directions; a = (F − 1)/s per direction, s = (1 + 1/k)/ωmax.

Angle ranges: hip/knee/ankle = AAOS range of motion ∩ the range where the cosine is at least
cos_min of its peak (c3 ± acos(cos_min)/c2, a documented choice in the sources file);
shoulder/elbow = the tabulated angles. Velocity ranges from the sources file.
Weighted least squares with trapezoid weights (continuous L2 over the fit rectangle).

Usage::

    python scripts/fit_strength.py            # refit and write the coefficients file
    python scripts/fit_strength.py --check    # exit 1 if the shipped file is stale
"""

from __future__ import annotations

import argparse
import math
import sys
import tomllib
from pathlib import Path

import numpy as np
import tomli_w

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ROOT / "liftmj" / "data" / "strength_sources.toml"
COEFFICIENTS = ROOT / "liftmj" / "data" / "strength_coefficients.toml"
JOINTS = ("ankle", "knee", "hip", "shoulder", "elbow")
LEG_JOINTS = ("ankle", "knee", "hip")
GENDERS = ("male", "female")
CHECK_ATOL = 1e-9


# ----------------------------------------------------------------------------------------
# velocity factors
# ----------------------------------------------------------------------------------------
def eccentric_hyperbola(omega: np.ndarray, plateau: float, slope0: float) -> np.ndarray:
    """Eccentric factor 1 + (F − 1) u/(u + a), u = −ω ≥ 0, slope −slope0 at ω = 0."""
    a = (plateau - 1.0) / slope0
    u = np.maximum(-omega, 0.0)
    return 1.0 + (plateau - 1.0) * u / (u + a)


def anderson_velocity(omega: np.ndarray, c4: float, c5: float, c6: float,
                      ecc: dict) -> np.ndarray:
    """Anderson et al. (2007) f(ω): published concentric side, documented eccentric side."""
    w = np.maximum(omega, 0.0)
    con = (2 * c4 * c5 + w * (c5 - 3 * c4)) / (2 * c4 * c5 + w * (2 * c5 - 4 * c4))
    plateau = ecc["plateau_base"] + ecc["plateau_c6_gain"] * c6
    slope0 = (c5 - c4) / (2 * c4 * c5)
    return np.where(omega >= 0, con, eccentric_hyperbola(omega, plateau, slope0))


def arm_velocity_params(src: dict) -> tuple[float, float]:
    """Hill curvature k and eccentric plateau F from the shoulder-flexion ratios."""
    av = src["arm_velocity"]
    w0 = math.radians(av["test_speed_deg_s"])
    r_con = av["concentric_Nm"] / av["isometric_Nm"]
    r_ecc = av["eccentric_Nm"] / av["isometric_Nm"]
    wmax = av["omega_max_rad_s"]["shoulder_flex"]
    x = w0 / wmax
    # (1 − x)/(1 + x/k) = r_con  ->  k = x / ((1 − x)/r_con − 1)
    k = x / ((1.0 - x) / r_con - 1.0)
    s = (1.0 + 1.0 / k) / wmax
    # 1 + s a u/(u + a) = r_ecc  ->  a = (r_ecc − 1) u / (s u − (r_ecc − 1))
    a = (r_ecc - 1.0) * w0 / (s * w0 - (r_ecc - 1.0))
    plateau = 1.0 + s * a
    return k, plateau


def arm_velocity(omega: np.ndarray, wmax: float, k: float, plateau: float) -> np.ndarray:
    """Hill-type arm velocity factor (concentric hyperbola, eccentric plateau hyperbola)."""
    x = np.maximum(omega, 0.0) / wmax
    con = (1.0 - x) / (1.0 + x / k)
    slope0 = (1.0 + 1.0 / k) / wmax
    return np.where(omega >= 0, con, eccentric_hyperbola(omega, plateau, slope0))


# ----------------------------------------------------------------------------------------
# source surfaces on the fit grid
# ----------------------------------------------------------------------------------------
def to_paper(anat_rad: np.ndarray, conv: dict) -> np.ndarray:
    """Anatomical angle (rad) -> paper angle (rad): θ = (anat − offset)/sign."""
    return (anat_rad - math.radians(conv["offset_deg"])) / conv["sign"]


def to_anatomical(theta: np.ndarray, conv: dict) -> np.ndarray:
    """Paper angle (rad) -> anatomical angle (rad)."""
    return math.radians(conv["offset_deg"]) + conv["sign"] * theta


def trapezoid_weights(x: np.ndarray) -> np.ndarray:
    """Trapezoid-rule quadrature weights of the sorted abscissae x."""
    dx = np.diff(x)
    w = np.zeros_like(x)
    w[:-1] += dx / 2
    w[1:] += dx / 2
    return w


def leg_surface(src: dict, joint: str, muscle: str, sex: str) -> dict:
    """Anderson surface (normalised by m g h) on its fit grid, paper angle θ."""
    (row,) = [r for r in src["anderson2007"]
              if r["joint"] == joint and r["direction"] == muscle and r["sex"] == sex]
    c1, c2, c3, c4, c5, c6 = row["c"]
    conv = src["convention"][joint]
    rom = np.radians(src["rom_deg"][joint])
    half = math.acos(src["anderson2007_angle_window"]["cos_min"]) / c2
    lo_a, hi_a = max(rom[0], c3 - half), min(rom[1], c3 + half)
    th_ends = np.sort(to_paper(np.array([lo_a, hi_a]), conv))
    theta = np.linspace(th_ends[0], th_ends[1], src["fit_grid"]["n_theta"])
    omega = np.linspace(*src["fit_omega_rad_s"][joint], src["fit_grid"]["n_omega"])
    tt, ww = np.meshgrid(theta, omega, indexing="ij")
    ang = np.cos(c2 * (to_anatomical(tt, conv) - c3))
    s = c1 * ang * anderson_velocity(ww, c4, c5, c6, src["anderson2007_eccentric"])
    peak = c1 * float(np.max(np.cos(c2 * (to_anatomical(
        np.clip(to_paper(np.array(c3), conv), *th_ends), conv) - c3))))
    source = (f"Anderson, Madigan & Nussbaum 2007 Table 3, {joint} {muscle} {sex} 18-25, "
              "c = " + ", ".join(f"{v:g}" for v in row["c"]))
    return dict(theta=theta, omega=omega, S=s, peak=peak, scale="mgh", source=source,
                ratio=1.0)


def arm_surface(src: dict, joint: str, muscle: str, sex: str) -> dict:
    """Tabulated arm isometric torque (N·m) × Hill-type velocity factor, paper angle θ."""
    tab = src["isometric"][joint][muscle]
    conv = src["convention"][joint]
    theta = to_paper(np.radians(tab["angle_deg"]), conv)
    order = np.argsort(theta)
    theta = theta[order]
    torque = np.asarray(tab["torque_Nm"], float)[order]
    k, plateau = arm_velocity_params(src)
    wmax = src["arm_velocity"]["omega_max_rad_s"][f"{joint}_{muscle}"]
    omega = np.linspace(*src["fit_omega_rad_s"][joint], src["fit_grid"]["n_omega"])
    ratio = 1.0 if sex == "male" else src["female_to_male_ratio"][f"{joint}_{muscle}"]
    s = ratio * torque[:, None] * arm_velocity(omega[None, :], wmax, k, plateau)
    source = (f"{tab['source']}; velocity factor Hill k = {k:.6g}, eccentric plateau "
              f"{plateau:.6g}, omega_max {wmax:g} rad/s")
    if sex == "female":
        source += f"; female = male x {ratio:g} (REFERENCE §3c)"
    return dict(theta=theta, omega=omega, S=s, peak=ratio * float(torque.max()),
                scale="absolute", source=source, ratio=ratio)


def design(theta: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Eq. 2 regressors (1, θ, ω, θ², ω², θω), shape (..., 6)."""
    return np.stack([np.ones_like(theta), theta, omega, theta**2, omega**2, theta * omega], -1)


def fit_surface(surf: dict, floor_fraction: float, report_mgh: float) -> dict:
    """Weighted least-squares fit of Eq. 2 to one surface; returns the TOML entry."""
    tt, ww = np.meshgrid(surf["theta"], surf["omega"], indexing="ij")
    wts = np.outer(trapezoid_weights(surf["theta"]), trapezoid_weights(surf["omega"]))
    a = design(tt, ww).reshape(-1, 6)
    y = surf["S"].ravel()
    sw = np.sqrt(wts.ravel())
    beta, *_ = np.linalg.lstsq(a * sw[:, None], y * sw, rcond=None)
    peak = surf["peak"]
    fitted = np.maximum(a @ beta, floor_fraction * peak)  # as evaluated at run time
    err = fitted - y
    max_err = float(np.max(np.abs(err)))
    rms_err = float(np.sqrt(np.mean(err**2)))
    to_nm = report_mgh if surf["scale"] == "mgh" else 1.0
    return {
        "source": surf["source"],
        "scale": surf["scale"],
        "beta": [float(b) for b in beta],
        "theta_range_rad": [float(surf["theta"][0]), float(surf["theta"][-1])],
        "omega_range_rad_s": [float(surf["omega"][0]), float(surf["omega"][-1])],
        "peak": float(peak),
        "floor": float(floor_fraction * peak),
        "max_err": max_err,
        "rms_err": rms_err,
        "max_err_pct_peak": 100.0 * max_err / peak,
        "rms_err_pct_peak": 100.0 * rms_err / peak,
        "max_err_Nm_report": max_err * to_nm,
        "rms_err_Nm_report": rms_err * to_nm,
    }


def fit_all(src: dict) -> dict:
    """Fit every gender, joint and direction; return the coefficients document."""
    meta = src["meta"]
    rep = src["report_subject"]
    report_mgh = rep["mass_kg"] * meta["g"] * rep["stature_m"]
    fits: dict = {}
    for sex in GENDERS:
        fits[sex] = {}
        for joint in JOINTS:
            conv = src["convention"][joint]
            fits[sex][joint] = {}
            for dname, sign in (("positive", 1), ("negative", -1)):
                muscle = conv[f"{dname}_moment"]
                maker = leg_surface if joint in LEG_JOINTS else arm_surface
                surf = maker(src, joint, muscle, sex)
                entry = {"muscle": muscle, "direction_sign": sign}
                entry.update(fit_surface(surf, meta["floor_fraction"], report_mgh))
                fits[sex][joint][dname] = entry
    return {
        "meta": {
            "generated_by": "scripts/fit_strength.py from liftmj/data/strength_sources.toml",
            "do_not_edit": "regenerate with `python scripts/fit_strength.py`",
            "model": ("S = scale * (b0 + b1*theta + b2*omega + b3*theta^2 + b4*omega^2 "
                      "+ b5*theta*omega); theta = paper angle (rad); omega = direction_sign * "
                      "theta_dot (rad/s, concentric +); scale = 'mgh' -> body weight (N) x "
                      "stature (m), 'absolute' -> N*m. ONE side: multiply by sides_factor."),
            "units": ("max_err/rms_err/peak/floor in fit units (mgh-normalised or N*m); "
                      "*_Nm_report: N*m, one side, for the report subject"),
            "g": meta["g"],
            "sides_factor": meta["sides_factor"],
            "floor_fraction": meta["floor_fraction"],
            "report_subject_mass_kg": rep["mass_kg"],
            "report_subject_stature_m": rep["stature_m"],
        },
        "age_factor": dict(src["age_factor"]),
        "fits": fits,
    }


def error_table(doc: dict) -> str:
    """Human-readable fit-error table."""
    rep = doc["meta"]
    lines = [f"Fit error of Eq. 2 (one side; N*m for {rep['report_subject_mass_kg']:g} kg, "
             f"{rep['report_subject_stature_m']:g} m at hip/knee/ankle)",
             f"{'sex':6} {'joint':8} {'muscle':11} {'peak Nm':>8} {'max Nm':>7} {'rms Nm':>7} "
             f"{'max %':>6} {'rms %':>6}"]
    mgh = rep["report_subject_mass_kg"] * rep["g"] * rep["report_subject_stature_m"]
    for sex, joints in doc["fits"].items():
        for joint, dirs in joints.items():
            for e in dirs.values():
                pk = e["peak"] * (mgh if e["scale"] == "mgh" else 1.0)
                lines.append(f"{sex:6} {joint:8} {e['muscle']:11} {pk:8.1f} "
                             f"{e['max_err_Nm_report']:7.1f} {e['rms_err_Nm_report']:7.1f} "
                             f"{e['max_err_pct_peak']:6.1f} {e['rms_err_pct_peak']:6.1f}")
    return "\n".join(lines)


def max_difference(a: object, b: object, path: str = "") -> tuple[float, str]:
    """Largest numeric difference between two TOML documents (inf on structural change)."""
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return math.inf, f"{path}: keys {sorted(set(a) ^ set(b))}"
        worst = (0.0, "")
        for key in a:
            worst = max(worst, max_difference(a[key], b[key], f"{path}.{key}"),
                        key=lambda t: t[0])
        return worst
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return math.inf, f"{path}: length"
        worst = (0.0, "")
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            worst = max(worst, max_difference(x, y, f"{path}[{i}]"), key=lambda t: t[0])
        return worst
    if isinstance(a, bool) or isinstance(b, bool) or isinstance(a, str) or isinstance(b, str):
        return (0.0, "") if a == b else (math.inf, f"{path}: {a!r} != {b!r}")
    return abs(float(a) - float(b)), path


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sources", type=Path, default=SOURCES)
    parser.add_argument("--output", type=Path, default=COEFFICIENTS)
    parser.add_argument("--check", action="store_true",
                        help="compare a fresh fit with --output; exit 1 if they differ")
    args = parser.parse_args(argv)
    with open(args.sources, "rb") as fh:
        doc = fit_all(tomllib.load(fh))
    print(error_table(doc))
    if args.check:
        with open(args.output, "rb") as fh:
            shipped = tomllib.load(fh)
        diff, where = max_difference(doc, shipped)
        if diff > CHECK_ATOL:
            print(f"STALE: {args.output} differs from a fresh fit at {where} (|diff| = {diff:g});"
                  " regenerate with `python scripts/fit_strength.py`", file=sys.stderr)
            return 1
        print(f"OK: {args.output} matches a fresh fit (max |diff| = {diff:.3g})")
        return 0
    header = ("# GENERATED by scripts/fit_strength.py from strength_sources.toml. Do not edit;\n"
              "# regenerate with `python scripts/fit_strength.py`. Sources are named per fit.\n")
    args.output.write_text(header + tomli_w.dumps(doc), encoding="utf-8")
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
