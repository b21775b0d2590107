"""``colf-mb play``: one episode of a controller or checkpoint as a top-down animation."""

from __future__ import annotations

from typing import Annotated

import typer

from colf_mb.jsonout import dumps


def play_command(
    controller: Annotated[str, typer.Option(help="A registered controller, e.g. lf_mpc or colf (colf-mb eval --list); or give --checkpoint.")] = "",
    checkpoint: Annotated[str, typer.Option(help="Checkpoint file, run folder (latest checkpoint) or shipped policy name.")] = "",
    out: Annotated[str, typer.Option(help="Animation file: .gif (Pillow) or .mp4 (needs ffmpeg); default results/play/<name>_<scenario>_<contact>.gif.")] = "",
    scenario: Annotated[str, typer.Option(help="Evaluation scenario: one_goal, two_goal, side_goal or a real-world counterpart.")] = "one_goal",
    contact: Annotated[str, typer.Option(help="Contact mode: free or attached.")] = "free",
    seed: Annotated[int, typer.Option(help="Seed of the episode's initial state.")] = 0,
    episode_length_s: Annotated[float, typer.Option(help="Episode time-out [s].")] = 20.0,
    every: Annotated[int, typer.Option(help="A frame every N control steps (50 Hz).")] = 2,
    fps: Annotated[int, typer.Option(help="Frames per second of the animation.")] = 25,
    device: Annotated[str, typer.Option(help="Torch/Warp device, e.g. cpu or cuda:0.")] = "cpu",
    perception: Annotated[str, typer.Option(help="oracle (ground-truth box and goal, the default) or a grounder (builtin, clipseg): the robots perceive from their cameras and the animation marks each one's goal estimate.")] = "oracle",
    usd: Annotated[str, typer.Option(help="Also write the episode as a 3-D USD stage (.usd/.usda/.usdc) through Newton's ViewerUSD; needs usd-core (pip install -e \".[usd]\").")] = "",
) -> None:
    """Run one episode and write the top-down view of box, robots and landmarks as an animation; prints the episode's metrics as JSON."""
    from colf_mb.evaluation import check_evaluation_scenario
    from colf_mb.play import play
    from colf_mb.registry import check_agent_choice, make_agent
    from physics.config import CONTACT_MODES, check_choice

    check_agent_choice("play", checkpoint, controller)
    check_evaluation_scenario(scenario)
    check_choice("contact mode", contact, CONTACT_MODES)
    agent = make_agent(checkpoint, controller, device)
    path = out or f"results/play/{getattr(agent, 'name', controller)}_{scenario}_{contact}.gif"
    typer.echo(dumps(play(agent, path, scenario, contact, seed, episode_length_s, device, every, fps, usd or None,
                          perception)))


def register(groups: dict) -> None:
    groups["root"].command("play")(play_command)
