"""Approach phase (controllers/approach.py): footprints, slot order, and collision-free approaches
from the evaluation scenarios' starts (numbers over seeded trials, not a smoke test)."""

import math

import pytest
import torch

from controllers.approach import PUSH, STAGE, ApproachPlanner


def _pose(x, y, yaw):
    return torch.tensor([x, y, yaw])


def test_footprint_gap_accounts_for_the_robots_length_and_width():
    planner = ApproachPlanner()  # 0.6 x 0.3 m robots
    side_by_side, _ = planner.footprint_gap(_pose(0.0, 0.4, 0.0), _pose(0.0, 0.0, 0.0))
    end_to_end, unit = planner.footprint_gap(_pose(0.7, 0.0, 0.0), _pose(0.0, 0.0, 0.0))
    crossing, _ = planner.footprint_gap(_pose(0.0, 0.0, 0.5 * math.pi), _pose(0.0, 0.0, 0.0))
    t_bone, _ = planner.footprint_gap(_pose(0.0, 0.55, 0.5 * math.pi), _pose(0.0, 0.0, 0.0))
    assert float(side_by_side) == pytest.approx(0.1, abs=1e-5)
    assert float(end_to_end) == pytest.approx(0.1, abs=1e-5) and unit.tolist() == pytest.approx([1.0, 0.0])
    assert float(crossing) < 0.0
    # nose of one robot 0.55 m from the other's centre line: 0.1 m clear of its side (the old
    # centre-distance repulsion, 0.36 m, would not act at all here)
    assert float(t_bone) == pytest.approx(0.1, abs=1e-5)


def _approach_only(scenario: str, trials: int, seed: int, contact: str = "attached", max_s: float = 10.0, robot: str = "base") -> dict:
    """Run the approach alone (zero commands after hand-over) and count what happened."""
    from physics import EnvConfig, TransportEnv

    env = TransportEnv(EnvConfig(num_envs=trials, scenario=scenario, contact=contact, box_mass=11.0, box_friction=0.5,
                                 robot_box_friction=0.5, episode_length_s=max_s + 1.0, seed=seed, robot=robot))
    env.reset()
    planner = ApproachPlanner()
    planner.reset(env)
    collided = torch.zeros(trials, dtype=torch.bool)
    box_in_stage = torch.zeros(trials, dtype=torch.bool)
    handed_over = torch.zeros(trials, dtype=torch.bool)
    for _ in range(int(max_s / env.dt)):
        commands, pushing = planner.step(env)
        handed_over |= pushing
        if handed_over.all():
            break
        staging = planner.phase == STAGE
        commands = torch.where(pushing[:, None, None], torch.zeros_like(commands), commands)
        _, _, terminated, _, info = env.step(commands)
        collided |= info["robots_collided"]
        box_in_stage |= (info["box_contact"] & staging).any(-1)
        assert not terminated.any(), "an approach must not end an episode"
    return {"collided": int(collided.sum()), "box_in_stage": int(box_in_stage.sum()), "handed_over": int(handed_over.sum()),
            "timeouts": planner.timeouts, "yield_steps": planner.yield_steps, "swap": planner.swap.clone()}


@pytest.mark.parametrize("scenario", ["side_goal", "one_goal", "two_goal"])
def test_approach_reaches_the_slots_without_robot_robot_or_robot_box_contact(scenario):
    """16 seeded trials per scenario, attached: every environment hands over by docking (no
    time-out), with zero robot-robot collisions and no box contact before docking. Before the
    angular slot order and the yield rule, these same trials collided in 12 of 16 (side_goal),
    0 of 16 (one_goal) and 6 of 16 (two_goal) approaches."""
    out = _approach_only(scenario, trials=16, seed=0)
    assert out["collided"] == 0 and out["box_in_stage"] == 0, out
    assert out["handed_over"] == 16 and out["timeouts"] == 0, out
    if scenario == "side_goal":
        assert out["yield_steps"] > 0, out  # the crossing is resolved by the yield rule, not by luck


def test_side_goal_slots_follow_the_robots_order_around_the_box():
    """side_goal: the push heads +y, so robot 1 (starting north-west, going round the west side)
    takes the left (west) slot and robot 0 the right one: no swap. The old straight-line assignment
    swapped 5 of these 8 starts (and all 5 approaches collided)."""
    out = _approach_only("side_goal", trials=8, seed=1, max_s=0.1)
    assert not out["swap"].any()


def test_slots_sit_at_each_robot_models_contact_reach():
    """The slot centre is box half-length + the robot's contact reach + 2 mm behind the box centre:
    0.30 m for ``base`` (its collision box spans the footprint), 0.275 m for the legged robot (the
    front of its head box, checked against the description)."""
    import xml.etree.ElementTree as ET
    from pathlib import Path

    import physics
    from physics.legged import LeggedRobotParams
    from physics.robots import BaseRobotParams
    from physics.scene import BOX_SIZE

    class _Env:
        num_envs, device = 1, "cpu"
        object_pose = torch.zeros(1, 3)
        goal_pos = torch.tensor([[[3.0, 0.0]]])
        goal_index = torch.zeros(1, 2, dtype=torch.long)
        episode_step = torch.zeros(1, dtype=torch.long)

    head = ET.parse(Path(physics.__file__).parent / "assets" / "go1_class.xml").find(".//geom[@name='head']")
    head_front = float(head.get("pos").split()[0]) + float(head.get("size").split()[0])
    assert LeggedRobotParams().head_front == pytest.approx(head_front)
    for params, reach in ((BaseRobotParams(), 0.30), (LeggedRobotParams(), 0.275)):
        env = _Env()
        env.robot_model = type("Model", (), {"params": params})()
        planner = ApproachPlanner()
        planner.reset(env)
        slot, _ = planner.slots(env)
        assert float(slot[0, 0, 0]) == pytest.approx(-(0.5 * BOX_SIZE[0] + reach + 0.002), abs=1e-4)


def test_legged_approach_docks_without_a_time_out():
    """Legged robots (attached contact): both trunks dock and latch before the 12 s hand-over
    time-out. With the slots at the ``base`` footprint's 0.30 m the heads stopped about 3 cm short
    of the box (2.5 cm of geometry and the trot's standing error) and every approach timed out
    (10 of 10, one_goal, seed 0)."""
    pytest.importorskip("mujoco")
    out = _approach_only("one_goal", trials=2, seed=0, max_s=11.5, robot="legged")
    assert out["handed_over"] == 2 and out["timeouts"] == 0, out
    assert out["collided"] == 0 and out["box_in_stage"] == 0, out


def test_approach_geometry_must_be_positive():
    with pytest.raises(ValueError, match=r"contact_reach must be a positive length \[m\] or None .*got -0.1"):
        ApproachPlanner(contact_reach=-0.1)
