"""Entry point of the ``blind`` command: thin — parse, call the library, print.

Every :class:`~blind_cli.errors.BlindError` becomes one line on stderr and exit code 2.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys

from blind_cli import commands
from blind_cli.app import app
from blind_cli.errors import BlindError

for _mod in pkgutil.iter_modules(commands.__path__):
    importlib.import_module(f"{commands.__name__}.{_mod.name}")


def main() -> None:
    import matplotlib

    matplotlib.use("Agg")  # the command writes picture files and opens no window; the library leaves the backend alone
    try:
        app()  # standalone: usage errors print themselves and exit 2; typer.Exit codes are kept
    except BlindError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
