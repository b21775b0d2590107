"""NMPC and linear MPC: option validation, solves, forced failures and their fallback, closed loop."""

from __future__ import annotations

import os
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import torch

from controllers.centralised_mpc import CentralisedMPC
from controllers.lf_mpc import LfMPC
from controllers.linear_mpc import LinearMPC, LinearMPCSolver, build_qp_data
from controllers.model import TransportParams
from controllers.nmpc import NMPCOptions, RigidTransportNMPC
from tests.helpers import make_env

PARAMS = TransportParams.from_physics()
DATA = Path(__file__).parent / "data"


def test_bad_options_give_clear_errors():
    with pytest.raises(ValueError, match="horizon must be an int >= 1"):
        NMPCOptions(horizon=-5)
    with pytest.raises(ValueError, match=r"unknown solver 'snopt'; valid: \['sqpmethod', 'ipopt', 'fatrop', 'osqp_sqp'\]"):
        NMPCOptions(solver="snopt")
    with pytest.raises(ValueError, match="unknown qp_solver 'gurobi'.*valid"):
        NMPCOptions(qp_solver="gurobi")
    with pytest.raises(ValueError, match="fatrop needs explicit dynamics"):
        NMPCOptions(solver="fatrop", integrator="trapezoidal")
    with pytest.raises(ValueError, match=r"unknown cold_retry_solver 'snopt'; valid: \['sqpmethod', 'ipopt', 'fatrop', 'osqp_sqp', 'none'\]"):
        NMPCOptions(cold_retry_solver="snopt")
    with pytest.raises(ValueError, match=r"cold_retry_max_iter must be > max_iter \(30\) when cold_retry_solver is the solver"):
        NMPCOptions(solver="sqpmethod", cold_retry_solver="sqpmethod", cold_retry_max_iter=30)
    with pytest.raises(ValueError, match="warm_retry must be a bool"):
        NMPCOptions(warm_retry=1)
    with pytest.raises(ValueError, match="cold_retry_max_iter must be an int >= 1"):
        NMPCOptions(cold_retry_max_iter=0)
    with pytest.raises(ValueError, match="fatrop needs explicit dynamics"):
        NMPCOptions(cold_retry_solver="fatrop", integrator="trapezoidal")
    with pytest.raises(ValueError, match="unknown NMPC option.*valid:.*horizon"):
        NMPCOptions.create(horizn=20)
    with pytest.raises(ValueError, match="unknown NMPC mode 'swarm'; valid"):
        RigidTransportNMPC("swarm", PARAMS)
    with pytest.raises(ValueError, match="box_mass must be a finite number > 0"):
        TransportParams.from_physics(box_mass=-2.0)
    with pytest.raises(ValueError, match="w_pos must be a finite number >= 0"):
        LfMPC(options={"w_pos": -1.0})


@pytest.fixture(scope="module")
def centralised_nmpc():
    return RigidTransportNMPC("centralised", PARAMS, NMPCOptions(solver="sqpmethod"))


def _solve(planner, x0):
    p = (planner.nmpc if isinstance(planner, LinearMPCSolver) else planner).nominal_parameters(x0)
    return planner.solve(p[:6], p[6:69], p[69:71], p[71:74], p[74:77])


