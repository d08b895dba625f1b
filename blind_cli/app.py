"""The Typer application object; command modules under ``blind_cli/commands`` attach to it."""

import typer

app = typer.Typer(
    name="blind",
    help="Plan safe robot motions in a partly sensed workspace by learning from a person's critiques (BLIND).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
