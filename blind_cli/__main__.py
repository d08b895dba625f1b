"""``python -m blind_cli``: the ``blind`` command."""

from blind_cli.cli import main

main()