@pytest.mark.parametrize("solver", ["sqpmethod", "ipopt", "osqp_sqp"])
def test_nmpc_plans_toward_the_target(solver):
    """Box at rest 1.5 m behind the target: the plan accelerates forward, respects the box speed
    bound and ends near the target; both solvers agree on the first command."""
    # osqp_sqp from the cold guess: 15 QPs here (2026-12-17); 50 allowed, and no retry, so that
    # its own solution is tested
    extra = {"max_iter": 50, "cold_retry_solver": "none"} if solver == "osqp_sqp" else {}
    nmpc = RigidTransportNMPC("leader", PARAMS, NMPCOptions(solver=solver, horizon=20, **extra))
    result = _solve(nmpc, [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert result.success and not result.cold_retry, result.status
    assert result.twist0[0] > 0.2
    assert np.abs(result.states[1:, 3:5]).max() <= 0.8 + 1e-4
    assert result.states[-1, 0] > -0.2  # 2 s later the box is most of the way to x* = 0.5


def test_osqp_sqp_reaches_ipopts_optimum_and_retries_what_it_does_not_converge():
    """The leader's default solver (Gauss-Newton SQP on OSQP): warm-started from IPOPT's shifted
    solution of the same problem it converges to IPOPT's plan (to the NLP tolerances,
    not bitwise: ADMM and the interior point stop at different points inside them). With
    max_iter 1 the first QP does not converge it, and ``warm_retry`` hands the solve to IPOPT from
    the same warm start: both statuses are reported, nothing unconverged is a success."""
    x0, target = [-1.0, 0.1, 0.1, 0.3, 0.0, 0.0], (0.5, 0.0, 0.0)
    ipopt = RigidTransportNMPC("leader", PARAMS, NMPCOptions(solver="ipopt"))
    p = ipopt.nominal_parameters(x0, target)
    first = _solve_p(ipopt, p)
    assert first.success, first.status
    reference = _solve_p(ipopt, p, first.warm_start)
    # the warm start is shifted while x_init stays: a hard restart (9 QPs here, 2026-12-17), so the
    # limit is 30 (closed-loop warm solves take 1-3, controllers/README.md, "Leader solver")
    sqp = RigidTransportNMPC("leader", PARAMS, NMPCOptions(solver="osqp_sqp", max_iter=30, warm_retry=True))
    warm = {**first.warm_start, "lam_g0": first.warm_start["lam_g0"][sqp._dual_shift[: sqp._lbg.size]]}
    result = _solve_p(sqp, p, warm)
    assert result.success and not result.warm_retry and 1 <= result.iterations <= 30, result.status
    np.testing.assert_allclose(result.twists, reference.twists, atol=5e-3)
    once = RigidTransportNMPC("leader", PARAMS, NMPCOptions(solver="osqp_sqp", max_iter=1, warm_retry=True))
    retried = _solve_p(once, p, warm)
    assert retried.success and retried.warm_retry and not retried.cold_retry, retried.status
    assert retried.status == "osqp_sqp: Maximum_Iterations_Exceeded; ipopt: Solve_Succeeded"
    plain = RigidTransportNMPC("leader", PARAMS, NMPCOptions(solver="osqp_sqp", max_iter=1))
    failed = _solve_p(plain, p, warm)
    assert not failed.success and failed.status == "Maximum_Iterations_Exceeded" and failed.warm_start is None


def test_nmpc_solvers_agree_on_the_centralised_problem():
    """sqpmethod (Gauss-Newton) and IPOPT (exact Hessian) reach the same optimum. (The leader's
    problem is non-convex: from this start they find two local optima 1 % apart in cost.)"""
    first = [_solve(RigidTransportNMPC("centralised", PARAMS, NMPCOptions(solver=s)), [-1.0, 0.1, 0.1, 0.0, 0.0, 0.0]).twist0
             for s in ("sqpmethod", "ipopt")]
    np.testing.assert_allclose(first[0], first[1], atol=2e-3)


def test_cold_solve_that_does_not_converge_is_retried():
    """Horizon 10, box 1.25 m short of its target: from the cold guess sqpmethod does not converge
    in 30 Gauss-Newton iterations. The cold retry (IPOPT) solves the same problem from the same
    guess; both statuses are reported, and its plan is the optimum that sqpmethod reaches when
    given 200 iterations. Without the retry the cold solve fails; warm solves are never retried."""
    x0, target = [-1.35, 0.08, 0.0, 0.0, 0.0, 0.0], (-0.1, 0.03, -0.04)
    plain = RigidTransportNMPC("centralised", PARAMS, NMPCOptions(horizon=10, cold_retry_solver="none"))
    p = plain.nominal_parameters(x0, target)
    first = _solve_p(plain, p)
    assert not first.success and first.status == "Maximum_Iterations_Exceeded" and first.cold and not first.cold_retry
    assert plain.retry_solver is None
    nmpc = RigidTransportNMPC("centralised", PARAMS, NMPCOptions(horizon=10))
    result = _solve_p(nmpc, p)
    assert result.success and result.cold and result.cold_retry, result.status
    assert result.status == "sqpmethod: Maximum_Iterations_Exceeded; ipopt: Solve_Succeeded"
    assert result.iterations > 30 and result.warm_start is not None
    long = RigidTransportNMPC("centralised", PARAMS, NMPCOptions(horizon=10, cold_retry_solver="sqpmethod", cold_retry_max_iter=200))
    converged = _solve_p(long, p)
    assert converged.success and converged.cold_retry, converged.status
    np.testing.assert_allclose(result.twists, converged.twists, atol=5e-3)  # a flat optimum: both stop within 3e-3
    warm = _solve_p(nmpc, p, result.warm_start)
    assert warm.success and not warm.cold and not warm.cold_retry


def test_centralised_horizon_10_closed_loop_has_no_failed_solves():
    """The default centralised NMPC at horizon 10, one seeded one_goal episode (8 s, 30 solves):
    every solve converges and the box reaches the goal. Before the cold retry the first, cold solve
    hit sqpmethod's 30-iteration limit, left no warm start, and so did every later solve (30 of
    30 failed; zero-twist fallback, box 1.85 m from the goal)."""
    from controllers.bench import bench_mpc

    out = bench_mpc("centralised_mpc", horizon=10, episode_s=8.0, seed=0)
    assert out["solves"] == 30 and out["failures"] == 0, out
    assert out["cold_solves"] == 1 and out["fallback_zero"] == 0 and out["nan_commands"] == 0
    assert out["final_distance_m"] < 0.65


def test_linear_mpc_matches_nmpc_near_the_linearisation_point(centralised_nmpc):
    """From rest the first QP step's translation is close to the converged NMPC's (same problem,
    linearised: the yaw coupling is where the two differ most, same sign, smaller)."""
    x0 = [-1.0, 0.1, 0.1, 0.0, 0.0, 0.0]
    nonlinear = _solve(centralised_nmpc, x0)
    linear = _solve(LinearMPCSolver(centralised_nmpc), x0)
    assert linear.success, linear.status
    assert np.isfinite(linear.qp_ms)
    np.testing.assert_allclose(linear.twist0[:2], nonlinear.twist0[:2], atol=0.05)
    assert 0 < linear.twist0[2] < nonlinear.twist0[2]


def test_equilibrated_qp_has_the_unscaled_qps_solution(centralised_nmpc):
    """qp_data's build-time scaling changes the QP's coordinates only: solved tightly, its step
    D x equals the step of the unscaled QP solved by OSQP with its own scaling; the compiled and
    the SX qp_data agree to rounding."""
    import osqp
    import scipy.sparse as sp

    from controllers.linear_mpc import OSQPSettings, _unscaled_qp

    tight = OSQPSettings(eps_abs=1e-9, eps_rel=1e-9, max_iter=100000)
    lin = LinearMPCSolver(centralised_nmpc, tight)
    p = centralised_nmpc.nominal_parameters([-0.5, -0.3, -0.2, 0.3, 0.05, 0.1])
    scaled = _solve_p(lin, p)
    assert scaled.success, scaled.status
    sx = LinearMPCSolver(centralised_nmpc, tight, compiled=False)
    data, sx_data = lin.evaluate(p), sx.evaluate(p)
    for name in data:
        # not bitwise: the C compiler may contract a*b+c into FMA or reorder (flags, CPU), the SX VM
        # does not; the same expressions agree to a few ulps of the entries' scale
        np.testing.assert_allclose(data[name], sx_data[name], rtol=1e-12, atol=1e-12 * np.abs(sx_data[name]).max(), err_msg=name)
    assert np.ptp(data["D"]) > 0.1 and np.ptp(data["E"]) > 0.1  # the scaling is not the identity
    outs, no_lower, no_upper, _ = _unscaled_qp(centralised_nmpc)
    w_bar, P, q, A, lower, upper = (np.asarray(v) for v in ca.Function("raw", [centralised_nmpc._P], outs)(p))
    prob = osqp.OSQP()
    prob.setup(P=sp.csc_matrix(P), q=q.ravel(), A=sp.csc_matrix(A), l=np.where(no_lower, -np.inf, lower.ravel()),
               u=np.where(no_upper, np.inf, upper.ravel()), verbose=False, polishing=False, eps_abs=1e-9, eps_rel=1e-9, max_iter=100000)
    res = prob.solve(raise_error=False)
    assert res.info.status_val == osqp.SolverStatus.OSQP_SOLVED
    w = w_bar.ravel() + res.x
    np.testing.assert_allclose(scaled.twists, w[centralised_nmpc._c_index], atol=1e-6)
    np.testing.assert_allclose(scaled.states, w[centralised_nmpc._x_index], atol=1e-6)


def _solve_p(planner, p, warm=None):
    return planner.solve(p[:6], p[6:69], p[69:71], p[71:74], p[74:77], warm)


def test_linear_mpc_rejects_non_finite_qp_data_and_shifts_its_duals(centralised_nmpc):
    """qp_data's own check flags data that overflows (1e300 m/s) before OSQP sees it; a warm start
    carries the duals one interval forward, as it does the primal solution."""
    lin = LinearMPCSolver(centralised_nmpc)
    p = centralised_nmpc.nominal_parameters()
    assert lin._invalid(lin.evaluate(p)) == ""
    fast = p.copy()
    fast[3] = fast[5] = 1e300
    data = lin.evaluate(fast)
    assert not all(np.isfinite(data[k]).all() for k in ("P", "q", "A", "l", "u"))
    assert lin._invalid(data) == "non-finite QP data"
    result = _solve_p(lin, fast)
    assert not result.success and result.status == "non-finite QP data"
    first = _solve_p(lin, p)
    assert first.success, first.status
    y = first.warm_start["prob"]._solver.solution.y
    per = (centralised_nmpc._lbg.size - 6) // centralised_nmpc.options.horizon
    stage = slice(6 + per, 6 + 2 * per)  # interval 1's rows become interval 0's
    np.testing.assert_allclose(first.warm_start["y"][6 : 6 + per], y[stage] * lin._dual_ratio[6 : 6 + per])
    np.testing.assert_array_equal(lin._dual_shift[6 : 6 + per], np.arange(6 + per, 6 + 2 * per))
    second = _solve_p(lin, p, first.warm_start)
    assert second.success and second.iterations <= first.iterations


def _push_ready_env(contact="attached", num_envs=1):
    """Box with both robots already docked behind it (hand-over happens at the first act)."""
    env = make_env(num_envs=num_envs, contact=contact, scenario="one_goal", episode_length_s=6.0)
    env.reset()
    slots = torch.tensor([[-0.597, -0.2, 0.0], [-0.597, 0.2, 0.0]])
    env.reset_to(torch.tensor([[-1.2, 0.0, 0.0]]).expand(num_envs, 3), slots.expand(num_envs, 2, 3).clone() + torch.tensor([-1.2, 0.0, 0.0]),
                 torch.tensor([[[0.5, 0.0]]]).expand(num_envs, 1, 2))
    return env


def _run(env, controller, steps):
    obs = env.observe()
    controller.reset(env)
    for _ in range(steps):
        actions = controller.act(env, obs)
        assert torch.isfinite(actions).all()
        obs, _, terminated, _, _ = env.step(actions)
        assert not terminated.any()
    return actions


@pytest.mark.parametrize("make", [lambda: CentralisedMPC(horizon=5), lambda: LinearMPC(horizon=5)], ids=["nmpc", "linear"])
def test_impossible_bound_triggers_counted_fallbacks(make):
    """After 10 good solves, an impossible bound (box speed >= 5 m/s 0.1 s ahead, while the robots'
    command limit is 1 m/s) makes every solve fail: the controller falls back to its last plan (5
    intervals), shifted, then to zero, counts every failure, and sends only finite commands."""
    env = _push_ready_env()
    controller = make()
    _run(env, controller, 50)  # 10 solves at 10 Hz
    good = controller.stats()
    assert good["solves"] == 10 and good["failures"] == 0
    planner = next(iter(controller._planners.values()))
    nmpc = planner.nmpc if isinstance(planner, LinearMPCSolver) else planner
    nmpc._lbw[nmpc._x_index[1, 3]] = 5.0  # box vx at node 1 >= 5 m/s: infeasible
    if isinstance(planner, LinearMPCSolver):
        planner.qp_data = build_qp_data(nmpc)  # the QP's bounds are built from the NMPC's
    actions = _run_continue(env, controller, 40)  # 8 failing solves
    stats = controller.stats()
    assert stats["solves"] == 18 and stats["failures"] == 8
    assert stats["fallback_shifted"] == 4  # the last good plan has 5 intervals: 4 more after the first
    assert stats["fallback_zero"] == 4
    assert stats["nan_commands"] == 0
    assert torch.all(actions == 0)  # plan exhausted: zero command


def _run_continue(env, controller, steps):
    obs = env.observe()
    for _ in range(steps):
        actions = controller.act(env, obs)
        assert torch.isfinite(actions).all()
        obs, *_ = env.step(actions)
    return actions


def test_centralised_regression_against_stored_trajectory():
    """3 s of the centralised NMPC from the docked start: box trajectory equals the stored one."""
    env = _push_ready_env()
    controller = CentralisedMPC()
    obs = env.observe()
    controller.reset(env)
    poses = []
    for _ in range(150):
        obs, *_ = env.step(controller.act(env, obs))
        poses.append(env.object_pose[0].numpy().copy())
    poses = np.asarray(poses)[::10]
    stored = DATA / "centralised_mpc_docked_3s.npy"
    if os.environ.get("COLF_REGENERATE_CONTROLLER_DATA"):  # deliberate, after a physics change; then commit it
        np.save(stored, poses)
    assert stored.exists(), f"{stored} missing: regenerate with COLF_REGENERATE_CONTROLLER_DATA=1"
    np.testing.assert_allclose(poses, np.load(stored), atol=5e-3)
    assert poses[-1, 0] - poses[0, 0] > 0.6  # it is pushing toward the goal at x = 0.5


def test_leader_follower_reaches_the_goal_from_the_scenario_start():
    """one_goal, attached, 2 trials: approach, hand-over, push; the box ends within 0.65 m."""
    from colf_mb.evaluation import evaluate

    controller = LfMPC()
    out = evaluate(controller, scenario="one_goal", trials=2, contact="attached", seed=3, episode_length_s=16.0)
    assert out["sr_065"] == 1.0, out
    assert out["terminated"] == 0.0
    stats = controller.stats()
    assert stats["approach_timeouts"] == 0 and stats["nan_commands"] == 0
    assert stats["failures"] <= 0.05 * stats["solves"], stats


def test_all_model_based_controllers_implement_the_protocol():
    from physics.controller import Controller
    from controllers import REGISTERED
    from colf_mb.registry import make_controller

    for name in REGISTERED:
        controller = make_controller(name)
        assert isinstance(controller, Controller) and controller.name == name
