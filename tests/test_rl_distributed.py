"""Data-parallel training (rl/distributed.py) on the CPU with gloo: two ranks of 64 environments
take the same first update as one rank of 128 on the same rollout, a two-rank run resumes from its
checkpoint, ``colf-mb train --distributed`` runs under torchrun, and bad launches are refused.

The ranks are spawned processes (torch.multiprocessing, ``spawn``); each joins the run through the
variables torchrun would set. One spawn trains and compares, a second one (fresh processes) resumes.
"""

import json
import os
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import torch.multiprocessing as mp
from rl_fakes import PointTransportEnv

from rl import checkpoint as ckpt
from rl.config import TrainConfig
from rl.distributed import Local, ProcessGroup, check_launch, rank_seed, resolve_device
from rl.runner import Runner

RANKS, ENVS, STEPS = 2, 64, 4
ROLLOUT_FIELDS = ("actions", "log_probs", "values", "values_normalized", "advantages", "returns", "rewards", "dones",
                  "bootstrap_values")


def _cfg(out, num_envs, **kw):
    # one minibatch per epoch: the union of the ranks' minibatches is the one-rank minibatch. float32: the test
    # compares the all-reduce with one rank's update; update_precision auto is bfloat16 on CPUs with bfloat16
    # matrix units (AMX, AVX-512-BF16), whose matmuls round a half-batch and the whole batch differently
    # (1.2e-3 apart on an AMD EPYC with AVX-512-BF16, 2026-12-24)
    base = dict(method="colf", num_envs=num_envs, num_steps_per_env=STEPS, num_mini_batches=1, num_learning_epochs=4,
                total_steps=num_envs * STEPS, out=str(out), run_name="run", progress=False, hidden_dims=(32, 32),
                seed=3, torch_threads=1, update_precision="float32")
    base.update(kw)
    return TrainConfig.from_flat(**base)


def _fill(runner: Runner, rollout: dict, envs: slice) -> None:
    """Put environments ``envs`` of a stored rollout into the runner's storage."""
    storage = runner.storage
    for role, tensor in rollout["obs"].items():
        storage.obs[role] = tensor[:, envs].clone()
    for name in ROLLOUT_FIELDS:
        setattr(storage, name, rollout[name][:, envs].clone())


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _join(rank: int, port: int) -> None:
    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port), RANK=str(rank), WORLD_SIZE=str(RANKS),
                      LOCAL_RANK=str(rank))
    torch.set_num_threads(1)


def _train_worker(rank: int, port: int, folder: str) -> None:
    """Spawn 1: the first update on a given rollout, then a 2-iteration run that checkpoints."""
    _join(rank, port)
    folder = Path(folder)
    # the first update on this rank's half of the one-rank rollout
    runner = Runner(_cfg(folder / "update", ENVS, distributed=True), env=PointTransportEnv(ENVS))
    group = runner.group
    before = {k: v.clone() for k, v in runner.model.state_dict().items()}
    _fill(runner, torch.load(folder / "rollout.pt"), slice(rank * ENVS, (rank + 1) * ENVS))
    losses = runner.update()
    torch.save({"model": runner.model.state_dict(), "before": before, "losses": losses,
                "learning_rate": runner.algorithm.learning_rate}, folder / f"update_rank{rank}.pt")
    # a run of 2 iterations of 2 ranks x 8 environments, checkpointing each iteration
    cfg = _cfg(folder, 8, distributed=True, total_steps=2 * RANKS * 8 * STEPS, save_interval=1, num_mini_batches=2,
               num_learning_epochs=2)
    Runner(cfg, env=PointTransportEnv(8, seed=rank_seed(3, rank)), group=group).learn()
    group.close()


def _resume_worker(rank: int, port: int, folder: str) -> None:
    """Spawn 2 (fresh processes): resume the run for one more iteration."""
    _join(rank, port)
    folder = Path(folder)
    runner = Runner.resume(folder / "run", total_steps=3 * RANKS * 8 * STEPS, distributed=True,
                           env=PointTransportEnv(8, seed=rank_seed(3, rank) + 1))
    resumed = {"model": {k: v.clone() for k, v in runner.model.state_dict().items()},
               "generator": runner.generator.get_state(), "iteration": runner.iteration, "env_steps": runner.env_steps}
    runner.learn()
    resumed["final_model"] = runner.model.state_dict()
    torch.save(resumed, folder / f"resumed_rank{rank}.pt")
    runner.group.close()


