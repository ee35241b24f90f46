"""Ergonomic assessment of a lift: NIOSH lifting equation, L5/S1 load, balance, joint verdicts.

Pure numpy arithmetic on quantities the simulation has already computed; no MuJoCo here. All
published numbers come from `liftmj/data/niosh.toml` (REFERENCE.md §5, which cites Waters et
al. 1993 and the NIOSH 94-110 Applications Manual); the numbers under `[choices]` in that file
are modelling choices of liftmj and are marked as such.

Documented choices (each also stated where it is implemented):

* FM between tabulated frequencies is linearly interpolated between the two nearest rows, the
  rule of the Applications Manual (p. 7, Example 7). A frequency below 0.2 lifts/min uses the
  0.2 row (Table 5 footnote). Above the highest frequency with a non-zero FM in the column,
  FM = 0 (the manual: "lifting above the maximum frequency results in a RWL of 0"); liftmj does
  not interpolate towards a 0 cell. Above 15 lifts/min FM = 0 (the ">15" row).
* FM is read with V at the origin of the lift, also for the destination (manual p. 15); CM is
  read with V of the point being evaluated (manual Example 4).
* Duration categories: ``duration_h <= 1`` is "≤1 h", ``1 < duration_h <= 2`` is "1–2 h",
  ``2 < duration_h <= 8`` is "2–8 h"; more than 8 h is outside the method and rejected. The
  recovery-time conditions of the categories are the caller's responsibility.
* V below the floor (V < 0, which the model can produce when the hand centre dips a few cm
  below floor level) is taken as V = 0: the method limits V to the floor and has no rule below
  it. Negative H, D, A or F are rejected.
* The lifting index is infinite when the RWL is 0; `NioshResult.to_dict` writes it as ``None``
  (JSON ``null``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tomllib
from importlib import resources
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liftmj.task import JOINTS

__all__ = [
    "Balance",
    "LowBack",
    "NioshPoint",
    "NioshResult",
    "balance",
    "joint_verdicts",
    "lowback",
    "multipliers",
    "niosh",
    "table",
    "upper_body_weight_N",
]

VERDICT_BELOW_ACTION = "below action limit"
VERDICT_ABOVE_ACTION = "above action limit"
VERDICT_ABOVE_MAXIMUM = "above maximum permissible limit"
VERDICT_STABLE = "stable"
VERDICT_COP_OUT = "centre of pressure leaves the foot"
VERDICT_COM_OUT = "centre of mass outside the base of support"


@functools.cache
def table() -> dict[str, Any]:
    """The ergonomics data file `liftmj/data/niosh.toml`, parsed (cached; treat as read-only)."""
    text = resources.files("liftmj").joinpath("data/niosh.toml").read_text("utf-8")
    return tomllib.loads(text)


def _finite(name: str, value: float, *, low: float | None = None) -> float:
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if low is not None and x < low:
        raise ValueError(f"{name} must be >= {low:g}, got {x:g}")
    return x


# ---------------------------------------------------------------------------------------------
# NIOSH revised lifting equation
# ---------------------------------------------------------------------------------------------


def _hm(H_cm: float) -> float:
    t = table()["niosh"]["horizontal"]
    if H_cm > t["max_cm"]:
        return 0.0
    return t["numerator_cm"] / max(H_cm, t["min_cm"])


def _vm(V_cm: float) -> float:
    t = table()["niosh"]["vertical"]
    if V_cm > t["max_cm"]:
        return 0.0
    return 1.0 - t["slope_per_cm"] * abs(V_cm - t["optimum_cm"])


def _dm(D_cm: float) -> float:
    t = table()["niosh"]["distance"]
    if D_cm > t["max_cm"]:
        return 0.0
    return t["intercept"] + t["numerator_cm"] / max(D_cm, t["min_cm"])


def _am(A_deg: float) -> float:
    t = table()["niosh"]["asymmetry"]
    if A_deg > t["max_deg"]:
        return 0.0
    return 1.0 - t["slope_per_deg"] * A_deg


def _duration_label(duration_h: float) -> str:
    t = table()["niosh"]["frequency"]
    for upper, label in zip(t["duration_upper_h"], t["duration_labels"], strict=True):
        if duration_h <= upper:
            return str(label)
    raise ValueError(
        f"duration_h must be at most {t['duration_upper_h'][-1]:g} h (the NIOSH method covers "
        f"work durations up to 8 h), got {duration_h:g}"
    )


def _fm(frequency_per_min: float, duration_h: float, V_cm: float) -> float:
    """Frequency multiplier from the table, interpolated between rows (see the module notes)."""
    t = table()["niosh"]["frequency"]
    side = "v_below_split" if V_cm < t["v_split_cm"] else "v_at_or_above_split"
    values = np.asarray(t[side][_duration_label(duration_h)], dtype=float)
    rows = np.asarray(t["rows_per_min"], dtype=float)
    f = max(frequency_per_min, float(rows[0]))  # "<= 0.2" row
    if f > rows[-1]:
        return float(t["above_last_row"])  # the ">15" row
    i = int(np.searchsorted(rows, f, side="left"))  # rows[i] >= f
    if rows[i] == f:
        return float(values[i])
    lo, hi = float(values[i - 1]), float(values[i])
    if hi == 0.0:
        # Above the column's maximum frequency: RWL = 0 (choice: no interpolation towards 0).
        return 0.0
    w = (f - rows[i - 1]) / (rows[i] - rows[i - 1])
    return lo + float(w) * (hi - lo)


def _cm(coupling: str, V_cm: float) -> float:
    t = table()["niosh"]["coupling"]
    names = [k for k in t if k != "v_split_cm"]
    if coupling not in names:
        raise ValueError(f"coupling must be one of {names}, got {coupling!r}")
    below, at_or_above = t[coupling]
    return float(below if V_cm < t["v_split_cm"] else at_or_above)


def multipliers(
    *,
    H_cm: float,
    V_cm: float,
    D_cm: float,
    A_deg: float = 0.0,
    frequency_per_min: float,
    duration_h: float,
    coupling: str,
    V_frequency_cm: float | None = None,
) -> dict[str, float]:
    """The six multipliers of the revised NIOSH lifting equation at one hand location.

    HM = 25/H (1 if H < 25 cm, 0 if H > 63 cm); VM = 1 − 0.003|V − 75| (0 if V > 175 cm; V < 0
    is taken as the floor, V = 0); DM = 0.82 + 4.5/D (1 if D < 25 cm, 0 if D > 175 cm);
    AM = 1 − 0.0032A (0 if A > 135°); FM from the frequency table (V < 75 / V ≥ 75 columns,
    linear interpolation between rows, ≤0.2 row below 0.2 lifts/min, 0 above the column's
    maximum frequency); CM from the coupling table (V < 75 / V ≥ 75).

    Args:
        H_cm: Horizontal distance of the hands from the mid-point between the ankles (cm, ≥ 0).
        V_cm: Height of the hands above the floor (cm).
        D_cm: Vertical travel distance of the lift (cm, ≥ 0).
        A_deg: Asymmetry angle (degrees, ≥ 0); 0 for liftmj's sagittal lifts.
        frequency_per_min: Lifts per minute (≥ 0).
        duration_h: Work duration (h, > 0 and ≤ 8): ≤1, 1–2 or 2–8 h category.
        coupling: ``"good"``, ``"fair"`` or ``"poor"``.
        V_frequency_cm: Height (cm) that selects the FM column. The method reads FM with V at the
            origin of the lift; pass the origin's V when evaluating the destination. Defaults
            to ``V_cm``.

    Returns:
        ``{"HM", "VM", "DM", "AM", "FM", "CM"}``, each a dimensionless float in [0, 1].

    Raises:
        ValueError: For non-finite or negative H, D, A, frequency, a duration outside (0, 8] h,
            or an unknown coupling.
    """
    H = _finite("H_cm", H_cm, low=0.0)
    V = max(_finite("V_cm", V_cm), 0.0)
    D = _finite("D_cm", D_cm, low=0.0)
    A = _finite("A_deg", A_deg, low=0.0)
    f = _finite("frequency_per_min", frequency_per_min, low=0.0)
    d_h = _finite("duration_h", duration_h)
    if d_h <= 0.0:
        raise ValueError(f"duration_h must be > 0, got {d_h:g}")
    V_f = V if V_frequency_cm is None else max(_finite("V_frequency_cm", V_frequency_cm), 0.0)
    return {
        "HM": _hm(H),
        "VM": _vm(V),
        "DM": _dm(D),
        "AM": _am(A),
        "FM": _fm(f, d_h, V_f),
        "CM": _cm(coupling, V),
    }


@dataclasses.dataclass(frozen=True)
class NioshPoint:
    """The NIOSH equation evaluated at one end of the lift.

    Attributes:
        H_cm: Horizontal hand distance used (cm).
        V_cm: Hand height used (cm; a height below the floor is reported as 0).
        HM: Horizontal multiplier.
        VM: Vertical multiplier.
        DM: Distance multiplier.
        AM: Asymmetry multiplier.
        FM: Frequency multiplier (read with V at the origin).
        CM: Coupling multiplier (read with this point's V).
        RWL_kg: Recommended weight limit, LC·HM·VM·DM·AM·FM·CM (kg).
        LI: Lifting index, load / RWL (``inf`` when RWL = 0).
    """

    H_cm: float
    V_cm: float
    HM: float
    VM: float
    DM: float
    AM: float
    FM: float
    CM: float
    RWL_kg: float
    LI: float

    def to_dict(self) -> dict[str, float | None]:
        """Plain floats for JSON; an infinite LI becomes ``None``."""
        out: dict[str, float | None] = {
            f.name: float(getattr(self, f.name)) for f in dataclasses.fields(self)
        }
        if not math.isfinite(self.LI):
            out["LI"] = None
        return out


@dataclasses.dataclass(frozen=True)
class NioshResult:
    """The revised NIOSH lifting equation at the origin and the destination of a lift.

    Attributes:
        origin: Evaluation at the origin.
        destination: Evaluation at the destination.
        D_cm: Vertical travel distance, |V_destination − V_origin| (cm).
        frequency_per_min: Lifts per minute.
        duration_h: Work duration (h).
        coupling: Coupling class.
        load_kg: Mass of the load (kg).
    """

    origin: NioshPoint
    destination: NioshPoint
    D_cm: float
    frequency_per_min: float
    duration_h: float
    coupling: str
    load_kg: float

    @property
    def lifting_index(self) -> float:
        """The larger of the two lifting indices (the lower RWL governs; ``inf`` if RWL = 0)."""
        return max(self.origin.LI, self.destination.LI)

    def to_dict(self) -> dict[str, Any]:
        """The results.json block: ``origin``, ``destination``, ``D_cm``, ``frequency_per_min``,
        ``duration_h``, ``coupling`` (an infinite LI is written as ``None``)."""
        return {
            "origin": self.origin.to_dict(),
            "destination": self.destination.to_dict(),
            "D_cm": float(self.D_cm),
            "frequency_per_min": float(self.frequency_per_min),
            "duration_h": float(self.duration_h),
            "coupling": self.coupling,
        }


def niosh(
    *,
    load_kg: float,
    origin_H_cm: float,
    origin_V_cm: float,
    dest_H_cm: float,
    dest_V_cm: float,
    frequency_per_min: float,
    duration_h: float,
    coupling: str,
    A_deg: float = 0.0,
) -> NioshResult:
    """RWL and lifting index at the origin and destination of a lift (NIOSH 94-110).

    RWL = LC·HM·VM·DM·AM·FM·CM with LC = 23 kg, LI = load / RWL (``inf`` if RWL = 0). D is
    |V_dest − V_origin| and is the same at both ends; FM is read with the origin's V at both
    ends, CM with each end's own V (see `multipliers`).

    Args:
        load_kg: Mass of the load (kg, ≥ 0).
        origin_H_cm: Horizontal hand distance at the origin (cm, ≥ 0).
        origin_V_cm: Hand height at the origin (cm; below 0 is taken as the floor).
        dest_H_cm: Horizontal hand distance at the destination (cm, ≥ 0).
        dest_V_cm: Hand height at the destination (cm; below 0 is taken as the floor).
        frequency_per_min: Lifts per minute.
        duration_h: Work duration (h, in (0, 8]).
        coupling: ``"good"``, ``"fair"`` or ``"poor"``.
        A_deg: Asymmetry angle (degrees), the same at both ends; 0 for a sagittal lift.

    Returns:
        The evaluation at both ends.
    """
    load = _finite("load_kg", load_kg, low=0.0)
    V_o = max(_finite("origin_V_cm", origin_V_cm), 0.0)
    V_d = max(_finite("dest_V_cm", dest_V_cm), 0.0)
    D = abs(V_d - V_o)
    lc = float(table()["niosh"]["load_constant_kg"])

    def point(H: float, V: float) -> NioshPoint:
        m = multipliers(
            H_cm=H,
            V_cm=V,
            D_cm=D,
            A_deg=A_deg,
            frequency_per_min=frequency_per_min,
            duration_h=duration_h,
            coupling=coupling,
            V_frequency_cm=V_o,
        )
        rwl = lc * m["HM"] * m["VM"] * m["DM"] * m["AM"] * m["FM"] * m["CM"]
        # LI = load / RWL; infinite when RWL = 0 (0 for no load).
        li = load / rwl if rwl > 0.0 else (math.inf if load > 0.0 else 0.0)
        return NioshPoint(H_cm=float(H), V_cm=V, **m, RWL_kg=rwl, LI=li)

    return NioshResult(
        origin=point(_finite("origin_H_cm", origin_H_cm, low=0.0), V_o),
        destination=point(_finite("dest_H_cm", dest_H_cm, low=0.0), V_d),
        D_cm=D,
        frequency_per_min=float(frequency_per_min),
        duration_h=float(duration_h),
        coupling=coupling,
        load_kg=load,
    )


# ---------------------------------------------------------------------------------------------
# Low back (L5/S1), single equivalent extensor
# ---------------------------------------------------------------------------------------------


def _series(name: str, x: ArrayLike, ndim: int = 1) -> NDArray[np.float64]:
    a = np.array(x, dtype=float)  # a copy, so the result's arrays are its own
    if a.ndim != ndim:
        raise ValueError(f"{name} must be {ndim}-D, got shape {a.shape}")
    if a.shape[0] == 0:
        raise ValueError(f"{name} must not be empty")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    a.flags.writeable = False
    return a


def upper_body_weight_N(body_mass_kg: float) -> float:  # noqa: N802 (unit suffix)
    """Weight of the body above L5/S1 (N): 0.536 of body weight (Winter HAT 0.678 − pelvis 0.142).

    Args:
        body_mass_kg: Body mass (kg).

    Returns:
        0.536 · body_mass_kg · 9.81 (N).
    """
    t = table()["lowback"]["upper_body"]
    m = _finite("body_mass_kg", body_mass_kg, low=0.0)
    return float(t["above_l5s1_fraction"]) * m * float(t["gravity_m_s2"])


@dataclasses.dataclass(frozen=True, eq=False)
class LowBack:
    """L5/S1 compression and shear over a lift.

    Attributes:
        compression_N: Compression force at each sample, (k,) N.
        shear_N: Shear force at each sample, (k,) N; its sign follows the trunk inclination's.
        peak_compression_N: Largest compression (N).
        peak_shear_N: Largest shear magnitude, max |shear_N| (N).
        action_limit_N: NIOSH action limit (3400 N).
        maximum_limit_N: NIOSH maximum permissible limit (6400 N).
        verdict: ``"below action limit"`` (peak < 3400 N), ``"above action limit"``
            (3400 ≤ peak < 6400 N) or ``"above maximum permissible limit"`` (peak ≥ 6400 N).
        moment_used: Which moment the estimate rests on, in words.
    """

    compression_N: NDArray[np.float64]  # noqa: N815
    shear_N: NDArray[np.float64]  # noqa: N815
    peak_compression_N: float  # noqa: N815
    peak_shear_N: float  # noqa: N815
    action_limit_N: float  # noqa: N815
    maximum_limit_N: float  # noqa: N815
    verdict: str
    moment_used: str

    def to_dict(self) -> dict[str, Any]:
        """Summary for results.json (no time series)."""
        return {
            "peak_compression_N": float(self.peak_compression_N),
            "peak_shear_N": float(self.peak_shear_N),
            "action_limit_N": float(self.action_limit_N),
            "maximum_limit_N": float(self.maximum_limit_N),
            "verdict": self.verdict,
            "moment_used": self.moment_used,
        }


_DEFAULT_MOMENT_USED = (
    "net hip moment, extensor positive (the 5-link model lumps the spine into the trunk: a "
    "hip-level estimate of L5/S1); flexor moments give no extensor force"
)


def lowback(
    *,
    moment_Nm: ArrayLike,
    trunk_angle_from_vertical_rad: ArrayLike,
    upper_body_weight_N: float,
    load_weight_N: float,
    moment_used: str = _DEFAULT_MOMENT_USED,
) -> LowBack:
    """L5/S1 compression and shear with a single equivalent extensor (Chaffin style).

    Fm = max(M, 0) / E with E = 0.05 m; compression = Fm + (W_upper + W_load)·cos(θ);
    shear = (W_upper + W_load)·sin(θ), θ the trunk inclination from vertical.

    The planar 5-link model has no lumbar joint: the spine is lumped into the trunk segment,
    which turns about the hip. The moment the caller passes is therefore the net hip moment
    (extensor positive, liftmj's convention), and the result is a hip-level estimate of the
    L5/S1 load, not a lumbar-joint computation. The extensor muscles can only pull, so a net
    flexor moment (M < 0) contributes no extensor force (Fm = 0); compression then comes from
    the weights alone. The load weight is applied along the trunk axis like the upper body's,
    as in the simple model of REFERENCE §5.

    Args:
        moment_Nm: Net hip moment, extensor positive, (k,) N·m.
        trunk_angle_from_vertical_rad: Trunk inclination from vertical, (k,) rad (forward
            positive by the caller's convention; only cos and sin enter).
        upper_body_weight_N: Weight of the body above L5/S1 (N); see `upper_body_weight_N`.
        load_weight_N: Weight of the load in the hands (N).
        moment_used: Description of the moment, copied to the result.

    Returns:
        Time series, peaks and the verdict against the NIOSH limits.
    """
    M = _series("moment_Nm", moment_Nm)
    theta = _series("trunk_angle_from_vertical_rad", trunk_angle_from_vertical_rad)
    if theta.shape != M.shape:
        raise ValueError(f"moment_Nm {M.shape} and trunk angle {theta.shape} differ in shape")
    W = _finite("upper_body_weight_N", upper_body_weight_N, low=0.0) + _finite(
        "load_weight_N", load_weight_N, low=0.0
    )
    t = table()["lowback"]
    E = float(t["extensor_moment_arm_m"])
    compression = np.maximum(M, 0.0) / E + W * np.cos(theta)
    shear = W * np.sin(theta)
    compression.flags.writeable = False
    shear.flags.writeable = False
    peak_c = float(np.max(compression))
    action, maximum = float(t["action_limit_N"]), float(t["maximum_permissible_limit_N"])
    if peak_c >= maximum:
        verdict = VERDICT_ABOVE_MAXIMUM
    elif peak_c >= action:
        verdict = VERDICT_ABOVE_ACTION
    else:
        verdict = VERDICT_BELOW_ACTION
    return LowBack(
        compression_N=compression,
        shear_N=shear,
        peak_compression_N=peak_c,
        peak_shear_N=float(np.max(np.abs(shear))),
        action_limit_N=action,
        maximum_limit_N=maximum,
        verdict=verdict,
        moment_used=moment_used,
    )


# ---------------------------------------------------------------------------------------------
# Balance
# ---------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True, eq=False)
class Balance:
    """Horizontal centre of mass and centre of pressure against the base of support.

    Attributes:
        com_margin_m: min(com − heel, toe − com) at each sample, (k,) m; negative = outside.
        cop_margin_m: min(cop − heel, toe − cop) at each sample, (k,) m; negative = outside.
        min_com_margin_m: Smallest COM margin (m).
        min_cop_margin_m: Smallest COP margin (m).
        com_inside: True if the COM never leaves the base of support (margin ≥ 0 throughout).
        cop_inside: True if the COP never leaves the foot (margin ≥ 0 throughout).
        verdict: ``"centre of mass outside the base of support"`` if the COM leaves it (the
            more serious finding, reported even if the COP leaves too); otherwise ``"centre of
            pressure leaves the foot"`` if the COP does (possible with the COM inside, in a fast
            lift); otherwise ``"stable"``.
    """

    com_margin_m: NDArray[np.float64]
    cop_margin_m: NDArray[np.float64]
    min_com_margin_m: float
    min_cop_margin_m: float
    com_inside: bool
    cop_inside: bool
    verdict: str

    def to_dict(self) -> dict[str, Any]:
        """Summary for results.json (no time series)."""
        return {
            "min_com_margin_m": float(self.min_com_margin_m),
            "min_cop_margin_m": float(self.min_cop_margin_m),
            "com_inside": bool(self.com_inside),
            "cop_inside": bool(self.cop_inside),
            "verdict": self.verdict,
        }


def balance(*, com_x_m: ArrayLike, cop_x_m: ArrayLike, heel_x_m: float, toe_x_m: float) -> Balance:
    """Margins of the centre of mass and centre of pressure inside the foot.

    Args:
        com_x_m: Horizontal position of the whole-body (plus load) centre of mass, (k,) m.
        cop_x_m: Horizontal position of the centre of pressure under the feet, (k,) m.
        heel_x_m: Heel position in the same frame (m).
        toe_x_m: Toe position in the same frame (m), ahead of the heel.

    Returns:
        Margins, their minima, and the verdict.
    """
    com = _series("com_x_m", com_x_m)
    cop = _series("cop_x_m", cop_x_m)
    if com.shape != cop.shape:
        raise ValueError(f"com_x_m {com.shape} and cop_x_m {cop.shape} differ in shape")
    heel, toe = _finite("heel_x_m", heel_x_m), _finite("toe_x_m", toe_x_m)
    if not heel < toe:
        raise ValueError(f"heel_x_m ({heel:g}) must be behind toe_x_m ({toe:g})")
    com_margin = np.minimum(com - heel, toe - com)
    cop_margin = np.minimum(cop - heel, toe - cop)
    com_margin.flags.writeable = False
    cop_margin.flags.writeable = False
    min_com, min_cop = float(np.min(com_margin)), float(np.min(cop_margin))
    com_inside, cop_inside = min_com >= 0.0, min_cop >= 0.0
    if not com_inside:
        verdict = VERDICT_COM_OUT
    elif not cop_inside:
        verdict = VERDICT_COP_OUT
    else:
        verdict = VERDICT_STABLE
    return Balance(
        com_margin_m=com_margin,
        cop_margin_m=cop_margin,
        min_com_margin_m=min_com,
        min_cop_margin_m=min_cop,
        com_inside=com_inside,
        cop_inside=cop_inside,
        verdict=verdict,
    )


# ---------------------------------------------------------------------------------------------
# Joint verdicts
# ---------------------------------------------------------------------------------------------

_FATIGUE = table()["choices"]["fatigue"]
#: Default fatigue threshold on the moment utilisation ratio. Modelling choice, not from a source.
FATIGUE_MUR: float = float(_FATIGUE["mur_threshold"])
#: Default time (s) the MUR must stay above the threshold. Modelling choice, not from a source.
FATIGUE_DURATION_S: float = float(_FATIGUE["duration_s"])


def _longest_run_s(above: NDArray[np.bool_], time_s: NDArray[np.float64]) -> float:
    """Longest t[last] − t[first] over runs of consecutive True samples (0 if none)."""
    if not above.any():
        return 0.0
    edges = np.diff(np.concatenate(([0], above.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return float(np.max(time_s[ends] - time_s[starts]))


def joint_verdicts(
    *,
    moment_Nm: ArrayLike,
    strength_Nm: ArrayLike,
    time_s: ArrayLike,
    fatigue_mur: float = FATIGUE_MUR,
    fatigue_duration_s: float = FATIGUE_DURATION_S,
) -> dict[str, dict[str, Any]]:
    """Per-joint strength and fatigue verdicts from the moment utilisation ratio MUR = |M|/S.

    The fatigue rule is a modelling choice, not from a source: the method paper only says that
    utilisation ratios closer to one result in a higher rate of fatigue. A warning is raised
    when the MUR stays above ``fatigue_mur`` (default 0.5) without interruption for at least
    ``fatigue_duration_s`` (default 0.5 s), a run's length being the time from its first to its
    last sample above the threshold.

    Args:
        moment_Nm: Net joint moments, (k, 5) N·m, joints in `liftmj.task.JOINTS` order.
        strength_Nm: Strength in the direction of each moment, (k, 5) N·m, ≥ 0.
        time_s: Sample times, (k,) s, strictly increasing.
        fatigue_mur: MUR threshold of the fatigue warning.
        fatigue_duration_s: Time (s) the MUR must stay above the threshold.

    Returns:
        For each joint name: ``safe`` (MUR < 1 at every sample, i.e. |M| < S; a zero moment
        against zero strength counts as MUR 0), ``peak_mur`` (float, ``None`` if infinite,
        i.e. a non-zero moment against zero strength), ``fatigue_warning`` (bool) and
        ``sustained_above_s`` (longest time above the fatigue threshold, s).
    """
    M = _series("moment_Nm", moment_Nm, ndim=2)
    S = _series("strength_Nm", strength_Nm, ndim=2)
    t = _series("time_s", time_s)
    n = len(JOINTS)
    if M.shape[1] != n or S.shape != M.shape or t.shape != (M.shape[0],):
        raise ValueError(
            f"expected moment and strength (k, {n}) and time (k,); got {M.shape}, {S.shape}, "
            f"{t.shape}"
        )
    if np.any(S < 0.0):
        raise ValueError("strength_Nm must be >= 0 (a magnitude in the moment's direction)")
    if t.size > 1 and np.any(np.diff(t) <= 0.0):
        raise ValueError("time_s must be strictly increasing")
    thr = _finite("fatigue_mur", fatigue_mur, low=0.0)
    dur = _finite("fatigue_duration_s", fatigue_duration_s, low=0.0)
    absM = np.abs(M)
    # MUR = |M|/S; with S = 0: inf for a non-zero moment, 0 for a zero one.
    mur = np.where(S > 0.0, absM / np.where(S > 0.0, S, 1.0), np.where(absM > 0.0, np.inf, 0.0))
    out: dict[str, dict[str, Any]] = {}
    for j, name in enumerate(JOINTS):
        peak = float(np.max(mur[:, j]))
        sustained = _longest_run_s(mur[:, j] > thr, t)
        out[name] = {
            "safe": bool(np.all(mur[:, j] < 1.0)),
            "peak_mur": peak if math.isfinite(peak) else None,
            "fatigue_warning": bool(np.any(mur[:, j] > thr)) and sustained >= dur,
            "sustained_above_s": sustained,
        }
    return out
