"""``colf-mb bench mpc``: one closed-loop episode of a model-based controller, with solve timing."""

from __future__ import annotations

import time

from physics.hardware import machine_description

CONTROLLER_KINDS = ("lf_mpc", "centralised_mpc", "linear_mpc")
"""The model-based controllers ``colf-mb bench mpc`` times, by their registry names."""


def make_controller(kind: str, horizon: int = 20, solver: str | None = None, options: dict | None = None):
    """The controller named ``kind`` (``leader``: leader-follower NMPC, ``centralised``, ``linear``)."""
    from controllers.centralised_mpc import DEFAULT_CENTRALISED_SOLVER, CentralisedMPC
    from controllers.lf_mpc import DEFAULT_LEADER_SOLVER, LfMPC
    from controllers.linear_mpc import LinearMPC

    if kind == "lf_mpc":
        return LfMPC(solver=solver or DEFAULT_LEADER_SOLVER, horizon=horizon, options=options)
    if kind == "centralised_mpc":
        return CentralisedMPC(solver=solver or DEFAULT_CENTRALISED_SOLVER, horizon=horizon, options=options)
    if kind == "linear_mpc":
        if solver not in (None, "osqp"):
            raise ValueError(f"the linear MPC solves with OSQP only; got solver {solver!r}")
        return LinearMPC(horizon=horizon, options=options)
    raise ValueError(f"unknown controller {kind!r}; valid: {list(CONTROLLER_KINDS)}")


def bench_mpc(kind: str, horizon: int = 20, solver: str | None = None, contact: str = "attached", scenario: str = "one_goal",
              episode_s: float = 20.0, seed: int = 0, options: dict | None = None) -> dict:
    """Run one episode (one environment) and report the planner's solve statistics.

    Returns median_ms, p95_ms (wall time per solve [ms]; for ``linear`` also qp_median_ms /
    qp_p95_ms: the OSQP solve alone), solves, failures, cold solves, cold and warm retries (NMPC),
    fallbacks, the episode's final distance to the landmark [m], and the machine.
    """

    from physics.closed_loop import rollout
    from physics import EnvConfig, TransportEnv

    controller = make_controller(kind, horizon, solver, options)
    env = TransportEnv(EnvConfig(num_envs=1, scenario=scenario, contact=contact, seed=seed, episode_length_s=episode_s))
    env.reset()
    start = time.perf_counter()
    result = rollout(env, controller)
    stats = controller.stats()
    return {
        "controller": kind,
        "solver": "osqp" if kind == "linear_mpc" else controller.options.solver,
        "qp_solver": controller.options.qp_solver if kind != "linear_mpc" and controller.options.solver == "sqpmethod" else None,
        "horizon": horizon,
        "dt": controller.options.dt,
        "contact": contact,
        "scenario": scenario,
        "seed": seed,
        **{k: stats[k] for k in ("median_ms", "p95_ms", "solves", "failures", "cold_solves", "cold_retries", "warm_retries", "fallback_shifted", "fallback_zero", "nan_commands", "approach_timeouts")},
        **{k: stats[k] for k in ("qp_median_ms", "qp_p95_ms") if k in stats},
        "failure_statuses": stats["failure_statuses"],
        "final_distance_m": float(result.final_distance[0]),
        "episode_wall_s": time.perf_counter() - start,
        "machine": machine_description(),
    }