def _spawn(worker, folder: Path) -> None:
    mp.start_processes(worker, args=(_free_port(), str(folder)), nprocs=RANKS, start_method="spawn")


@pytest.fixture(scope="module")
def two_ranks(tmp_path_factory):
    """The one-rank reference update and the files the two-rank spawns wrote."""
    folder = tmp_path_factory.mktemp("distributed")
    single = Runner(_cfg(folder / "single", RANKS * ENVS), env=PointTransportEnv(RANKS * ENVS, seed=5))
    single.collect(single.env.reset())
    storage = single.storage
    rollout = {"obs": storage.obs, **{name: getattr(storage, name) for name in ROLLOUT_FIELDS}}
    torch.save(rollout, folder / "rollout.pt")
    initial = {k: v.clone() for k, v in single.model.state_dict().items()}
    single_losses = single.update()
    # one rank alone on half the data: what the test must be able to tell apart
    half = Runner(_cfg(folder / "half", ENVS), env=PointTransportEnv(ENVS))
    _fill(half, torch.load(folder / "rollout.pt"), slice(0, ENVS))
    half.update()
    _spawn(_train_worker, folder)
    checkpoint = ckpt.load(folder / "run")
    _spawn(_resume_worker, folder)
    return {"folder": folder, "single": single, "single_losses": single_losses, "initial": initial, "half": half,
            "checkpoint": checkpoint,
            "ranks": [torch.load(folder / f"update_rank{r}.pt", weights_only=False) for r in range(RANKS)],
            "resumed": [torch.load(folder / f"resumed_rank{r}.pt", weights_only=False) for r in range(RANKS)]}


def _max_difference(a: dict, b: dict) -> float:
    assert a.keys() == b.keys()
    return max(float((a[k].float() - b[k].float()).abs().max()) for k in a)


def test_two_ranks_of_64_take_the_first_update_of_one_rank_of_128(two_ranks):
    single, ranks = two_ranks["single"].model.state_dict(), two_ranks["ranks"]
    # rank 1 built other initial weights (its own seed); the broadcast gave it rank 0's
    assert _max_difference(ranks[1]["before"], two_ranks["initial"]) == 0.0
    for rank in ranks:  # parameters and every normaliser's statistics
        assert _max_difference(rank["model"], single) < 1e-5
        assert rank["learning_rate"] == pytest.approx(two_ranks["single"].algorithm.learning_rate)
        for name in ("approx_kl_leader", "value", "cross_entropy", "grad_norm_critic"):
            assert rank["losses"][name] == pytest.approx(two_ranks["single_losses"][name], rel=1e-4, abs=1e-7)
    assert _max_difference(ranks[0]["model"], ranks[1]["model"]) == 0.0
    # the update moved the weights, and half the data alone gives other weights: the test can tell
    params = {name for name, _ in two_ranks["single"].model.named_parameters()}
    only = lambda state: {k: v for k, v in state.items() if k in params}
    assert _max_difference(only(single), only(two_ranks["initial"])) > 1e-3
    assert _max_difference(only(two_ranks["half"].model.state_dict()), only(single)) > 1e-3


def test_two_rank_run_checkpoints_world_size_and_total_env_steps(two_ranks):
    saved = two_ranks["checkpoint"]
    assert saved["path"].endswith("model_000002.pt")
    assert (saved["world_size"], saved["iteration"], saved["env_steps"]) == (2, 2, 2 * RANKS * 8 * STEPS)
    assert saved["config"]["distributed"] is True
    states = [r["generator"] for r in saved["rank_rng"]]
    assert len(states) == RANKS and not torch.equal(states[0], states[1])  # one seed per rank
    run_dir = two_ranks["folder"] / "run"
    lines = [json.loads(line) for line in (run_dir / "scalars.jsonl").read_text().splitlines()]
    assert [line["env_steps"] for line in lines] == [RANKS * 8 * STEPS * k for k in (1, 2, 3)]  # rank 0 alone logs


