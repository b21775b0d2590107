"""Data-parallel training with ``torch.distributed``: one process (rank) per GPU, started by torchrun.

Every rank runs its own ``num_envs`` environments and its own copy of the networks; what keeps the
copies one policy is here:

- parameters and buffers are broadcast from rank 0 once the networks are built (and restored on
  resume), so every rank starts from rank 0's;
- after each minibatch's backward pass the gradients are averaged over the ranks, in one
  all-reduce together with the minibatch's loss statistics: every rank clips the same gradient and
  takes the same Adam step, and the NaN check and the adaptive learning rate read the same numbers
  (the KL of all ranks' minibatches) everywhere;
- the advantage normalisation, the running observation normalisers and the value normaliser use
  the statistics of all ranks' samples (every rank holds the same number of samples: the same
  configuration);
- each rank seeds its environments and sampling with :func:`rank_seed` of the run's seed.

Rank 0 alone writes checkpoints, TensorBoard events, ``scalars.jsonl`` and the console.

:class:`Local` is the one-process case, with the same methods and no communication, so the learner
calls one API either way; :class:`ProcessGroup` is the torchrun case. Tensor collectives run on
the training device (NCCL on CUDA, gloo on the CPU); object collectives (the resumed checkpoint,
the ranks' random states) on the CPU through gloo.
"""

from __future__ import annotations

import os

import numpy as np
import torch

TORCHRUN_VARIABLES = ("RANK", "WORLD_SIZE", "LOCAL_RANK", "MASTER_ADDR", "MASTER_PORT")
"""The environment variables that torchrun sets for each process it starts."""


def rank_seed(seed: int, rank: int) -> int:
    """The seed of rank ``rank`` in a run seeded ``seed``: the run's own on rank 0 (so a one-rank
    run is the plain run), else a number derived from (seed, rank) by numpy's ``SeedSequence``
    (distinct ranks and runs do not share environment or sampling streams)."""
    if rank == 0:
        return seed
    return int(np.random.SeedSequence([seed, rank]).generate_state(1)[0]) % 2**31


def check_launch(environ=os.environ) -> None:
    """Refuse a run without ``--distributed`` that torchrun started several times
    (``WORLD_SIZE`` > 1): its processes would train separate copies into one run folder."""
    world_size = environ.get("WORLD_SIZE", "1")
    if world_size.isdigit() and int(world_size) > 1:
        raise ValueError(f"a run that torchrun starts {world_size} times (WORLD_SIZE={world_size}) must be --distributed, "
                         f"got it off; add --distributed, or run one process without torchrun")


def resolve_device(device: str, local_rank: int, gpus: int) -> str:
    """The device of the rank with local rank ``local_rank`` on a host with ``gpus`` CUDA GPUs:
    ``cpu`` stays ``cpu``; ``cuda`` (or ``cuda:<local rank>``) becomes ``cuda:<local rank>``.
    Any other ``cuda:N`` is a ValueError: each rank takes the GPU of its local rank."""
    if device == "cpu":
        return device
    if device not in ("cuda", f"cuda:{local_rank}"):
        raise ValueError(f"device with --distributed must be cpu or cuda (each rank takes cuda:<LOCAL_RANK>), got "
                         f"{device!r} on local rank {local_rank}; give --device cuda")
    if local_rank >= gpus:
        raise ValueError(f"local rank {local_rank} must have a GPU of its own, got a host with {gpus} CUDA GPU(s); "
                         f"start at most {gpus} processes per host (torchrun --nproc_per_node={max(gpus, 1)})")
    return f"cuda:{local_rank}"


