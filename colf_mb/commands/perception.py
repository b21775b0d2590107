"""``colf-mb perceive``, ``colf-mb render``, ``colf-mb bench perception`` / ``bench perception-error``."""

from __future__ import annotations

import typer

from colf_mb.jsonout import dumps

GROUNDER_HELP = "builtin (shipped network) or clipseg (transformers, local weights only)."
CAMERA_HELP = "fast (96 x 56 px) or paper (1280 x 720 px, resized to 224 x 224 before grounding)."


def register(groups: dict) -> None:
    _register_perceive(groups)
    _register_render(groups)
    _register_bench(groups)


def _setup(scenario: str, seed: int, face_object: bool, face_goal: bool, grounder: str, clipseg_dir, width: int, height: int):
    import torch

    from colf_mb.perception.camera import CameraSpec
    from colf_mb.perception.debug import make_scene
    from colf_mb.perception.grounding import make_grounder

    torch.set_num_threads(1)
    if face_object and face_goal:
        raise typer.BadParameter("give at most one of --face-object and --face-goal")
    face = "object" if face_object else "goal" if face_goal else None
    env = make_scene(scenario, seed=seed, face=face)
    return env, make_grounder(grounder, clipseg_dir=clipseg_dir), CameraSpec(width=width, height=height)


def _localize_cfg(component: str, depth: str, centre: str):
    from colf_mb.perception.localize import LocalizeConfig

    return LocalizeConfig(component=component, depth=depth, centre=centre)


def _register_perceive(groups: dict) -> None:
    @groups["root"].command("perceive")
    def perceive_cmd(
        scenario: str = typer.Option("one_goal", help="Scenario (one_goal, two_goal, or a real-world counterpart)."),
        text: str = typer.Option("Red box", help="Instruction naming the target."),
        seed: int = typer.Option(0, help="Seed of the scenario's first frame."),
        face_object: bool = typer.Option(False, "--face-object", help="Turn each robot toward the box first."),
        face_goal: bool = typer.Option(False, "--face-goal", help="Turn each robot toward its goal landmark first."),
        grounder: str = typer.Option("builtin", help=GROUNDER_HELP),
        clipseg_dir: str = typer.Option(None, help="Local CLIPSeg directory (clipseg grounder)."),
        width: int = typer.Option(96, help="Camera width [px]."),
        height: int = typer.Option(56, help="Camera height [px]."),
        component: str = typer.Option("all", help="2D location: all (centroid of all pixels above 0.5, paper) or largest."),
        depth: str = typer.Option("near", help="Depth: near (nearest surface of the mask), pixel (at the 2D location, paper) or median."),
        centre: str = typer.Option("extent", help="surface (the back-projected point) or extent (moved to the target's centre)."),
        as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    ) -> None:
        """Render the first frame from both robots, ground TEXT, back-project; print estimate, truth, error."""
        from colf_mb.perception.debug import perceive_once, report

        env, g, spec = _setup(scenario, seed, face_object, face_goal, grounder, clipseg_dir, width, height)
        res = perceive_once(env, text, g, spec, _localize_cfg(component, depth, centre))
        out = {"scenario": scenario, "grounder": g.name, "seed": seed, **report(env, text, res, res["cameras"].looks)}
        if as_json:
            typer.echo(dumps(out))
            return
        for r in out["robots"]:
            typer.echo(f"robot {r['robot']} ({r['role']}): found={r['found']} estimate={r['estimate']} "
                       f"truth={r['truth']} ({r['truth_object']}) error={r['error_m']} m")


