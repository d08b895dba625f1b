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
    try:
        code = app(standalone_mode=False)  # click returns typer.Exit's code here instead of exiting
        if isinstance(code, int) and code:
            sys.exit(code)
    except BlindError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print("interrupted; finished work is kept", file=sys.stderr)
        sys.exit(130)
    except SystemExit:
        raise
    except Exception as exc:  # click's usage errors
        import click

        if isinstance(exc, click.exceptions.ClickException):
            exc.show()
            sys.exit(exc.exit_code)
        if isinstance(exc, click.exceptions.Abort):
            print("aborted", file=sys.stderr)
            sys.exit(1)
        raise


if __name__ == "__main__":
    main()
