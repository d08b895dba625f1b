import os

import matplotlib

matplotlib.use("Agg")
os.environ.setdefault("BLIND_CACHE", os.path.join(os.path.dirname(__file__), "..", "out", "test-cache"))

import blind_cli.cli  # noqa: E402,F401  attaches every command to the app


import pytest  # noqa: E402


@pytest.fixture(scope="session")
def scenario():
    """The bundled paper scenario, fetch_box."""
    from blind_cli.scenario import load_scenario, resolve_scenario

    return load_scenario(resolve_scenario("fetch_box"))


@pytest.fixture(scope="session")
def robot(scenario):
    """fetch_box's Fetch, built through the robots registry."""
    from blind_cli.world.problems import load_robot

    return load_robot(scenario)
