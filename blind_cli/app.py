"""The Typer application object; command modules under ``blind_cli/commands`` attach to it."""

import typer

app = typer.Typer(
    name="blind",
    no_args_is_help=True,
    add_completion=True,  # --install-completion / --show-completion for bash, zsh, fish, PowerShell
    pretty_exceptions_enable=False,
)


def version() -> str:
    """The installed distribution's version (the package's own when run from a source tree)."""
    from importlib.metadata import PackageNotFoundError, version as installed

    try:
        return installed("blind")
    except PackageNotFoundError:
        from blind_cli import __version__

        return __version__


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"blind {version()}")
        raise typer.Exit()


@app.callback()
def _main(
    show_version: bool = typer.Option(
        False, "--version", callback=_print_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """Plan safe robot motions in a partly sensed workspace by learning from a person's critiques (BLIND).

    BLIND_CACHE: where task-model roadmaps are cached (default ~/.cache/blind).
    BLIND_MEMORY_LIMIT: memory a process may plan to use (default 4G).
    """
