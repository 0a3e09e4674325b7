"""Command-line interface: the typer app (:mod:`.app`) and one module per command.

Importing this package registers every command on :data:`synth.cli.app.app.app`; the command
modules import :mod:`.app` and never this package, so the arrows point one way.
"""
from .app import app, main
from . import export, report, reproduce, sim, sweep, synthesize  # noqa: F401  (register the commands)

__all__ = ["app", "main"]
