"""``python -m blind_cli``: the ``blind`` command."""

from blind_cli.cli import main

if __name__ == "__main__":  # not when imported (the API reference imports every module)
    main()
