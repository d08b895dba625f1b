"""Our hand-written viewer (blind_cli/viz/viewer.*) against viser + pinocchio's ViserVisualizer, in
numbers: what each adds to an install, what a browser loads, how long until the robot is on screen
in a real headless Chromium, and which of the browser critic's needs each meets.

    python benchmarks/viewer_compare.py            # viser measured only when it is installed
    pip install viser && python benchmarks/viewer_compare.py

Prints one table; the figures go to docs/critique.md with the machine load (uptime).
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from importlib import metadata
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from chromium import Chromium, find_chromium  # noqa: E402


def dist_size(name: str) -> tuple[int, int]:
    """(bytes installed, files) of an installed distribution."""
    d = metadata.distribution(name)
    paths = [d.locate_file(f) for f in d.files or []]
    return sum(p.stat().st_size for p in paths if Path(p).is_file()), len(paths)


def requirements_closure(name: str, seen: set[str] | None = None) -> set[str]:
    """Every distribution ``name`` needs, transitively (markers for extras skipped)."""
    seen = seen if seen is not None else set()
    try:
        reqs = metadata.requires(name) or []
    except metadata.PackageNotFoundError:
        return seen
    for r in reqs:
        if "extra ==" in r:
            continue
        dep = r.split(";")[0].split("[")[0]
        for sep in "<>=!~ (":
            dep = dep.split(sep)[0]
        dep = dep.strip().lower().replace("_", "-")
        if dep and dep not in seen:
            seen.add(dep)
            requirements_closure(dep, seen)
    return seen


def problem_and_trajectory():
    from blind_cli.scenario import load_scenario, resolve_scenario
    from blind_cli.world.problems import load_robot, sample_problem

    scenario = load_scenario(resolve_scenario("fetch_box"))
    robot = load_robot(scenario)
    problem = sample_problem(scenario, robot, 0)
    return problem, np.linspace(problem.start, problem.goal, 21)


def ours(browser: Chromium, problem, Q) -> dict:
    from blind_cli.critics.person import PersonCritic
    from blind_cli.viz import html

    critic = PersonCritic(PersonCritic.Options(png=False, html=False, record_truth=False))
    proposal = critic.propose(problem, Q, None)
    from blind_cli.critics.person import page_extra

    data = html.view_data(problem, Q, None, None, title="bench") | page_extra(proposal)
    path = Path(tempfile.mkdtemp()) / "view.html"
    path.write_text(html.page(data))
    assets = sum(len(html._asset(n).splitlines()) for n in ("viewer.js", "viewer.css", "viewer.html"))
    t0 = time.perf_counter()
    browser.goto(path.as_uri())
    browser.wait_for("window.blindViewer && window.blindViewer.state().units > 0")
    shown = time.perf_counter() - t0
    draws = browser.js(
        "(() => { const t = performance.now(); for (let i = 0; i < 20; i++) window.blindViewer.select(i % 5);"
        " return (performance.now() - t) / 20; })()"
    )
    return {
        "page_bytes": path.stat().st_size,
        "code_lines": assets + len(Path(html.__file__).read_text().splitlines()),
        "first_view_s": shown,
        "redraw_ms": draws,
        "new_dependencies": 0,
    }


def viser_numbers(browser: Chromium, problem, Q) -> dict | None:
    try:
        import viser
        from pinocchio.visualize import ViserVisualizer
    except ImportError:
        return None
    import pinocchio as pin

    robot = problem.robot
    server = (
        viser.ViserServer(host="127.0.0.1", port=8089, verbose=False)
        if "verbose" in viser.ViserServer.__init__.__code__.co_varnames
        else viser.ViserServer(host="127.0.0.1", port=8089)
    )
    viz = ViserVisualizer(robot.model, robot.geometry, robot.geometry)
    viz.initViewer(viewer=server, loadModel=True)
    viz.display(pin.neutral(robot.model))
    t0 = time.perf_counter()
    browser.goto(f"http://127.0.0.1:{server.get_port()}/")
    while not server.get_clients() and time.perf_counter() - t0 < 60:
        time.sleep(0.05)
    shown = time.perf_counter() - t0
    time.sleep(2)
    browser.js("1")
    loaded = sum(
        e["params"].get("encodedDataLength", 0) for e in browser.events if e.get("method") == "Network.loadingFinished"
    )
    webgl = browser.js(
        "(() => { const c = document.createElement('canvas'); return !!(c.getContext('webgl2') || c.getContext('webgl')); })()"
    )
    server.stop()
    size, files = dist_size("viser")
    deps = requirements_closure("viser")
    ours_deps = requirements_closure("blind")
    keys = [m for m in dir(viser.ViserServer) + dir(viser.ClientHandle) if "key" in m.lower()]
    return {
        "page_bytes": loaded,
        "installed_bytes": size,
        "files": files,
        "first_view_s": shown,
        "new_dependencies": sorted(deps - ours_deps - {"blind"}),
        "webgl": webgl,
        "keyboard_api": keys,
        "version": viser.__version__,
    }


def main() -> None:
    binary = find_chromium()
    if binary is None:
        raise SystemExit("needs Chromium on PATH (apt-get install chromium)")
    problem, Q = problem_and_trajectory()
    browser = Chromium(binary)
    try:
        mine = ours(browser, problem, Q)
        theirs = viser_numbers(browser, problem, Q)
    finally:
        browser.close()
    print(f"load: {os.getloadavg()[0]:.1f} (1 min)")
    print(json.dumps({"ours": mine, "viser": theirs}, indent=1, default=str))


if __name__ == "__main__":
    main()
