"""Differentiable rollouts (physics.diff): forward equal to the environment, tape gradients equal
to central finite differences on smooth contact segments, clear errors."""

from __future__ import annotations

import dataclasses

import pytest
import torch
import warp as wp

from physics import EnvConfig, TransportEnv
from physics.diff import DiffSim, NonDifferentiableSolverError, SimState, rollout

STEPS = 10  # control steps of the checked segments (0.2 s)
REL_TOL = 0.05


def _pushing_env(mass, friction, speed, contact="free", solver="semi_implicit"):
    """Robot 0 behind the box (slightly off-centre), pushing in +x for 0.5 s: a steady push."""
    n = len(mass)
    env = TransportEnv(EnvConfig(num_envs=n, scenario="train", contact=contact, solver=solver))
    env.reset_to(torch.zeros(n, 3), torch.tensor([[[-0.60, 0.05, 0.0], [0.0, 3.0, 0.0]]] * n), torch.tensor([[[5.0, 5.0]]] * n))
    env.set_box_params(mass=torch.tensor(mass), friction=torch.tensor(friction))
    command = torch.zeros(n, 2, 3)
    command[:, 0, 0] = torch.tensor(speed)
    for _ in range(25):
        env.step(command)
    return env, command


def _cost(traj):
    box, robot = traj.object_pose[:, -1], traj.robot_pose[:, -1, 0]
    return box[:, 0] + 0.5 * box[:, 1] + 0.3 * box[:, 2] + 0.2 * robot[:, 0]


@pytest.fixture(scope="module")
def push():
    """A smooth pushing segment: 14 kg, mu 0.4, 0.7 m/s (sliding well above the slip speed)."""
    torch.manual_seed(0)
    env, command = _pushing_env([14.0], [0.4], [0.7])
    sim = DiffSim(1, STEPS)
    gen = torch.Generator().manual_seed(0)
    commands = command[:, None].repeat(1, STEPS, 1, 1) + 0.05 * torch.randn(1, STEPS, 2, 3, generator=gen)
    start = SimState.from_env(env)
    mass, friction = torch.tensor([14.0]), torch.tensor([0.4])
    tape = rollout(sim, commands, mass, friction, start, cost=_cost)
    counts = {int(c.rigid_contact_count.numpy()[0]) for c in sim.contacts[: STEPS * sim.substeps]}

    def cost(commands=commands, mass=mass, friction=friction, start=start):
        return rollout(sim, commands, mass, friction, start, cost=_cost, requires_grad=False).cost

    return dict(sim=sim, commands=commands, start=start, mass=mass, friction=friction, tape=tape, cost=cost, counts=counts)


def _central(f, h):
    return (f(h) - f(-h)) / (2 * h)


def _check(name, f, h, tape_value):
    """FD at h and 2h must agree (the segment is smooth at this scale), then match the tape."""
    fd, fd2 = _central(f, h), _central(f, 2 * h)
    assert torch.allclose(fd, fd2, rtol=0.02, atol=0.0), f"{name}: not smooth at this scale ({fd.item()} vs {fd2.item()})"
    rel = ((tape_value - fd).abs() / fd.abs()).item()
    assert rel < REL_TOL, f"{name}: tape {tape_value.item():.6g} vs central FD {fd.item():.6g} (rel. error {rel:.3f})"


def test_segment_has_no_contact_switch(push):
    # same contact set every substep and the robot touching the box throughout
    assert len(push["counts"]) == 1
    q = push["tape"].trajectory
    gap = q.object_pose[0, :, 0] - q.robot_pose[0, :, 0, 0] - 0.595
    assert (gap < 0).all()


def test_mass_gradient_matches_finite_differences(push):
    # h = 0.2 kg (1.4 % of the mass): the box's contact stiffness scales with its mass, so the cost's
    # mass sensitivity is small (~1.6e-3 per kg) and float32 round-off of the rollout (~1e-6 in the
    # cost) would dominate central differences at h = 0.02 kg.
    _check("mass", lambda h: push["cost"](mass=push["mass"] + h), 0.2, push["tape"].grads["box_mass"])


def test_friction_gradient_matches_finite_differences(push):
    # h = 2e-3 (0.5 % of mu): above the rollout's float32 round-off, like the mass step
    _check("friction", lambda h: push["cost"](friction=push["friction"] + h), 2e-3, push["tape"].grads["box_friction"])


@pytest.mark.parametrize("index", [(0, 0, 0), (3, 0, 0), (8, 0, 0), (6, 0, 1), (2, 0, 2)])
def test_command_gradient_matches_finite_differences(push, index):
    t, robot, k = index

    def f(h):
        e = torch.zeros_like(push["commands"])
        e[0, t, robot, k] = h
        return push["cost"](commands=push["commands"] + e)

    # h = 0.04 m/s: some entries' sensitivity is ~2e-3, where float32 round-off of the rollout
    # spoils central differences at 0.01 m/s
    _check(f"command {index}", f, 0.04, push["tape"].grads["commands"][:, t, robot, k])


def test_initial_velocity_gradient_matches_finite_differences(push):
    def f(h):
        qd = push["start"].body_qd.clone()
        qd[0, 0, 0] += h
        return push["cost"](start=dataclasses.replace(push["start"], body_qd=qd))

    _check("initial box vx", f, 0.01, push["tape"].grads["body_qd"][:, 0, 0])


