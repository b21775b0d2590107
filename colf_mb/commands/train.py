"""``colf-mb train``, ``colf-mb eval`` and ``colf-mb export policy``.

``train``'s options are generated from :class:`rl.config.TrainConfig` and the
:class:`physics.config.EnvConfig` it holds (:func:`rl.config.option_fields`): one option per field,
its help text the field's docstring, so the dataclasses stay the single source of hyperparameters.
Heavy imports (torch, physics) happen inside the commands.
"""

from __future__ import annotations

import inspect
import warnings
from typing import Annotated

import typer

from colf_mb.cli_errors import parse_int_list
from colf_mb.jsonout import dumps

# CLI type of each TrainConfig annotation (the dataclass uses postponed annotations: strings).
_CLI_TYPES = {"str": str, "int": int, "float": float, "bool": bool, "tuple[int, ...]": str}
# Options a resumed run may change; everything else is the saved run's configuration.
_RESUME_OVERRIDES = {"total_steps", "device", "progress", "torch_threads", "resume", "distributed"}


def _option_name(field_name: str) -> str:
    return "--" + field_name.replace("_", "-")


def _parse_widths(text: str) -> tuple[int, ...]:
    try:
        widths = tuple(int(part) for part in text.split(",") if part.strip())
    except ValueError:
        raise typer.BadParameter(f"hidden widths must be comma-separated integers, got {text!r}") from None
    return widths


def _config_from_options(options: dict):
    from rl.config import TrainConfig

    values = dict(options)
    values["hidden_dims"] = _parse_widths(values["hidden_dims"])
    try:
        cfg = TrainConfig.from_flat(**values)
        cfg.validate()
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    return cfg


def _explicit_options(ctx: typer.Context, names) -> list[str]:
    # Compare by name: recent typer vendors click, so its ParameterSource is not click's.
    return [n for n in names if getattr(ctx.get_parameter_source(n), "name", None) == "COMMANDLINE"]


def train(ctx: typer.Context, **options) -> None:
    """Train a MAPPO/CoLF policy pair on the transport environment (every option: a TrainConfig field).

    Data-parallel over several GPUs or hosts: torchrun --nproc_per_node=N -m colf_mb train ... --distributed."""
    from rl.checkpoint import CheckpointFallbackWarning
    from rl.runner import Runner

    if options["resume"]:
        if options["overwrite"]:
            raise typer.BadParameter("--overwrite must be off with --resume, got both; --resume continues the run, "
                                     "--overwrite starts a fresh one over it: give one of them")
        changed = [n for n in _explicit_options(ctx, options) if n not in _RESUME_OVERRIDES]
        if changed:
            raise typer.BadParameter(
                f"--resume keeps the run's saved configuration; cannot change {', '.join(map(_option_name, changed))} "
                f"(allowed: {', '.join(map(_option_name, sorted(_RESUME_OVERRIDES - {'resume'})))})")
        given = set(_explicit_options(ctx, options))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", CheckpointFallbackWarning)
            runner = Runner.resume(options["resume"],
                                   total_steps=options["total_steps"] if "total_steps" in given else None,
                                   device=options["device"] if "device" in given else None,
                                   progress=options["progress"] if "progress" in given else None,
                                   distributed=options["distributed"])
        for warning in caught:  # announced fallbacks to an earlier checkpoint: one line each
            typer.echo(f"warning: {warning.message}", err=True)
    else:
        runner = Runner(_config_from_options(options))
    main = runner.group.is_main  # with --distributed, rank 0 alone prints
    try:
        if main:
            typer.echo(f"run folder: {runner.run_dir}  (iteration {runner.iteration}, {runner.env_steps} env-steps so far"
                       + (f", {runner.group.world_size} ranks" if runner.group.world_size > 1 else "")
                       + f"; PPO update in {runner.algorithm.update_precision})")
        logged = runner.learn()
    finally:
        runner.group.close()
    if main:
        typer.echo(dumps({"final_checkpoint": str(runner.run_dir / "checkpoints" / "final.pt"),
                          "env_steps": runner.env_steps, "iteration": runner.iteration,
                          "world_size": runner.group.world_size, "update_precision": runner.algorithm.update_precision,
                          "steps_per_s": logged.get("perf/steps_per_s"),
                          "r_obj_per_step": logged.get("step/r_obj")}))


