"""The five real-world counterpart scenarios: registration, what their texts name, collision geometry."""

import pytest
import torch

from colf_mb.perception.debug import make_scene, perceive_once
from colf_mb.perception.grounding import BuiltinGrounder
from colf_mb.perception.scene_objects import named_objects
from colf_mb.perception.tasks import get_task
from colf_mb.scenarios import REAL_WORLD, SUCCESS_MARGIN, register_real_world, success_rate
from physics import EnvConfig, TransportEnv
from physics.scenarios import scenario_names
from physics.scene import ShapeSpec

GOAL_OBJECTS = {
    "multi_identical_chairs": ["chair0", "chair1", "chair2"],
    "multi_colored_chairs": ["chair_blue"],
    "different_height_boxes": ["box_tall"],
    "single_fridge": ["fridge"],
    "clustered_cases": ["case_orange"],
}


register_real_world()  # explicit: importing colf_mb.scenarios registers nothing


def test_importing_registers_nothing_and_registration_is_explicit():
    import subprocess
    import sys

    code = ("import colf_mb.scenarios as s, physics.scenarios as p\n"
            "from physics import EnvConfig\n"
            "assert 'single_fridge' not in p.scenario_names()\n"
            "try:\n    EnvConfig(num_envs=1, scenario='single_fridge')\nexcept ValueError as e:\n    print(e)\n"
            "assert s.register_real_world() == s.register_real_world() == tuple(s.REAL_WORLD)\n"
            "print(EnvConfig(num_envs=1, scenario='single_fridge').scenario)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    error, name = out.stdout.strip().splitlines()[-2:]
    assert "unknown scenario 'single_fridge'" in error and "colf_mb.scenarios.register_real_world()" in error
    assert name == "single_fridge"


def test_a_scenario_is_one_definition_and_its_task_is_read_from_it():
    from physics.scenarios import Scenario, get_scenario, register_scenario

    fridge = get_scenario("single_fridge")
    task = get_task("single_fridge")
    assert (task.object_text, task.goal_text, task.looks) == (fridge.object_text, "Fridge", dict(fridge.looks))
    assert get_task("two_goal").goal_text == "Green cylinder"
    register_scenario(fridge)  # the same definition again: no change
    with pytest.raises(ValueError, match="'single_fridge' is registered already with another definition"):
        register_scenario(Scenario("single_fridge", 1, True, fridge.sample, "another fridge"))


def test_five_scenarios_are_registered_with_their_instructions():
    assert set(REAL_WORLD) == set(GOAL_OBJECTS)
    assert set(GOAL_OBJECTS) <= set(scenario_names())
    assert [sc.title for sc in REAL_WORLD.values()] == [
        "Multi-Identical-Chairs", "Multi-Colored-Chairs", "Different-Height-Boxes", "Single-Fridge", "Clustered-Cases"]


@pytest.mark.parametrize("name", list(GOAL_OBJECTS))
def test_goal_text_names_exactly_the_goal_landmarks(name):
    env = make_scene(name)
    task = get_task(name)
    from colf_mb.perception.camera import apply_looks
    from colf_mb.perception.objects import ENV_LOOKS

    looks = {**ENV_LOOKS, **task.looks}
    apply_looks(env.model, looks)  # every shape has a look
    goals = named_objects(env, looks, task.goal_text)
    assert sorted(o.name for o in goals) == GOAL_OBJECTS[name]
    landmarks = env.goal_pos[0]
    for o in goals:  # each named goal object is a landmark (a goal of the environment), not a prop
        assert (landmarks - o.xy[0]).norm(dim=-1).min() < 1e-6
    assert [o.name for o in named_objects(env, looks, task.object_text)] == ["box"]


@pytest.mark.parametrize("name,prop_x", [("single_fridge", None), ("multi_colored_chairs", 1.0)])
def test_pushed_box_stops_at_the_minimum_achievable_distance(name, prop_x):
    """A robot pushes the box straight at the goal landmark (or, with prop_x, at the static yellow
    chair prop at (1.0, 0)): the box stops with its face on the collision footprint."""
    env = TransportEnv(EnvConfig(num_envs=1, scenario=name))
    goal = env.scenario.sample(1, torch.Generator().manual_seed(0), "cpu")[2]
    target = torch.tensor([prop_x, 0.0]) if prop_x is not None else goal[0, 0]
    start = target - torch.tensor([1.2, 0.0])
    env.reset_to(torch.cat([start, torch.zeros(1)])[None], torch.tensor([[[start[0] - 0.6, start[1], 0.0], [-3.0, 3.0, 0.0]]]), goal)
    push = torch.tensor([[[0.4, 0.0, 0.0], [0.0, 0.0, 0.0]]])
    for _ in range(200):
        env.step(push)
    gap = (env.object_pose[0, :2] - target).norm().item()
    assert gap == pytest.approx(REAL_WORLD[name].min_distance, abs=0.03)


def test_success_is_within_the_margin_of_the_minimum_distance():
    m = REAL_WORLD["single_fridge"].min_distance
    d = torch.tensor([m, m + SUCCESS_MARGIN - 1e-4, m + SUCCESS_MARGIN + 1e-3, 2.0])
    assert success_rate("single_fridge", d) == 0.5


def test_builtin_grounder_picks_the_blue_chair_among_distractors():
    env = make_scene("multi_colored_chairs", seed=0, face="goal", num_envs=2)
    res = perceive_once(env, "Blue chair", BuiltinGrounder())
    err = (res["detection"].point[:, :2] - env.goal_pos[:, 0].repeat_interleave(2, 0)).norm(dim=-1)
    assert res["detection"].found.all() and err.max() < 0.3, err.tolist()


def test_shape_spec_rejects_bad_geometry():
    with pytest.raises(ValueError, match="valid choices: box, cylinder"):
        ShapeSpec("sphere", (0.1,))
    with pytest.raises(ValueError, match="3 positive numbers"):
        ShapeSpec("box", (0.1, 0.2))
