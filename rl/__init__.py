"""Learning: MAPPO and CoLF trainers on :class:`physics.TransportEnv`.

Modules: ``config`` (hyperparameters, one dataclass), ``methods`` (mappo, mappo_aac, colf,
colf_no_aac, colf_no_ce as configuration), ``networks`` (per-robot Gaussian actors, centralised
critic, normalisers), ``storage`` (rollout buffer, GAE), ``algorithm`` (PPO update with the CoLF
cross-entropy loss), ``runner`` (rollouts, TensorBoard, checkpoints, resume), ``distributed``
(data-parallel ranks under torchrun), ``checks`` (NaN stops), ``checkpoint``, ``policy`` (a
checkpoint as a Controller), ``export`` (TorchScript/ONNX).

Command line::

    colf-mb train --method colf --num-envs 1024 --seed 0 --device cuda:0 --total-steps 200000000 --out runs
    colf-mb train --resume runs/colf_seed0_<time> --total-steps 400000000
    torchrun --standalone --nproc_per_node=4 -m colf_mb train --distributed --device cuda --num-envs 16384 --out runs
    colf-mb eval --checkpoint runs/colf_seed0_<time> --scenario one_goal --trials 100 --json
    colf-mb export policy --checkpoint runs/colf_seed0_<time> --out exported/colf
    colf-mb bench train --num-envs 256 --torch-threads 1 --json
"""