def test_free_sliding_box_gradients_closed_form():
    """A box sliding alone at v0 decelerates at mu g: x(t) = v0 t - mu g t^2 / 2, so
    dx/dmu = -g t^2 / 2 and dx/dv0 = t (sliding throughout; rigid-body penalty contact)."""
    env = TransportEnv(EnvConfig(num_envs=1, scenario="train"))
    env.reset_to(torch.zeros(1, 3), torch.tensor([[[-4.0, 0.0, 0.0], [-4.0, 3.0, 0.0]]]), torch.tensor([[[5.0, 5.0]]]))
    for _ in range(10):  # settle on the ground
        env.step(torch.zeros(1, 2, 3))
    env.body_qd[:, 0, 0] = 1.5
    sim = DiffSim(1, STEPS)
    out = rollout(sim, torch.zeros(1, STEPS, 2, 3), 11.0, 0.5, SimState.from_env(env), cost=lambda tr: tr.object_pose[:, -1, 0])
    t = STEPS * env.dt
    assert out.grads["box_friction"].item() == pytest.approx(-9.81 * t**2 / 2, rel=0.03)
    assert out.grads["body_qd"][0, 0, 0].item() == pytest.approx(t, rel=0.03)
    assert abs(out.grads["box_mass"].item()) < 1e-4  # the slide does not depend on the mass


@pytest.mark.parametrize("contact", ["free", "attached"])
def test_forward_equals_environment_with_and_without_gradients(contact):
    env, command = _pushing_env([11.0, 8.0], [0.5, 0.4], [0.5, 0.8], contact=contact)
    start = SimState.from_env(env)
    gen = torch.Generator().manual_seed(1)
    commands = command[:, None].repeat(1, STEPS, 1, 1) + 0.1 * torch.randn(2, STEPS, 2, 3, generator=gen)
    reference = []
    for t in range(STEPS):
        env.step(commands[:, t])
        reference.append(env.body_q.clone())
    reference = torch.stack(reference, 1)
    sim = DiffSim(2, STEPS, contact=contact)
    plain = rollout(sim, commands, torch.tensor([11.0, 8.0]), torch.tensor([0.5, 0.4]), start, requires_grad=False)
    taped = rollout(sim, commands, torch.tensor([11.0, 8.0]), torch.tensor([0.5, 0.4]), start, cost=_cost)
    assert torch.equal(plain.trajectory.body_q[:, 1:], reference)
    assert torch.equal(taped.trajectory.body_q, plain.trajectory.body_q)
    assert torch.equal(taped.trajectory.body_qd, plain.trajectory.body_qd)
    if contact == "attached":
        assert bool(env.latched[:, 0].all())


def test_window_covering_the_rollout_is_the_exact_gradient(push):
    windowed = rollout(push["sim"], push["commands"], push["mass"], push["friction"], push["start"], cost=_cost, window=STEPS)
    for key, value in push["tape"].grads.items():
        assert torch.equal(windowed.grads[key], value), key
    short = rollout(push["sim"], push["commands"], push["mass"], push["friction"], push["start"], cost=_cost, window=2)
    # truncation keeps the last window's command gradients and drops the earlier windows' carry-over
    assert torch.equal(short.grads["commands"][:, -2:], push["tape"].grads["commands"][:, -2:])
    assert not torch.allclose(short.grads["commands"][:, 0], push["tape"].grads["commands"][:, 0])


def test_torch_autograd_through_the_trajectory(push):
    """Without ``cost`` the trajectory is part of torch's graph; backward equals the cost path."""
    commands = push["commands"].clone().requires_grad_(True)
    mass = push["mass"].clone().requires_grad_(True)
    out = rollout(push["sim"], commands, mass, push["friction"], push["start"])
    _cost(out.trajectory).sum().backward()
    assert torch.equal(commands.grad, push["tape"].grads["commands"])
    assert torch.equal(mass.grad, push["tape"].grads["box_mass"])
    assert wp.to_torch(push["sim"].commands.grad).abs().sum() == 0  # the sim's gradient buffers are cleared after a backward


def test_xpbd_gradient_is_a_clear_error():
    env, command = _pushing_env([11.0], [0.5], [0.5], solver="xpbd")
    sim = DiffSim(1, 3, solver="xpbd")
    commands = command[:, None].repeat(1, 3, 1, 1)
    start = SimState.from_env(env)
    with pytest.raises(NonDifferentiableSolverError, match="xpbd.*differentiable solvers: semi_implicit"):
        rollout(sim, commands, 11.0, 0.5, start, cost=_cost)
    # a forward rollout with XPBD still runs and follows the XPBD environment (to rounding: XPBD
    # ping-pongs between its buffers, which differ between the env's two states and one per substep)
    plain = rollout(sim, commands, 11.0, 0.5, start, requires_grad=False)
    for t in range(3):
        env.step(commands[:, t])
        assert torch.allclose(plain.trajectory.body_q[:, t + 1], env.body_q, atol=1e-6, rtol=0.0)


def test_stale_tape_and_bad_inputs_are_refused(push):
    sim = push["sim"]
    out = rollout(sim, push["commands"].clone().requires_grad_(True), push["mass"], push["friction"], push["start"])
    rollout(sim, push["commands"], push["mass"], push["friction"], push["start"], requires_grad=False)
    with pytest.raises(RuntimeError, match="tape is gone"):
        _cost(out.trajectory).sum().backward()
    with pytest.raises(ValueError, match=r"commands must have shape \[1, T, 2, 3\]"):
        rollout(sim, torch.zeros(1, STEPS + 1, 2, 3), 11.0, 0.5, push["start"])
    with pytest.raises(ValueError, match="box_mass must be positive"):
        rollout(sim, push["commands"], -1.0, 0.5, push["start"])
