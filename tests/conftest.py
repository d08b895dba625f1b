import os

import matplotlib

matplotlib.use("Agg")
# The suite's own roadmap cache, never the user's: a test run must not write into BLIND_CACHE. Roadmaps
# already built there are copied in (read, not written) so that the suite does not rebuild them.
USER_CACHE = os.environ.get("BLIND_CACHE")
TEST_CACHE = os.path.abspath(
    os.environ.get("BLIND_TEST_CACHE", os.path.join(os.path.dirname(__file__), "..", "out", "test-cache"))
)
os.environ["BLIND_CACHE"] = TEST_CACHE
if USER_CACHE and os.path.isdir(USER_CACHE) and os.path.realpath(USER_CACHE) != os.path.realpath(TEST_CACHE):
    import shutil

    os.makedirs(TEST_CACHE, exist_ok=True)
    for name in os.listdir(USER_CACHE):
        if name.endswith(".roadmap.npz") and not os.path.exists(os.path.join(TEST_CACHE, name)):
            shutil.copyfile(os.path.join(USER_CACHE, name), os.path.join(TEST_CACHE, name))

import pytest  # noqa: E402

import blind_cli.cli  # noqa: E402,F401  attaches every command to the app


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
