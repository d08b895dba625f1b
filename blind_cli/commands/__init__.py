"""CLI commands; each module attaches its commands to ``blind_cli.app.app``."""
