"""Forward-dynamics verification: replay the optimal lift under torque control.

The planned lift comes from inverse dynamics; these replays run it the other way, in
MuJoCo's forward dynamics, with the five torque motors (gear 1, named after the joints)
driven open loop, and compare the simulated joint angles with the plan.

1. Discrete-exact (`discrete`): the plan sampled at the timestep, its velocities and
   accelerations taken as the semi-implicit Euler integrator's own finite differences, the
   torques from `mj_inverse` with `invdiscrete` set, then `mj_step` with the Euler
   integrator. Model, torques and integrator agree exactly, so the replay must reproduce
   the plan to rounding (1e-8 rad over the lift); anything larger is a modelling bug.
2. Continuous (`continuous`): classical RK4 at the timestep on MuJoCo's forward dynamics
   (`mj_forward`), with the continuous-time torques of the plan evaluated at each RK4
   stage's time, restarted from the plan every `WINDOW_S`. Its error is the integrator's,
   O(h⁴): it falls about 16× when h halves. The windows are independent, so they are
   integrated side by side (one batched forward pass of all of them per RK4 stage). The
   same replay over the whole lift without restarts (`open_loop_*`) shows how the chain's
   instability amplifies that error; the two share their stage torques.
3. Strength-limited (`strength_limited`, optional): the discrete replay with each motor
   clipped to the subject's strength S(θ, θ̇) at the simulated state. If the lift needs
   more than the person has, the replay falls behind the plan.

A standing chain driven open loop is unstable: like balancing a broom, a small error early in
the lift grows over it, so the continuous replay's error is largest at the end.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
from collections.abc import Callable, Mapping
from typing import Any

import mujoco
import numpy as np
from mujoco import batch

from liftmj._schema import OMIT_IF_NONE, Section
from liftmj.body.dynamics import inverse_loop
from liftmj.body.mjcf import paper_to_qpos, qpos_to_paper
from liftmj.body.strength import JointStrength
from liftmj.motion.trajectory import Planner
from liftmj.progress import ProgressCallback, report
from liftmj.records import Evaluation

#: The discrete replay must reproduce the plan to this (rad).
DISCRETE_TOLERANCE_RAD = 1e-8
#: Saved moments and angles must match a recomputation to this (relative; rad).
SAVED_TOLERANCE = 1e-9
#: Default timestep of the replays (s); rounded so that the lift is a whole number of steps.
TIMESTEP_S = 0.0025
#: Restart interval of the windowed continuous replay (s).
WINDOW_S = 0.25
#: An open-loop replay this far from the plan (rad) has diverged (fallen over).
DIVERGED_RAD = float(np.radians(5.0))
#: A strength-limited replay this far behind the plan (rad) has run short of strength.
SHORTFALL_RAD = float(np.radians(1.0))

_OPEN_LOOP_NOTE = (
    "Open-loop replay of a standing chain is unstable (like balancing a broom): tiny "
    "integration errors early in the lift grow over it, so errors are largest at the end, "
    "and a slow lift can fall over in the replay (open_loop_diverged_at_s) even though the "
    "plan is exact. The discrete replay uses torques matched to the integrator and must "
    "reproduce the plan to rounding; the continuous replay, restarted from the plan every "
    "window_s, shows the integrator's accuracy."
)


@dataclasses.dataclass(frozen=True)
class Replay:
    """One forward replay.

    Attributes:
        name: `discrete`, `continuous`, `open_loop` or `strength_limited`.
        joints: The model's joints (the columns of `qpos`, `qvel` and `ctrl`).
        integrator: MuJoCo integrator name (or `RK4 (stage torques)`).
        timestep_s: Step size, s.
        time_s: (n+1,) times, s.
        qpos: (n+1, j) simulated joint angles (MuJoCo coordinates), rad.
        planned_qpos: (n+1, j) the plan at the same times, rad.
        ctrl: (n, j) motor torques applied over each step, N·m.
        qvel: (n+1, j) simulated joint velocities, rad/s (as `qpos`: in a windowed replay
            a restart's row holds the end of the window before).
    """

    name: str
    joints: tuple[str, ...]
    integrator: str
    timestep_s: float
    time_s: np.ndarray
    qpos: np.ndarray
    planned_qpos: np.ndarray
    ctrl: np.ndarray
    qvel: np.ndarray

    @property
    def error_rad(self) -> np.ndarray:
        """(n+1, j) simulated minus planned angle, rad."""
        return self.qpos - self.planned_qpos

    def first_time_beyond(self, limit_rad: float) -> float | None:
        """First time (s) at which some joint is more than limit_rad off the plan, or None."""
        beyond = np.flatnonzero(np.abs(self.error_rad).max(axis=1) > limit_rad)
        return float(self.time_s[beyond[0]]) if beyond.size else None

    def summary(self) -> dict[str, Any]:
        """The results.json fields every replay check has (see `ReplayCheck`)."""
        err = np.abs(self.error_rad)
        worst = np.unravel_index(np.argmax(err), err.shape)
        return {
            "integrator": self.integrator,
            "timestep_s": self.timestep_s,
            "max_error_deg": {j: float(np.degrees(err[:, i].max()))
                              for i, j in enumerate(self.joints)},
            "max_error_rad": float(err.max()),
            "worst_joint": self.joints[worst[1]],
            "worst_time_s": float(self.time_s[worst[0]]),
        }


@dataclasses.dataclass(frozen=True)
class ReplayCheck(Section):
    """How far a forward replay strayed from the plan.

    Attributes:
        integrator: MuJoCo integrator (or `RK4 (stage torques)`).
        timestep_s: Step size, s.
        max_error_deg: Largest |simulated − planned| angle per joint, deg.
        max_error_rad: Largest over all joints, rad.
        worst_joint: Where it is largest.
        worst_time_s: When it is largest, s.
    """

    integrator: str
    timestep_s: float
    max_error_deg: Mapping[str, float]
    max_error_rad: float
    worst_joint: str
    worst_time_s: float

    @property
    def worst_deg(self) -> float:
        """The largest error over all joints, deg."""
        return max(self.max_error_deg.values())


@dataclasses.dataclass(frozen=True)
class DiscreteCheck(ReplayCheck):
    """The discrete-exact replay: it must reproduce the plan to `tolerance_rad`."""

    tolerance_rad: float
    passed: bool


@dataclasses.dataclass(frozen=True)
class ContinuousCheck(ReplayCheck):
    """The windowed RK4 replay, with the open-loop replay over the whole lift.

    Attributes:
        window_s: Restart interval, s.
        open_loop_max_error_deg: The open-loop replay's largest error per joint, deg.
        open_loop_diverged_at_s: When the open-loop replay fell over (None: it did not).
    """

    window_s: float
    open_loop_max_error_deg: Mapping[str, float]
    open_loop_diverged_at_s: float | None


@dataclasses.dataclass(frozen=True)
class StrengthLimitedCheck(ReplayCheck):
    """The discrete replay with the motors clipped to the subject's strength.

    Attributes:
        falls_behind: The replay falls more than 1 degree behind the plan.
        first_shortfall_time_s: When it first does (None: never).
        note: What this means, in words.
    """

    falls_behind: bool
    first_shortfall_time_s: float | None
    note: str


@dataclasses.dataclass(frozen=True)
class SavedFilesCheck(Section):
    """A saved result's files against each other and its genes (`check_saved`)."""

    moment_mismatch_rel: float
    angle_mismatch_rad: float
    tolerance_rel: float
    passed: bool


@dataclasses.dataclass(frozen=True)
class Verification(Section):
    """The results.json `verification` section.

    Attributes:
        discrete: The discrete-exact replay.
        continuous: The windowed RK4 replay.
        strength_limited: The strength-limited replay (when it was run).
        passed: The discrete replay (and the saved files, when checked) passed.
        note: Why open-loop replays drift, in words.
        saved_files: The saved files' consistency (`liftmj verify` only).
    """

    discrete: DiscreteCheck
    continuous: ContinuousCheck
    strength_limited: StrengthLimitedCheck | None = dataclasses.field(
        default=None, metadata=OMIT_IF_NONE)
    passed: bool = False
    note: str = ""
    saved_files: SavedFilesCheck | None = dataclasses.field(default=None, metadata=OMIT_IF_NONE)


def _stepping_model(model: mujoco.MjModel, timestep_s: float, integrator: int) -> mujoco.MjModel:
    m = copy.copy(model)
    m.opt.timestep = timestep_s
    m.opt.integrator = integrator
    m.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_INVDISCRETE
    return m


def _grid(planner: Planner, timestep_s: float) -> tuple[np.ndarray, float]:
    steps = max(1, round(planner.duration_s / timestep_s))
    return np.linspace(0.0, planner.duration_s, steps + 1), planner.duration_s / steps


def _actuator_ids(model: mujoco.MjModel, joints: tuple[str, ...]) -> np.ndarray:
    return np.array([model.actuator(j).id for j in joints])


def discrete_torques(
    model: mujoco.MjModel, planner: Planner, genes: np.ndarray, *, timestep_s: float = TIMESTEP_S
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """Torques that make semi-implicit Euler reproduce the plan at the step times.

    Returns:
        time (n+1,), planned qpos (n+1, 5), discrete velocities (n+1, 5) and torques
        (n, 5), and the timestep actually used.
    """
    t, h = _grid(planner, timestep_s)
    kin = planner.sample(genes, time_s=t)
    q = paper_to_qpos(kin.angle, planner.joints)
    # Euler: v[n+1] = v[n] + h a[n]; q[n+1] = q[n] + h v[n+1].
    v = np.empty_like(q)
    v[0] = kin.velocity[0]
    v[1:] = np.diff(q, axis=0) / h
    a = np.diff(v, axis=0) / h
    m = _stepping_model(model, h, mujoco.mjtIntegrator.mjINT_EULER)
    return t, q, v, inverse_loop(m, q[:-1], v[:-1], a), h


def replay_discrete(
    model: mujoco.MjModel,
    planner: Planner,
    genes: np.ndarray,
    *,
    timestep_s: float = TIMESTEP_S,
    torque_scale: float = 1.0,
    strength: JointStrength | None = None,
) -> Replay:
    """Replay with `mj_step` (Euler) driven by the discrete-exact torques.

    Args:
        model: The fixed-foot model with the five motors.
        planner: The task's trajectory map.
        genes: The lift's genes.
        timestep_s: Requested step (rounded to divide the duration).
        torque_scale: Multiply the torques (1; a wrong value makes the check fail).
        strength: If given, clip each motor to ± the strength at the simulated state (the
            same as `limit_to_strength` of the replay without it).
    """
    t, q_plan, v, tau, h = discrete_torques(model, planner, genes, timestep_s=timestep_s)
    m = _stepping_model(model, h, mujoco.mjtIntegrator.mjINT_EULER)
    ctrl = torque_scale * tau
    qpos, qvel = _euler(m, _actuator_ids(m, planner.joints), q_plan[0], v[0], ctrl,
                        clip_from=len(ctrl))
    replay = Replay("discrete", planner.joints, "Euler", h, t, qpos, q_plan, ctrl, qvel)
    return replay if strength is None else limit_to_strength(model, replay, strength)


def limit_to_strength(model: mujoco.MjModel, discrete: Replay,
                      strength: JointStrength) -> Replay:
    """The strength-limited replay: `discrete`'s torques, each clipped at ± the strength at
    the state the clipped replay is in.

    It is `discrete` itself up to the first step whose torque exceeds the strength at its
    state (strength evaluated for all steps in one call: elementwise, so the same numbers as
    one step at a time); from that step on, each torque is clipped at the strength of the
    state the clipped replay reached, one step at a time.

    Args:
        model: The model `discrete` was replayed on.
        discrete: A `replay_discrete` replay (without `strength`).
        strength: The subject's joint strength.

    Returns:
        The `strength_limited` replay: `discrete` with its states and the torques applied.

    Raises:
        ValueError: `discrete` is not a discrete replay.
    """
    if discrete.name != "discrete":
        raise ValueError(f"limit_to_strength takes the discrete replay (replay_discrete), "
                         f"not the {discrete.name!r} one")
    joints = discrete.joints
    ctrl = discrete.ctrl.copy()
    qpos, qvel = discrete.qpos, discrete.qvel
    pos, neg = strength.both_directions(qpos_to_paper(qpos[:-1], joints), qvel[:-1])
    over = np.flatnonzero(np.any((ctrl > pos) | (ctrl < -neg), axis=1))
    if over.size:  # (a lift within strength needs no stepping model: a copy costs ms)
        m = _stepping_model(model, discrete.timestep_s, mujoco.mjtIntegrator.mjINT_EULER)
        qpos, qvel = _euler(m, _actuator_ids(m, joints), qpos[0], qvel[0], ctrl,
                            clip_from=int(over[0]), strength=strength, joints=joints)
    return dataclasses.replace(discrete, name="strength_limited", qpos=qpos, qvel=qvel,
                               ctrl=ctrl)


def _euler(m: mujoco.MjModel, act: np.ndarray, q0: np.ndarray, v0: np.ndarray,
           ctrl: np.ndarray, *, clip_from: int, strength: JointStrength | None = None,
           joints: tuple[str, ...] = ()) -> tuple[np.ndarray, np.ndarray]:
    """`mj_step` from (q0, v0) with the torques `ctrl` (n, j) on motors `act`; from step
    `clip_from` on, each clipped in place at ± the strength at the simulated state. Returns
    qpos and qvel, (n+1, j) each."""
    data = mujoco.MjData(m)
    data.qpos[:], data.qvel[:] = q0, v0
    qpos = np.empty((len(ctrl) + 1, len(q0)))
    qvel = np.empty_like(qpos)
    qpos[0], qvel[0] = data.qpos, data.qvel
    for n in range(len(ctrl)):
        if n >= clip_from:
            assert strength is not None
            pos, neg = strength.both_directions(qpos_to_paper(data.qpos, joints),
                                                data.qvel.copy())
            ctrl[n] = np.clip(ctrl[n], -neg, pos)
        data.ctrl[act] = ctrl[n]
        mujoco.mj_step(m, data)
        qpos[n + 1], qvel[n + 1] = data.qpos, data.qvel
    return qpos, qvel


@dataclasses.dataclass(frozen=True)
class _Stages:
    """The plan at the step times and the RK4 stage times of one step grid.

    Attributes:
        time_s: (n+1,) step times, s.
        timestep_s: Their spacing, s.
        qpos: (n, j) the planned angles at the start of each step (MuJoCo coordinates), rad.
        qvel: (n, j) the planned velocities there, rad/s.
        tau0: (n, j) the plan's continuous-time torques at the start of each step, N·m.
        tau_mid: (n, j) at its middle, N·m.
        tau1: (n, j) at its end, N·m.
        planned_qpos: (n+1, j) the plan at the step times, rad.
    """

    time_s: np.ndarray
    timestep_s: float
    qpos: np.ndarray
    qvel: np.ndarray
    tau0: np.ndarray
    tau_mid: np.ndarray
    tau1: np.ndarray
    planned_qpos: np.ndarray


def _stages(model: mujoco.MjModel, planner: Planner, genes: np.ndarray,
            timestep_s: float) -> _Stages:
    """The plan sampled (and its torques by `mj_inverse`) at every step's start, middle and
    end in one call: rows [0, n), [n, 2n) and [2n, 3n)."""
    t, h = _grid(planner, timestep_s)
    n = len(t) - 1
    kin = planner.sample(genes, time_s=np.concatenate([t[:-1], t[:-1] + 0.5 * h, t[1:]]))
    q = paper_to_qpos(kin.angle, planner.joints)
    tau = inverse_loop(model, q, kin.velocity, kin.acceleration)
    plan = paper_to_qpos(planner.sample(genes, time_s=t).angle, planner.joints)
    return _Stages(t, h, q[:n], kin.velocity[:n], tau[:n], tau[n:2 * n], tau[2 * n:], plan)


def _rk4(model: mujoco.MjModel, joints: tuple[str, ...], stages: _Stages,
         stretch: int) -> tuple[np.ndarray, np.ndarray]:
    """RK4 over stretches of `stretch` steps, each from the plan at its first step; the
    stretches side by side, one `Batch.forward` of every unfinished one per RK4 stage.

    Args:
        model: The fixed-foot model with the five motors.
        joints: Its joints (the columns of the stages' arrays).
        stages: The plan and its torques on the step grid.
        stretch: Steps per stretch (≥ 1; n or more: the whole lift in one).

    Returns:
        qpos (n+1, j) rad and qvel (n+1, j) rad/s: each stretch's states after each of its
        steps, and the plan at step 0.
    """
    h = stages.timestep_s
    n, j = stages.tau0.shape
    stretch = min(stretch, n)
    lanes = -(-n // stretch)
    short = n - (lanes - 1) * stretch  # steps of the last stretch
    names = ("qpos", "qvel", "ctrl", "qacc")
    if lanes == 1:  # one MjData costs less per call than a batch of one
        data = mujoco.MjData(model)
        bound = [getattr(data, name)[None] for name in names]

        def forward(live: int) -> None:
            mujoco.mj_forward(model, data)
    else:
        # One thread: a 6 s lift has 24 stretches, whose forward pass a second thread would
        # shorten by ~30 µs (75 → 43 µs measured), ~10 ms a replay; a batch worker has one
        # CPU anyway.
        sims = batch.Batch(model, lanes, nthread=1)
        bound = [sims.bind(name) for name in names]

        def forward(live: int) -> None:
            sims.forward(None if live == lanes else np.arange(live))
    qpos_in, qvel_in, ctrl_in, qacc_out = bound
    act = _actuator_ids(model, joints)
    # Per lane and step: the torques at the step's three stage times, (lanes, stretch, 3, j)
    # (past the end of the last stretch: repeats, never used).
    step = np.minimum(np.arange(lanes * stretch), n - 1).reshape(lanes, stretch)
    tau = np.stack([stages.tau0, stages.tau_mid, stages.tau1], axis=1)[step]
    # The state y = [q, v] (lanes, 2j), so that each RK4 stage is one array expression.
    y = np.concatenate([stages.qpos[::stretch], stages.qvel[::stretch]], axis=1)
    out = np.empty((lanes, stretch, 2 * j))

    def rate(y: np.ndarray, u: np.ndarray) -> np.ndarray:
        """dy/dt = [v, q̈(q, v, u)] of each live lane."""
        live = len(y)
        qpos_in[:live], qvel_in[:live] = y[:, :j], y[:, j:]
        ctrl_in[:live, act] = u
        forward(live)
        dy = np.empty_like(y)
        dy[:, :j], dy[:, j:] = y[:, j:], qacc_out[:live]
        return dy

    for k in range(stretch):
        if k == short:
            y = y[:-1]  # the last stretch is done
        u = tau[:len(y), k]
        k1 = rate(y, u[:, 0])
        k2 = rate(y + 0.5 * h * k1, u[:, 1])
        k3 = rate(y + 0.5 * h * k2, u[:, 1])
        k4 = rate(y + h * k3, u[:, 2])
        y = y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[:len(y), k] = y
    states = np.concatenate([np.concatenate([stages.qpos[:1], stages.qvel[:1]], axis=1),
                             out.reshape(-1, 2 * j)[:n]])
    return states[:, :j], states[:, j:]


def _continuous(model: mujoco.MjModel, joints: tuple[str, ...], stages: _Stages,
                window_s: float | None) -> Replay:
    """The RK4 replay restarted from the plan every window_s (None: never)."""
    n = len(stages.tau0)
    restart = n if window_s is None else max(1, round(window_s / stages.timestep_s))
    qpos, qvel = _rk4(model, joints, stages, restart)
    name = "open_loop" if window_s is None else "continuous"
    return Replay(name, joints, "RK4 (stage torques)", stages.timestep_s, stages.time_s, qpos,
                  stages.planned_qpos, stages.tau0, qvel)


def replay_continuous(
    model: mujoco.MjModel, planner: Planner, genes: np.ndarray, *,
    timestep_s: float = TIMESTEP_S, window_s: float | None = WINDOW_S,
) -> Replay:
    """Classical RK4 on `mj_forward` with the plan's continuous torques at each stage.

    The windows are independent (each starts from the plan), so they are integrated side by
    side, one batched forward pass of all of them per RK4 stage.

    Args:
        model: The fixed-foot model with the five motors.
        planner: The task's trajectory map.
        genes: The lift's genes.
        timestep_s: Requested step (rounded to divide the duration).
        window_s: Restart from the planned state every window_s seconds, so that the
            error measures the integration over one window rather than the open-loop
            instability over the whole lift; None replays the whole lift open loop.
    """
    return _continuous(model, planner.joints, _stages(model, planner, genes, timestep_s),
                       window_s)


def check_saved(model: mujoco.MjModel, npz: Any, report: Evaluation) -> SavedFilesCheck:
    """Check a saved result's files against each other and against its genes.

    `mj_inverse` of `model` on the saved states must give the saved `qfrc_inverse`, and the
    saved genes must give the saved angles: a changed model.xml or trajectory fails.

    Args:
        model: The folder's model.xml, compiled.
        npz: The folder's trajectory.npz (time, qpos, qvel, qacc, qfrc_inverse).
        report: The optimum re-evaluated from the saved genes (`Lift.report`).
    """
    tau = inverse_loop(model, npz["qpos"], npz["qvel"], npz["qacc"])
    saved = npz["qfrc_inverse"]
    moment_rel = float(np.max(np.abs(tau - saved)) / max(np.max(np.abs(saved)), 1e-12))
    joints = tuple(str(j) for j in npz["joint_names"])
    angle = float(np.max(np.abs(paper_to_qpos(report.angle, joints) - npz["qpos"])))
    return SavedFilesCheck(
        moment_mismatch_rel=moment_rel, angle_mismatch_rad=angle, tolerance_rel=SAVED_TOLERANCE,
        passed=bool(moment_rel <= SAVED_TOLERANCE and angle <= SAVED_TOLERANCE))


def verify(
    model: mujoco.MjModel,
    planner: Planner,
    genes: np.ndarray,
    *,
    timestep_s: float = TIMESTEP_S,
    strength: JointStrength | None = None,
    progress: ProgressCallback | None = None,
) -> tuple[Verification, dict[str, Replay]]:
    """Run the replays and summarise them for results.json.

    Args:
        model: The fixed-foot model with the five motors (`Body.model`, or a saved
            `model.xml`).
        planner: The task's trajectory map.
        genes: The lift's genes.
        timestep_s: Requested step (rounded to divide the duration).
        strength: If given, also run the strength-limited replay.
        progress: Told of each replay done (phase ``verify``).

    Returns:
        The `verification` section and the replays by name.
    """
    # The two RK4 replays share their stage torques; the strength-limited replay starts
    # from the discrete one (the same torques, unclipped up to the first excess).
    stages = functools.cache(lambda: _stages(model, planner, genes, timestep_s))
    replays: dict[str, Replay] = {}
    runs: dict[str, Callable[[], Replay]] = {
        "discrete": lambda: replay_discrete(model, planner, genes, timestep_s=timestep_s),
        "continuous": lambda: _continuous(model, planner.joints, stages(), WINDOW_S),
        "open_loop": lambda: _continuous(model, planner.joints, stages(), None),
    }
    if strength is not None:  # after "discrete" (dicts keep their order)
        runs["strength_limited"] = lambda: limit_to_strength(model, replays["discrete"],
                                                             strength)
    report(progress, "verify", 0, len(runs), unit="replay", note="forward replays")
    for name, run in runs.items():
        replays[name] = run()
        report(progress, "verify", len(replays), len(runs), unit="replay", note=name)
    discrete = replays["discrete"].summary()
    discrete_ok = bool(discrete["max_error_rad"] <= DISCRETE_TOLERANCE_RAD)
    open_loop = replays["open_loop"]
    limited = None
    if strength is not None:
        shortfall = replays["strength_limited"].first_time_beyond(SHORTFALL_RAD)
        limited = StrengthLimitedCheck(
            **replays["strength_limited"].summary(), falls_behind=shortfall is not None,
            first_shortfall_time_s=shortfall,
            note=("Motors clipped to the subject's strength at the simulated state. An error "
                  "of more than 1 degree means the planned lift needs more than this person "
                  "has; first_shortfall_time_s is when the replay first falls 1 degree "
                  "behind, and worst_joint / worst_time_s where it is furthest behind."),
        )
    section = Verification(
        discrete=DiscreteCheck(**discrete, tolerance_rad=DISCRETE_TOLERANCE_RAD,
                               passed=discrete_ok),
        continuous=ContinuousCheck(
            **replays["continuous"].summary(), window_s=WINDOW_S,
            open_loop_max_error_deg=open_loop.summary()["max_error_deg"],
            open_loop_diverged_at_s=open_loop.first_time_beyond(DIVERGED_RAD)),
        strength_limited=limited,
        passed=discrete_ok,
        note=_OPEN_LOOP_NOTE,
    )
    return section, replays