def option_parameters(fields) -> list[inspect.Parameter]:
    """One keyword-only typer option per (owner dataclass, field) in ``fields``: ``--field-name``
    (``--x/--no-x`` for booleans), the default the field's, the help its docstring
    (:func:`rl.config.field_docs`). Also builds ``colf-mb train-locomotion``'s options."""
    from rl.config import field_docs

    params = []
    for owner, field in fields:
        cli_type = _CLI_TYPES[field.type]
        default = field.default
        help_text = field_docs(owner).get(field.name, "")
        if field.type == "tuple[int, ...]":
            default = ",".join(str(w) for w in default)
            help_text += " Comma-separated."
        # Escape "[": typer renders help with rich markup, which would swallow units like "[kg]".
        names = _option_name(field.name)
        if cli_type is bool:
            names += "/--no-" + names[2:]
        option = typer.Option(names, help=help_text.replace("[", "\\["))
        params.append(inspect.Parameter(field.name, inspect.Parameter.KEYWORD_ONLY, default=default,
                                        annotation=Annotated[cli_type, option]))
    return params


def _train_signature() -> inspect.Signature:
    from rl.config import option_fields

    ctx = inspect.Parameter("ctx", inspect.Parameter.POSITIONAL_OR_KEYWORD, annotation=typer.Context)
    return inspect.Signature([ctx, *option_parameters(option_fields())])


train.__signature__ = _train_signature()