def test_two_rank_run_resumes_from_its_checkpoint(two_ranks):
    saved, resumed = two_ranks["checkpoint"], two_ranks["resumed"]
    for rank, state in enumerate(resumed):
        assert (state["iteration"], state["env_steps"]) == (2, 2 * RANKS * 8 * STEPS)
        assert _max_difference(state["model"], saved["model"]) == 0.0
        assert torch.equal(state["generator"], saved["rank_rng"][rank]["generator"])
    assert _max_difference(resumed[0]["final_model"], resumed[1]["final_model"]) == 0.0
    final = ckpt.load(two_ranks["folder"] / "run" / "checkpoints" / "final.pt")
    assert (final["world_size"], final["iteration"], final["env_steps"]) == (2, 3, 3 * RANKS * 8 * STEPS)
    assert {float(s["step"]) for s in final["optimizer"]["state"].values()} == {3.0 * 2 * 2}  # iterations x epochs x minibatches
    assert _max_difference(final["model"], resumed[0]["final_model"]) == 0.0


def test_a_two_rank_checkpoint_resumes_only_on_two_ranks(two_ranks, tmp_path):
    shutil.copytree(two_ranks["folder"] / "run", tmp_path / "run")
    with pytest.raises(ValueError, match=r"world size the checkpoint was trained on \(2 rank\(s\)\), got 1; resume it with --distributed"):
        Runner.resume(tmp_path / "run", env=PointTransportEnv(8))


def test_bad_launches_are_refused_in_one_line():
    with pytest.raises(ValueError, match="must run under torchrun, which sets RANK.*got no RANK, WORLD_SIZE"):
        ProcessGroup.from_environment({})
    with pytest.raises(ValueError, match="torchrun starts 2 times .* must be --distributed"):
        check_launch({"WORLD_SIZE": "2"})
    check_launch({"WORLD_SIZE": "1"})
    with pytest.raises(ValueError, match="must be cpu or cuda .* got 'cuda:1' on local rank 0; give --device cuda"):
        resolve_device("cuda:1", 0, 4)
    with pytest.raises(ValueError, match="local rank 2 must have a GPU of its own, got a host with 2 CUDA GPU.*--nproc_per_node=2"):
        resolve_device("cuda", 2, 2)
    assert [resolve_device(d, 1, 2) for d in ("cpu", "cuda", "cuda:1")] == ["cpu", "cuda:1", "cuda:1"]
    with pytest.raises(ValueError, match="must run under torchrun"):
        Runner(TrainConfig.from_flat(num_envs=8, distributed=True, progress=False), env=PointTransportEnv(8))


def test_one_seed_per_rank_and_rank_0_keeps_the_run_seed():
    seeds = [rank_seed(s, r) for s in range(3) for r in range(8)]
    assert len(set(seeds)) == len(seeds) and [rank_seed(s, 0) for s in range(3)] == [0, 1, 2]
    assert rank_seed(1, 3) == rank_seed(1, 3) and all(0 <= s < 2**31 for s in seeds)
    assert Local().world_size == 1 and Local().is_main


def test_train_distributed_under_torchrun_on_the_real_environment(tmp_path):
    # python -m torch.distributed.run is the torchrun console script's module
    command = [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node=2", "--master_port", str(_free_port()), "-m", "colf_mb", "train",
               "--distributed", "--num-envs", "8", "--num-steps-per-env", "8", "--num-mini-batches", "2",
               "--total-steps", "256", "--hidden-dims", "32,32", "--torch-threads", "1", "--no-progress",
               "--out", str(tmp_path), "--run-name", "torchrun"]
    result = subprocess.run(command, capture_output=True, text=True, timeout=600,
                            env={**os.environ, "OMP_NUM_THREADS": "1"}, cwd=Path(__file__).resolve().parent.parent)
    assert result.returncode == 0, result.stderr[-3000:]
    lines = result.stdout.splitlines()
    assert sum(line.startswith("run folder:") for line in lines) == 1  # rank 0 alone prints
    summary = json.loads(next(line for line in lines if line.startswith("{")))
    assert (summary["world_size"], summary["env_steps"], summary["iteration"]) == (2, 256, 2)
    final = ckpt.load(tmp_path / "torchrun" / "checkpoints" / "final.pt")
    assert (final["world_size"], final["env_steps"]) == (2, 256) and final["config"]["device"] == "cpu"
    assert len((tmp_path / "torchrun" / "scalars.jsonl").read_text().splitlines()) == 2
    assert len(list((tmp_path / "torchrun").glob("events.out.tfevents.*"))) == 1
