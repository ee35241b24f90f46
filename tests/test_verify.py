"""Tests of ``liftmj.verify``: forward replays of planned lifts in MuJoCo.

Lifts: the sample task after a short GA run (a plan that needs about twice the subject's hip
strength, MUR ≈ 2), and an easy lift (4 s, no load) whose short-run optimum stays below the
subject's strength everywhere (MUR < 1).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from liftmj.analysis import verify
from liftmj.body import mjcf as lm
from liftmj.optimise import ga
from liftmj.optimise.cost import Problem
from liftmj.optimise.solve import solve
from liftmj.records import Lift
from liftmj.task import JOINTS, Load, Task

TINY = ga.GAConfig.default().replace(population=12, generations=4, polish=None)
#: The discrete-exact replay must reproduce the plan to this (rad), as documented.
DISCRETE_TOL_RAD = 1e-8
#: Halving the RK4 step must shrink the continuous replay's error at least this much
#: (O(h⁴) gives 16; 4 is the issue's minimum).
MIN_HALVING_RATIO = 4.0
#: A 10 % torque error must be visible far above the tolerance: at least this (rad, ~1°).
WRONG_TORQUE_MIN_ERROR_RAD = np.radians(1.0)
#: An easy lift replayed with strength-clipped motors stays this close to the plan (rad);
#: the clip never acts, so it is the discrete replay to rounding.
EASY_STRENGTH_TOL_RAD = 1e-8


@pytest.fixture(scope="module")
def problem(sample_task: Task) -> Problem:
    return Problem(sample_task)


@pytest.fixture(scope="module")
def hard(sample_task: Task) -> Lift:
    return solve(sample_task, seed=0, ga_config=TINY)


@pytest.fixture(scope="module")
def easy_task(sample_task: Task) -> Task:
    return sample_task.replace(duration_s=4.0, load=Load(mass_kg=0.0))


@pytest.fixture(scope="module")
def easy(easy_task: Task) -> Lift:
    # A short GA plus a brief polish: an optimum well inside the subject's strength.
    return solve(easy_task, seed=0,
                 ga_config=TINY.replace(polish="l-bfgs-b", polish_evaluations=600))


@pytest.fixture(scope="module")
def verified(problem: Problem, hard: Lift) -> tuple[dict, dict[str, verify.Replay]]:
    section, replays = verify.verify(problem.body.model, problem.planner, hard.run.genes,
                                     strength=problem.body.strength)
    return section.to_dict(), replays  # the results.json form


def _max_error(replay: verify.Replay) -> float:
    return float(np.abs(replay.error_rad).max())


@pytest.mark.parametrize("timestep_s", [verify.TIMESTEP_S, 0.5 * verify.TIMESTEP_S])
def test_discrete_replay_reproduces_the_plan(problem: Problem, hard: Lift,
                                             timestep_s: float) -> None:
    replay = verify.replay_discrete(problem.body.model, problem.planner, hard.run.genes,
                                    timestep_s=timestep_s)
    assert replay.timestep_s == pytest.approx(timestep_s)
    assert replay.qpos.shape == (round(hard.task.duration_s / timestep_s) + 1, len(JOINTS))
    # The lift moves a long way (the knee opens by ~175°) and the replay follows it exactly.
    assert np.ptp(replay.qpos, axis=0).max() > np.radians(90.0)
    assert _max_error(replay) <= DISCRETE_TOL_RAD


def test_planned_qpos_is_the_plan(problem: Problem, hard: Lift) -> None:
    replay = verify.replay_discrete(problem.body.model, problem.planner, hard.run.genes)
    kin = problem.planner.sample(hard.run.genes, time_s=replay.time_s)
    np.testing.assert_allclose(lm.qpos_to_paper(replay.planned_qpos),
                               kin.angle, atol=1e-12)


def test_wrong_torque_fails_the_check(problem: Problem, hard: Lift) -> None:
    replay = verify.replay_discrete(problem.body.model, problem.planner, hard.run.genes,
                                    torque_scale=0.9)
    assert _max_error(replay) > WRONG_TORQUE_MIN_ERROR_RAD
    assert _max_error(replay) > 1e6 * DISCRETE_TOL_RAD


def test_continuous_error_falls_when_the_step_halves(problem: Problem, hard: Lift) -> None:
    coarse = verify.replay_continuous(problem.body.model, problem.planner, hard.run.genes,
                                      timestep_s=verify.TIMESTEP_S)
    fine = verify.replay_continuous(problem.body.model, problem.planner, hard.run.genes,
                                    timestep_s=0.5 * verify.TIMESTEP_S)
    assert _max_error(coarse) > 1e-9  # the RK4 error is measurable, far above rounding
    assert _max_error(coarse) / _max_error(fine) >= MIN_HALVING_RATIO


def test_open_loop_error_of_the_sample_falls_when_the_step_halves(problem: Problem,
                                                                 hard: Lift) -> None:
    # Over the whole 1.5 s sample the open-loop replay stays near the plan, so its error is
    # still the integrator's, amplified by the chain's instability.
    coarse, fine = (verify.replay_continuous(problem.body.model, problem.planner, hard.run.genes,
                                             timestep_s=h, window_s=None)
                    for h in (verify.TIMESTEP_S, 0.5 * verify.TIMESTEP_S))
    assert _max_error(coarse) / _max_error(fine) >= MIN_HALVING_RATIO


def test_continuous_error_falls_for_a_slow_lift(easy_task: Task, easy: Lift) -> None:
    # Restarted from the plan every window, the error is the integrator's even where the
    # open-loop replay of the whole (slow) lift falls over.
    p = Problem(easy_task)
    coarse = verify.replay_continuous(p.body.model, p.planner, easy.run.genes)
    fine = verify.replay_continuous(p.body.model, p.planner, easy.run.genes,
                                    timestep_s=0.5 * verify.TIMESTEP_S)
    assert _max_error(coarse) / _max_error(fine) >= MIN_HALVING_RATIO
    section = verify.verify(p.body.model, p.planner, easy.run.genes)[0].to_dict()
    assert section["continuous"]["open_loop_diverged_at_s"] is not None
    assert max(section["continuous"]["max_error_deg"].values()) < 1e-3


def _rk4_window_by_window(problem: Problem, genes: np.ndarray, window_s: float | None
                          ) -> np.ndarray:
    """The continuous replay as its definition reads: classical RK4 one step at a time on
    `mj_forward`, the plan's torques at each stage's time, restarted from the plan at the
    start of every window (the reference)."""
    model, planner = problem.body.model, problem.planner
    steps = round(planner.duration_s / verify.TIMESTEP_S)
    t = np.linspace(0.0, planner.duration_s, steps + 1)
    h = planner.duration_s / steps
    data = mujoco.MjData(model)
    act = [model.actuator(j).id for j in planner.joints]

    def accel(q: np.ndarray, v: np.ndarray, time_s: float) -> np.ndarray:
        kin = planner.sample(genes, time_s=np.array([time_s]))
        data.qpos[:], data.qvel[:], data.qacc[:] = (
            lm.paper_to_qpos(kin.angle, planner.joints)[0], kin.velocity[0],
            kin.acceleration[0])
        mujoco.mj_inverse(model, data)
        tau = data.qfrc_inverse.copy()
        data.qpos[:], data.qvel[:] = q, v
        data.ctrl[act] = tau
        mujoco.mj_forward(model, data)
        return data.qacc.copy()

    restart = steps if window_s is None else round(window_s / h)
    kin = planner.sample(genes, time_s=t[:1])
    qpos = [lm.paper_to_qpos(kin.angle, planner.joints)[0]]
    for k in range(steps):
        if k % restart == 0:  # (the state reached at the window's end stays in qpos)
            kin = planner.sample(genes, time_s=t[k:k + 1])
            q, v = lm.paper_to_qpos(kin.angle, planner.joints)[0], kin.velocity[0]
        k1q, k1v = v, accel(q, v, t[k])
        k2q, k2v = v + 0.5 * h * k1v, accel(q + 0.5 * h * k1q, v + 0.5 * h * k1v,
                                            t[k] + 0.5 * h)
        k3q, k3v = v + 0.5 * h * k2v, accel(q + 0.5 * h * k2q, v + 0.5 * h * k2v,
                                            t[k] + 0.5 * h)
        k4q, k4v = v + h * k3v, accel(q + h * k3q, v + h * k3v, t[k + 1])
        q = q + h / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
        v = v + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
        qpos.append(q)
    return np.array(qpos)


@pytest.mark.parametrize("window_s", [verify.WINDOW_S, 0.4, verify.TIMESTEP_S, 2.0, None])
def test_continuous_replay_is_the_window_by_window_rk4(problem: Problem, hard: Lift,
                                                      window_s: float | None) -> None:
    """The windows, integrated side by side in one batch, are each window's own RK4 from
    the plan (0.4 s does not divide the 1.5 s lift: the last window is shorter; one step a
    window; a window longer than the lift: open loop). The reference samples the plan one
    instant at a time, so they agree to rounding; over the whole lift open loop the chain's
    instability amplifies that rounding."""
    replay = verify.replay_continuous(problem.body.model, problem.planner, hard.run.genes,
                                      window_s=window_s)
    reference = _rk4_window_by_window(problem, hard.run.genes, window_s)
    assert replay.qpos.shape == reference.shape
    error = _max_error(replay)
    assert error > 1e-11  # a real integration error (one step's: 1e-10), not the plan copied
    open_loop = window_s is None or window_s >= hard.task.duration_s
    tolerance = 1e-6 * error if open_loop else 1e-12
    np.testing.assert_allclose(replay.qpos, reference, rtol=0.0, atol=tolerance)


def test_only_a_discrete_replay_is_limited_to_strength(problem: Problem, hard: Lift) -> None:
    continuous = verify.replay_continuous(problem.body.model, problem.planner, hard.run.genes)
    with pytest.raises(ValueError, match="discrete replay"):
        verify.limit_to_strength(problem.body.model, continuous, problem.body.strength)


def _clipped_step_by_step(problem: Problem, genes: np.ndarray) -> tuple[np.ndarray, ...]:
    """The strength-limited replay as its definition reads: every step's torque clipped at
    the strength of the state the replay is in, one step at a time (the reference)."""
    _, q_plan, v, tau, h = verify.discrete_torques(problem.body.model, problem.planner, genes)
    m = problem.body.model.__copy__()
    m.opt.timestep, m.opt.integrator = h, mujoco.mjtIntegrator.mjINT_EULER
    m.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_INVDISCRETE
    data = mujoco.MjData(m)
    act = [m.actuator(j).id for j in problem.planner.joints]
    data.qpos[:], data.qvel[:] = q_plan[0], v[0]
    qpos, ctrl = [data.qpos.copy()], []
    for n in range(len(tau)):
        pos, neg = problem.body.strength.both_directions(
            lm.qpos_to_paper(data.qpos, problem.planner.joints), data.qvel.copy())
        ctrl.append(np.clip(tau[n], -neg, pos))
        data.ctrl[act] = ctrl[-1]
        mujoco.mj_step(m, data)
        qpos.append(data.qpos.copy())
    return np.array(qpos), np.array(ctrl)


@pytest.mark.parametrize("which", ["hard", "easy"])
def test_strength_limited_replay_is_the_step_by_step_clip_bit_for_bit(
        which: str, request: pytest.FixtureRequest, sample_task: Task, easy_task: Task) -> None:
    """The replay clips only from the first step the open-loop torque exceeds the strength;
    that is the same replay as clipping every step (exactly: a torque within strength is
    its own clip)."""
    lift: Lift = request.getfixturevalue(which)
    problem = Problem(sample_task if which == "hard" else easy_task)
    replay = verify.replay_discrete(problem.body.model, problem.planner, lift.run.genes,
                                    strength=problem.body.strength)
    qpos, ctrl = _clipped_step_by_step(problem, lift.run.genes)
    assert replay.qpos.tobytes() == qpos.tobytes()
    assert replay.ctrl.tobytes() == ctrl.tobytes()


def test_strength_limited_replay_of_a_too_hard_lift_falls_behind(
        problem: Problem, hard: Lift, verified: tuple[dict, dict]) -> None:
    assert hard.report.mur.max() > 1.5  # the plan needs more than the subject has
    section, replays = verified
    limited = replays["strength_limited"]
    # The clip is active: the motors deliver less than the discrete-exact torques ask for.
    assert np.any(np.abs(limited.ctrl) < np.abs(replays["discrete"].ctrl) - 1.0)
    assert _max_error(limited) > verify.SHORTFALL_RAD
    s = section["strength_limited"]
    assert s["falls_behind"] is True
    assert 0.0 < s["first_shortfall_time_s"] < hard.task.duration_s
    err = np.abs(limited.error_rad).max(axis=1)
    first = limited.time_s[np.argmax(err > verify.SHORTFALL_RAD)]
    assert s["first_shortfall_time_s"] == first


def test_strength_limited_replay_of_an_easy_lift_stays_close(easy_task: Task,
                                                              easy: Lift) -> None:
    assert easy.report.mur.max() < 1.0  # within strength throughout
    p = Problem(easy_task)
    checked, replays = verify.verify(p.body.model, p.planner, easy.run.genes,
                                     strength=p.body.strength)
    section = checked.to_dict()
    assert _max_error(replays["strength_limited"]) <= EASY_STRENGTH_TOL_RAD
    assert section["strength_limited"]["falls_behind"] is False
    assert section["strength_limited"]["first_shortfall_time_s"] is None
    np.testing.assert_array_equal(replays["strength_limited"].ctrl, replays["discrete"].ctrl)


def test_verification_section_has_the_documented_keys(verified: tuple[dict, dict]) -> None:
    section, replays = verified
    assert section["passed"] is True
    assert section["discrete"]["passed"] is True
    assert section["discrete"]["tolerance_rad"] == DISCRETE_TOL_RAD
    assert isinstance(section["note"], str) and section["note"]
    for name in ("discrete", "continuous", "strength_limited"):
        part = section[name]
        assert isinstance(part["integrator"], str) and part["integrator"]
        assert part["timestep_s"] == pytest.approx(verify.TIMESTEP_S)
        # The lift is a whole number of steps.
        steps = Task.sample().duration_s / part["timestep_s"]
        assert steps == pytest.approx(round(steps), abs=1e-9)
        assert set(part["max_error_deg"]) == set(JOINTS)
        err = np.abs(replays[name].error_rad)
        for i, joint in enumerate(JOINTS):
            assert part["max_error_deg"][joint] == pytest.approx(np.degrees(err[:, i].max()))
        assert part["max_error_rad"] == pytest.approx(err.max())
        assert part["worst_joint"] in JOINTS
    assert section["discrete"]["integrator"] == "Euler"
    assert "RK4" in section["continuous"]["integrator"]

