"""Learning: MAPPO and CoLF trainers on :class:`physics.TransportEnv`.

Modules: config (hyperparameters), methods (the five methods), networks, storage (rollout + GAE),
algorithm (PPO update), runner (rollouts, logs, checkpoints), policy (checkpoint as a Controller),
export (TorchScript/ONNX).
"""
