"""The ``comc`` command's Typer applications; command modules register themselves on these."""

from __future__ import annotations

import typer

app = typer.Typer(
    help="comc-sim: Coordinative Merging Control of CAVs at freeway on-ramps, on Eclipse SUMO.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
plot_app = typer.Typer(help="Paper-style figures.", no_args_is_help=True)
network_app = typer.Typer(help="The SUMO corridor network.", no_args_is_help=True)
app.add_typer(plot_app, name="plot")
app.add_typer(network_app, name="network")


def fail(message: str) -> typer.Exit:
    """Print a one-line error to stderr and return the exit (status 2) for the caller to raise."""
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(2)