def evaluate_command(
    checkpoint: Annotated[str, typer.Option(help="Checkpoint file, run folder (latest checkpoint) or shipped policy name; or give --controller.")] = "",
    controller: Annotated[str, typer.Option(help="A registered controller (model-based or shipped policy), e.g. lf_mpc, linear_mpc, colf; colf-mb eval --list shows them.")] = "",
    list_controllers: Annotated[bool, typer.Option("--list", help="List the registered controllers, one line each, and exit.")] = False,
    scenario: Annotated[str, typer.Option(help="Evaluation scenario: one_goal or two_goal (also side_goal and the real-world counterparts of colf_mb.scenarios; not the training distribution train).")] = "one_goal",
    trials: Annotated[int, typer.Option(help="Episodes, run as that many parallel environments.")] = 100,
    contact: Annotated[str, typer.Option(help="Contact mode: free or attached.")] = "free",
    robot: Annotated[str, typer.Option(help="Robot model: base (one rigid body under a force law) or legged (Go1-class quadrupeds on Newton's SolverMuJoCo); "
                                       "controllers and policies made on base run unchanged on legged.")] = "base",
    locomotion: Annotated[str, typer.Option(help="With --robot legged: trot (the model-based trot), learned (the shipped learned policy) or the path of a learned locomotion policy's policy.npz (colf-mb train-locomotion).")] = "trot",
    command_shaping: Annotated[str, typer.Option(help="With --robot base: none, or trot (the base robots' commands pass the legged trot's envelope, filter and rate bounds first; EnvConfig.command_shaping).")] = "none",
    base_load_compensation: Annotated[bool, typer.Option(help="With --robot base: the drive keeps the commanded speed under a push (the default) or, with --no-base-load-compensation, a push slows the robot (EnvConfig.base_load_compensation).")] = True,
    seed: Annotated[int, typer.Option(help="Seed of the initial states.")] = 0,
    device: Annotated[str, typer.Option(help="Torch/Warp device, e.g. cpu or cuda:0.")] = "cpu",
    perception: Annotated[str, typer.Option(help="oracle (ground-truth positions), builtin or clipseg (onboard cameras and that grounder).")] = "oracle",
    perception_every: Annotated[int, typer.Option(help="With perception: perceive every N control steps.")] = 1,
    camera: Annotated[str, typer.Option(help="With perception: fast (96 x 56 px) or paper (1280 x 720 px, resized to 224 x 224 before grounding).")] = "fast",
    leader_perception: Annotated[str, typer.Option(help="With perception: perceive (the leader grounds the texts like the follower) or oracle (the leader gets the true object and goal; the paper's assumption).")] = "perceive",
    goal_keep_ratio: Annotated[float, typer.Option(help="With perception: a goal detection replaces a robot's estimate only if its mask has at least this fraction of the largest goal mask the robot has seen (the landmark stands still; a view half hidden by the box falls short); 0: every detection (the paper's rule).")] = 0.0,
    localize_component: Annotated[str, typer.Option(help="With perception: all (the centroid of every pixel above the threshold, the paper's rule) or largest (of the mask's largest 8-connected component: one of two identical landmarks, not the point between them); LocalizeConfig.component.")] = "all",
    object_touch: Annotated[bool, typer.Option(help="With perception: while a robot touches the box, its box estimate is put at the contact distance on its bearing (at contact the camera no longer sees the box's near face; PerceptionConfig.object_touch). Default: the camera alone (the paper's rule).")] = False,
    episode_length_s: Annotated[float, typer.Option(help="Episode time-out [s] (the paper's protocol, and the default: 20 s).")] = 20.0,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Evaluate a checkpoint's deterministic (mean) actions or a registered controller, with ground-truth or perceived object and goal positions."""
    from colf_mb.evaluation import check_evaluation_scenario, evaluate
    from colf_mb.perception.pipeline import PERCEPTION_MODES
    from colf_mb.registry import CONTROLLERS, DESCRIPTIONS, check_agent_choice, make_agent
    from physics.config import CONTACT_MODES, check_choice, check_number

    if list_controllers:
        width = max(map(len, CONTROLLERS))
        for name in CONTROLLERS:
            typer.echo(f"{name:<{width}}  {DESCRIPTIONS.get(name, '')}")
        return
    check_agent_choice("eval", checkpoint, controller)
    # before loading anything: what evaluate() would refuse later
    check_evaluation_scenario(scenario)
    check_number("--trials", trials, 1, integer=True)
    check_choice("contact mode", contact, CONTACT_MODES)
    from physics.robots import ROBOT_MODELS

    check_choice("robot model", robot, tuple(ROBOT_MODELS))
    if locomotion != "trot":
        if robot != "legged":
            raise ValueError(f"--locomotion {locomotion!r} needs --robot legged (robot {robot!r} has no legs); leave it at trot")
        from physics.locomotion_policy import locomotion_policy_path

        if not locomotion_policy_path(locomotion).is_file():
            raise ValueError(f"--locomotion: no policy file {locomotion!r}; give the policy.npz of a colf-mb train-locomotion run, learned or trot")
    from physics.robots import COMMAND_SHAPINGS

    check_choice("command shaping", command_shaping, COMMAND_SHAPINGS)
    if command_shaping != "none" and robot != "base":
        raise ValueError(f"--command-shaping {command_shaping!r} gives --robot base the legged trot's command response; "
                         f"--robot {robot} has the trot itself (leave it at none)")
    if not base_load_compensation and robot != "base":
        raise ValueError(f"--no-base-load-compensation sets the drive of --robot base; --robot {robot} walks on its own legs")
    check_choice("perception", perception, PERCEPTION_MODES)
    check_number("--perception-every", perception_every, 1, integer=True)
    from colf_mb.perception.camera import CAMERAS
    from colf_mb.perception.pipeline import LEADER_MODES

    check_choice("camera", camera, tuple(CAMERAS))
    check_choice("leader perception", leader_perception, LEADER_MODES)
    from colf_mb.perception.localize import COMPONENTS, LocalizeConfig

    check_choice("localize component", localize_component, COMPONENTS)
    if perception == "oracle" and (camera != "fast" or leader_perception != "perceive" or goal_keep_ratio != 0.0 or localize_component != "all"
                                   or object_touch):
        raise ValueError("--camera, --leader-perception, --goal-keep-ratio, --localize-component and --object-touch apply with --perception "
                         "builtin or clipseg, not with oracle (ground truth)")
    check_number("--goal-keep-ratio", goal_keep_ratio, 0.0, 1.0)
    agent = make_agent(checkpoint, controller, device)
    if perception != "oracle":
        from colf_mb.perception.pipeline import PerceptionConfig

        perception = PerceptionConfig(grounder=perception, every=perception_every, camera=camera, leader=leader_perception,
                                      goal_keep_ratio=goal_keep_ratio, localize=LocalizeConfig(component=localize_component),
                                      object_touch=object_touch)
    result = evaluate(agent, scenario, trials, contact=contact, seed=seed, device=device, perception=perception,
                      episode_length_s=episode_length_s, robot=robot, locomotion=locomotion, command_shaping=command_shaping,
                      base_load_compensation=base_load_compensation)
    if locomotion != "trot":
        result["locomotion"] = locomotion
    if command_shaping != "none":
        result["command_shaping"] = command_shaping
    if not base_load_compensation:
        result["base_load_compensation"] = False
    if checkpoint:
        result = {"checkpoint": agent.checkpoint_path, "method": agent.name, **result}
    if as_json:
        typer.echo(dumps(result))
    else:
        typer.echo(" ".join(f"{k}={v}" for k, v in result.items()))


def export_policy_command(
    checkpoint: Annotated[str, typer.Option(help="Checkpoint file, run folder or shipped policy name.")],
    out: Annotated[str, typer.Option(help="Output folder for leader/follower .pt (TorchScript), .onnx and export.json.")],
    onnx: Annotated[str, typer.Option(help="ONNX export: auto (if the onnx package is installed), on or off.")] = "auto",
) -> None:
    """Export each actor (observation -> clipped mean command) for deployment."""
    from rl.export import export_policy

    choices = {"auto": None, "on": True, "off": False}
    if onnx not in choices:
        raise typer.BadParameter(f"unknown --onnx {onnx!r}; valid choices: {', '.join(choices)}")
    typer.echo(dumps(export_policy(checkpoint, out, onnx=choices[onnx]), indent=2))


def bench_train(
    method: Annotated[str, typer.Option(help="Learning method (see colf-mb train --help).")] = "colf",
    num_envs: Annotated[str, typer.Option(help="Parallel environments; a comma-separated list sweeps sizes.")] = "256",
    iterations: Annotated[int, typer.Option(help="Timed iterations (after one warm-up iteration).")] = 10,
    device: Annotated[str, typer.Option(help="Torch/Warp device, e.g. cpu or cuda:0.")] = "cpu",
    torch_threads: Annotated[int, typer.Option(help="torch.set_num_threads; 0 leaves torch's default.")] = 0,
    num_learning_epochs: Annotated[int, typer.Option(help="PPO epochs per iteration.")] = 5,
    num_mini_batches: Annotated[int, typer.Option(help="Minibatches per epoch.")] = 4,
    update_precision: Annotated[str, typer.Option(help="PPO update's network passes: auto (bfloat16 only where the device has bfloat16 matrix units), float32 or bfloat16 (see colf-mb train --help).")] = "auto",
    plot: Annotated[str, typer.Option(help="Write a PNG of env-steps/s against the number of environments here.")] = "",
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object (a list when sweeping).")] = False,
) -> None:
    """Training throughput: env-steps/s of whole iterations (rollout collection plus PPO update)."""
    sizes = parse_int_list("--num-envs", num_envs)
    from rl.bench import bench_training

    results = [bench_training(method, n, iterations, device, torch_threads, num_learning_epochs, num_mini_batches, update_precision)
               for n in sizes]
    if plot:
        from colf_mb.plots import save_scaling_plot

        save_scaling_plot(results, plot)
    if as_json:
        typer.echo(dumps(results[0] if len(results) == 1 else results))
    else:
        for r in results:
            typer.echo(" ".join(f"{k}={v}" for k, v in r.items()))


def register(groups: dict) -> None:
    root, export = groups["root"], groups["export"]
    groups["bench"].command("train")(bench_train)
    root.command("train", context_settings={"show_default": True})(train)
    root.command("eval")(evaluate_command)
    export.command("policy")(export_policy_command)