class Local:
    """One process: rank 0 of 1. Every method is the identity or the local statistic."""

    rank, world_size, local_rank = 0, 1, 0

    @property
    def is_main(self) -> bool:
        """Whether this rank writes checkpoints, logs and the console."""
        return self.rank == 0

    def broadcast_module(self, module: torch.nn.Module) -> None:
        """Overwrite ``module``'s parameters and buffers with rank 0's."""

    def broadcast_object(self, obj):
        """Rank 0's ``obj`` (any picklable object) on every rank."""
        return obj

    def gather_object(self, obj) -> list:
        """Every rank's ``obj``, in rank order, on every rank."""
        return [obj]

    def average_gradients(self, parameters, extra: torch.Tensor) -> torch.Tensor:
        """Average the ``.grad`` of ``parameters`` over ranks in place; returns ``extra`` (a float
        tensor of the gradients' dtype and device) averaged in the same all-reduce."""
        return extra

    def mean(self, tensor: torch.Tensor) -> torch.Tensor:
        """Elementwise mean over ranks."""
        return tensor

    def sum(self, tensor: torch.Tensor) -> torch.Tensor:
        """Elementwise sum over ranks."""
        return tensor

    def any(self, flag: bool) -> bool:
        """True on every rank if ``flag`` is true on any rank."""
        return flag

    def moments(self, x: torch.Tensor) -> tuple[float, torch.Tensor, torch.Tensor]:
        """(sample count, mean, biased variance) over the rows of ``x`` [B, D] of all ranks."""
        return float(x.shape[0]), x.mean(0), x.var(0, unbiased=False)

    def mean_std(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(mean, unbiased standard deviation) over the rows of ``x`` [B, D] of all ranks."""
        return x.mean(0), x.std(0)

    def close(self) -> None:
        """End the process group (nothing to end here)."""


class ProcessGroup(Local):
    """This process's rank of a torch.distributed run (see the module docstring)."""

    def __init__(self, rank: int, world_size: int, local_rank: int):
        self.rank, self.world_size, self.local_rank = rank, world_size, local_rank

    @classmethod
    def from_environment(cls, environ=os.environ) -> "ProcessGroup":
        """Join the run that torchrun started (its :data:`TORCHRUN_VARIABLES`), initialising the
        default process group unless the caller did: ``cpu:gloo,cuda:nccl`` where CUDA and NCCL
        are available, else ``gloo``. A missing variable is a ValueError naming it."""
        import torch.distributed as dist

        missing = [name for name in TORCHRUN_VARIABLES if name not in environ]
        if missing:
            raise ValueError(f"--distributed must run under torchrun, which sets {', '.join(TORCHRUN_VARIABLES)}; got no "
                             f"{', '.join(missing)}; launch it as torchrun --nproc_per_node=N -m colf_mb train ... "
                             f"--distributed, or leave --distributed off")
        rank, world_size, local_rank = (int(environ[name]) for name in ("RANK", "WORLD_SIZE", "LOCAL_RANK"))
        if not dist.is_available():
            raise ValueError("--distributed needs a torch built with torch.distributed, got one without it; "
                             "install a torch build with distributed support")
        if not dist.is_initialized():
            cuda = torch.cuda.is_available() and dist.is_nccl_available()
            dist.init_process_group("cpu:gloo,cuda:nccl" if cuda else "gloo", rank=rank, world_size=world_size)
        if (dist.get_rank(), dist.get_world_size()) != (rank, world_size):
            raise ValueError(f"the process group must be rank {rank} of {world_size} as RANK and WORLD_SIZE say, got rank "
                             f"{dist.get_rank()} of {dist.get_world_size()}; initialise it from torchrun's environment")
        return cls(rank, world_size, local_rank)

    def broadcast_module(self, module: torch.nn.Module) -> None:
        import torch.distributed as dist

        for tensor in list(module.parameters()) + list(module.buffers()):
            dist.broadcast(tensor.data, src=0)

    def broadcast_object(self, obj):
        import torch.distributed as dist

        box = [obj if self.rank == 0 else None]
        dist.broadcast_object_list(box, src=0)
        return box[0]

    def gather_object(self, obj) -> list:
        import torch.distributed as dist

        out = [None] * self.world_size
        dist.all_gather_object(out, obj)
        return out

    def average_gradients(self, parameters, extra: torch.Tensor) -> torch.Tensor:
        import torch.distributed as dist

        params = list(parameters)
        grads = [p.grad if p.grad is not None else torch.zeros_like(p) for p in params]
        flat = torch.cat([g.reshape(-1) for g in grads] + [extra.reshape(-1)])
        dist.all_reduce(flat)
        flat /= self.world_size
        offset = 0
        for param, grad in zip(params, grads):
            param.grad = flat[offset:offset + grad.numel()].view_as(grad)
            offset += grad.numel()
        return flat[offset:].view_as(extra)

    def sum(self, tensor: torch.Tensor) -> torch.Tensor:
        import torch.distributed as dist

        tensor = tensor.clone()
        dist.all_reduce(tensor)
        return tensor

    def mean(self, tensor: torch.Tensor) -> torch.Tensor:
        return self.sum(tensor) / self.world_size

    def any(self, flag: bool) -> bool:
        return bool(self.sum(torch.tensor([float(flag)])) > 0)

    def moments(self, x: torch.Tensor) -> tuple[float, torch.Tensor, torch.Tensor]:
        # Two passes (the mean, then the squared deviations from it) rather than sum and sum of
        # squares: no cancellation where the mean is large against the spread.
        count = float(x.shape[0] * self.world_size)
        mean = self.sum(x.sum(0)) / count
        return count, mean, self.sum((x - mean).square().sum(0)) / count

    def mean_std(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        count, mean, var = self.moments(x)
        return mean, (var * (count / (count - 1.0))).sqrt()

    def close(self) -> None:
        import torch.distributed as dist

        if dist.is_initialized():
            dist.destroy_process_group()
