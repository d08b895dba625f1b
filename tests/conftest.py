import os

import matplotlib

matplotlib.use("Agg")
os.environ.setdefault("BLIND_CACHE", os.path.join(os.path.dirname(__file__), "..", "out", "test-cache"))

import blind_cli.cli  # noqa: E402,F401  attaches every command to the app
