"""Model-based control under the rigid-contact assumption (CasADi NMPC, OSQP linear MPC,
force-feedback follower; Pinocchio for the composite's parameters).

Modules: :mod:`~controllers.model` (composite model), :mod:`~controllers.nmpc` (NMPC
transcription and solvers), :mod:`~controllers.lf_mpc`, :mod:`~controllers.centralised_mpc`,
:mod:`~controllers.linear_mpc`, :mod:`~controllers.follower` (+ :mod:`~controllers.follower_law`),
:mod:`~controllers.ff_leader_follower` (P-law leader), :mod:`~controllers.approach` (approach phase and
hand-over), :mod:`~controllers.export`, :mod:`~controllers.bench`. See controllers/README.md.
"""

REGISTERED = {
    "lf_mpc": ("controllers.lf_mpc", "LfMPC", "leader NMPC (CasADi) + force-feedback follower, rigid-contact model"),
    "centralised_mpc": ("controllers.centralised_mpc", "CentralisedMPC", "one NMPC (CasADi) for both robots, rigid-contact model"),
    "linear_mpc": ("controllers.linear_mpc", "LinearMPC", "the NMPC's problem linearised about the current state, OSQP"),
    "ff_leader_follower": ("controllers.ff_leader_follower", "ForceFeedbackLeaderFollower", "P-law leader + force-feedback follower (no optimisation)"),
}
"""Registry names (colf_mb.registry) of the model-based controllers: module, class, one-line description."""


def register_model_based_controllers() -> list[str]:
    """Add the model-based controllers to :mod:`colf_mb.registry` (default parameters; CPU-side
    solvers, so the device argument only matters for the environment). Returns the names."""
    import importlib

    from physics.controller import register_controller

    for name, (module, cls, description) in REGISTERED.items():
        def factory(device, module=module, cls=cls):
            return getattr(importlib.import_module(module), cls)()

        register_controller(name, factory, description)
    return list(REGISTERED)
