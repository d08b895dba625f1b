"""Entry point of the ``blind`` command: thin — parse, call the library, print.

Every :class:`~blind_cli.errors.BlindError` and every usage error (an unknown option, a value out
of its range) becomes one line on stderr and exit code 2. Ctrl-C and SIGTERM both unwind the
command the same way (its workers are stopped, what finished is kept) and exit with 130 and 143.
"""

from __future__ import annotations

import importlib
import pkgutil
import signal
import sys

import typer

try:  # typer vendors click from 0.17 on; before, it used the click package
    from typer._click.exceptions import ClickException, UsageError
except ImportError:  # pragma: no cover
    from click.exceptions import ClickException, UsageError  # type: ignore[no-redef]

from blind_cli import commands
from blind_cli.app import app
from blind_cli.errors import BlindError

for _mod in pkgutil.iter_modules(commands.__path__):
    importlib.import_module(f"{commands.__name__}.{_mod.name}")

INTERRUPTED = 130  # 128 + SIGINT, what a shell reports for Ctrl-C
_terminated = False


def _on_sigterm(signum, frame) -> None:
    """SIGTERM (``kill``, a job scheduler's stop) unwinds like Ctrl-C, so the same cleanup runs."""
    global _terminated
    _terminated = True
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a second SIGTERM ends the process at once
    raise KeyboardInterrupt


def _usage_line(exc: ClickException) -> str:
    ctx = getattr(exc, "ctx", None)
    where = f"{ctx.command_path}: " if ctx is not None else ""
    hint = f" (see '{ctx.command_path} --help')" if ctx is not None and isinstance(exc, UsageError) else ""
    return f"error: {where}{exc.format_message()}{hint}"


def main() -> None:
    import matplotlib

    matplotlib.use("Agg")  # the command writes picture files and opens no window; the library leaves the backend alone
    signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        # not standalone: usage errors come here to be printed as one line; typer.Exit codes are returned
        code = app(standalone_mode=False)
    except BlindError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    except ClickException as exc:
        if exc.format_message():  # empty: `blind` alone, which has just printed the help
            print(_usage_line(exc), file=sys.stderr)
        sys.exit(exc.exit_code)
    except (typer.Abort, KeyboardInterrupt):
        code = INTERRUPTED
    except SystemExit as exc:  # a command's own exit status
        code = exc.code
    if code == INTERRUPTED and _terminated:
        code = 128 + signal.SIGTERM
    sys.exit(code if isinstance(code, int) else 0)


if __name__ == "__main__":
    main()
