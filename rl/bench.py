"""Training throughput: the figure behind ``colf-mb bench train`` and the ``scaling`` study."""

from __future__ import annotations


def bench_training(method: str = "colf", num_envs: int = 256, iterations: int = 10, device: str = "cpu", torch_threads: int = 0,
                   num_learning_epochs: int = 5, num_mini_batches: int = 4, update_precision: str = "auto") -> dict:
    """env-steps/s of whole training iterations (rollout collection plus PPO update), timed over
    ``iterations`` after one warm-up iteration, with the run's settings beside the figure."""
    import tempfile
    import time
    from datetime import datetime, timezone

    from physics.bench import device_name
    from physics.config import EnvConfig
    from rl.config import TrainConfig
    from rl.runner import Runner

    with tempfile.TemporaryDirectory() as out:
        cfg = TrainConfig(method=method, env=EnvConfig(num_envs=num_envs), device=device, torch_threads=torch_threads,
                          num_learning_epochs=num_learning_epochs, num_mini_batches=num_mini_batches,
                          update_precision=update_precision, out=out, run_name="bench", progress=False, save_interval=10**9, log_interval=10**9)
        cfg.total_steps = num_envs * cfg.num_steps_per_env  # one warm-up iteration
        runner = Runner(cfg)
        runner.learn()
        cfg.total_steps = (1 + iterations) * runner.steps_per_iteration
        start = time.perf_counter()
        runner.learn()
        wall = time.perf_counter() - start
    return {"env_steps_per_s": iterations * runner.steps_per_iteration / wall, "num_envs": num_envs,
            "device": device, "device_name": device_name(device), "mode": f"training {method}", "method": method,
            "iterations": iterations, "wall_s": wall, "num_steps_per_env": cfg.num_steps_per_env,
            "num_learning_epochs": num_learning_epochs, "num_mini_batches": num_mini_batches, "torch_threads": torch_threads,
            "update_precision": runner.algorithm.update_precision, "update_precision_requested": update_precision,
            "date": datetime.now(timezone.utc).strftime("%Y-%m-%d")}