def _register_render(groups: dict) -> None:
    @groups["root"].command("render")
    def render_cmd(
        scenario: str = typer.Option("one_goal", help="Scenario."),
        out: str = typer.Option("perception.png", help="Output PNG."),
        texts: list[str] = typer.Option(None, "--text", help="Instructions (default: the scenario's object and goal texts)."),
        seed: int = typer.Option(0),
        face_object: bool = typer.Option(False, "--face-object", help="Turn each robot toward the box first."),
        face_goal: bool = typer.Option(False, "--face-goal", help="Turn each robot toward its goal landmark first."),
        grounder: str = typer.Option("builtin", help=GROUNDER_HELP),
        clipseg_dir: str = typer.Option(None),
        width: int = typer.Option(96),
        height: int = typer.Option(56),
    ) -> None:
        """PNG of both robots' camera views with similarity maps and estimates, plus a top-down plot."""
        from colf_mb.perception.camera import OnboardCameras
        from colf_mb.perception.debug import perceive_once, save_figure
        from colf_mb.perception.tasks import get_task

        env, g, spec = _setup(scenario, seed, face_object, face_goal, grounder, clipseg_dir, width, height)
        task = get_task(scenario)
        texts = list(texts) if texts else [task.object_text, task.goal_text]
        cameras = OnboardCameras(env, spec)
        results = [perceive_once(env, t, g, cameras=cameras) for t in texts]
        save_figure(env, texts, results, out, cameras.looks)
        typer.echo(out)


def _register_bench(groups: dict) -> None:
    @groups["bench"].command("perception")
    def bench_perception_cmd(
        num_envs: int = typer.Option(8, help="Parallel environments."),
        steps: int = typer.Option(100, help="Control steps."),
        scenario: str = typer.Option("one_goal"),
        every: int = typer.Option(1, help="Perceive every N control steps."),
        grounder: str = typer.Option("builtin", help=GROUNDER_HELP),
        threads: int = typer.Option(1, help="torch threads."),
        device: str = typer.Option("cpu", help="cpu or cuda:0."),
        camera: str = typer.Option("fast", help=CAMERA_HELP),
        as_json: bool = typer.Option(False, "--json"),
    ) -> None:
        """Env-steps/s of perception-based closed-loop evaluation versus ground truth."""
        import torch

        from colf_mb.perception.benchmarks import perception_throughput
        from colf_mb.perception.camera import camera_spec

        camera_spec(camera)  # a bad name fails before the scene is built
        torch.set_num_threads(threads)
        res = perception_throughput(num_envs, steps, scenario, every, grounder, device=device, camera=camera)
        typer.echo(dumps(res) if as_json else
                   f"perception {res['perception_env_steps_per_s']:.1f} env-steps/s, oracle {res['oracle_env_steps_per_s']:.0f} "
                   f"({num_envs} envs, every {every})")

    @groups["bench"].command("perception-error")
    def bench_error_cmd(
        distance: float = typer.Option(3.0, help="Robot-target range [m]."),
        trials: int = typer.Option(64, help="Environments (two views each)."),
        target: str = typer.Option("object", help="object or goal."),
        scenario: str = typer.Option("one_goal"),
        seed: int = typer.Option(0),
        component: str = typer.Option("all"),
        depth: str = typer.Option("near"),
        centre: str = typer.Option("extent"),
        camera: str = typer.Option("fast", help=CAMERA_HELP),
        device: str = typer.Option("cpu", help="cpu or cuda:0."),
        as_json: bool = typer.Option(False, "--json"),
    ) -> None:
        """Median position error of single-frame estimates at a given range, target in view."""
        import torch

        from colf_mb.perception.benchmarks import range_error
        from colf_mb.perception.camera import camera_spec

        spec = camera_spec(camera)
        torch.set_num_threads(1)
        res = range_error(distance, trials, target, scenario, seed, cfg=_localize_cfg(component, depth, centre), spec=spec, device=device)
        typer.echo(dumps(res) if as_json else
                   f"{scenario} '{res['text']}' at {distance} m: median {res['median_error_m']:.3f} m, "
                   f"p90 {res['p90_error_m']:.3f} m, detected {res['detection_rate']:.0%} of {res['views']} views")
