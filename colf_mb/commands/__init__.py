"""CLI command modules; each defines ``register(groups)`` (see :mod:`colf_mb.cli`)."""
