"""colf-mb: configuration, scenarios, perception, evaluation, export and the `colf-mb` CLI."""

__version__ = "0.1.0"
