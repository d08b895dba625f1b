"""The browser critic end to end: Algorithm 1 waits on a page that a real headless Chromium loads,
clicks, reloads and answers; the loop receives the critique the page gave."""

import io
import json
import threading
import urllib.error
import urllib.request

import numpy as np
import pytest
from rich.console import Console

from blind_cli.contracts import LabelUnits
from blind_cli.critics.web import WebCritic
from blind_cli.world.problems import sample_problem
from chromium import Chromium, find_chromium

CHROMIUM = find_chromium()
needs_browser = pytest.mark.skipif(
    CHROMIUM is None, reason="no Chromium on PATH (apt-get install chromium): the browser critic needs a real browser"
)


def quiet_critic(tmp_path, **options) -> WebCritic:
    return WebCritic(
        WebCritic.Options(open_browser=False, png=False, html=False, output_dir=str(tmp_path), **options),
        console=Console(file=io.StringIO()),
    )


def post(url: str, body: dict) -> tuple[int, dict]:
    request = urllib.request.Request(url, json.dumps(body).encode(), {"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(request, timeout=10) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read() or b"{}")


def test_the_page_takes_answers_only_with_its_token_and_for_the_proposal_on_show(scenario, robot, tmp_path):
    problem = sample_problem(scenario, robot, 1)
    Q = np.linspace(problem.start, problem.goal, 6)
    critic = quiet_critic(tmp_path)
    url = critic.start()
    assert url.startswith("http://127.0.0.1:") and "/s/" in url
    result = {}
    loop = threading.Thread(target=lambda: result.setdefault("critique", critic.review(problem, Q, None)), daemon=True)
    loop.start()
    try:
        base = url.rstrip("/")
        for _ in range(200):
            with urllib.request.urlopen(base + "/api/state", timeout=10) as r:
                state = json.loads(r.read())
            if state["status"] == "proposal":
                break
            loop.join(0.05)
        assert state["id"] == 1 and len(state["draft"]) == 5 and len(state["view"]["facts"]) == 5
        root = url.split("/s/")[0]
        assert post(root + "/api/answer", {"id": 1, "accepted": True})[0] == 404  # no token: nothing
        assert post(base + "/api/answer", {"id": 7, "accepted": True})[0] == 409  # not the proposal on show
        assert post(base + "/api/label", {"id": 1, "unit": 5, "good": False})[0] == 400  # no segment 6
        assert post(base + "/api/label", {"id": 1, "unit": 3, "good": False}) == (200, {"ok": True})
        assert post(base + "/api/answer", {"id": 1, "accepted": False, "labels": [True] * 3})[0] == 400
        assert (
            post(base + "/api/answer", {"id": 1, "accepted": False, "labels": [True, True, True, False, True]})[0]
            == 200
        )
        loop.join(30)
    finally:
        critic.close()
    critique = result["critique"]
    assert not critique.accepted and critique.segment_labels.tolist() == [True, True, True, False, True]
    answers = [(asked, answer) for _, asked, answer in critique.response.answers]
    assert answers == [("page", "shown"), ("segment 4", "bad"), ("verdict", "reject")]
    assert critique.response.decide_s == critique.response.answers[1][0]  # the first segment marked bad


@needs_browser
def test_a_person_labels_reloads_and_rejects_in_a_real_browser(scenario, robot, tmp_path):
    from blind_cli.loop import EpisodeStreams, solve
    from blind_cli.methods import build_method
    from blind_cli.roadmap_cache import cached_roadmap

    problem = sample_problem(scenario, robot, 0)
    method = build_method(scenario, "blind")
    roadmap = cached_roadmap(scenario, robot)
    browser = Chromium(CHROMIUM)  # started (forked) before any thread of this test
    critic = quiet_critic(tmp_path, participant="w1")
    url = critic.start()
    result = {}

    def run():
        try:
            result["episode"] = solve(
                problem,
                method.planner,
                critic,
                2,
                EpisodeStreams.of(0, "blind"),
                roadmap=roadmap,
                learner=method.learner,
                roadmap_spec=scenario.roadmap,
                method="blind",
            )
        except BaseException as exc:  # noqa: BLE001 - handed to the test below
            result["error"] = exc

    loop = threading.Thread(target=run, daemon=True)
    loop.start()
    try:
        browser.goto(url)
        state = "window.blindViewer && window.blindViewer.state()"
        browser.wait_for(f"{state} && window.blindViewer.state().proposal === 1", timeout=300)
        n = browser.js("window.blindViewer.state().units")
        strip = browser.js("[...document.querySelectorAll('#strip div')].map(d => d.textContent)")
        rows = browser.js("[...document.querySelectorAll('#table tbody tr')].map(r => r.cells[0].textContent)")
        assert strip == rows == [str(k) for k in range(1, n + 1)]  # one numbering in the page too
        browser.click("#strip div:nth-child(2)")  # segment 2: bad
        browser.wait_for("window.blindViewer.state().labels[1] === false")
        assert "segment 2 / " in browser.js("document.getElementById('where').textContent")
        browser.call("Page.reload")
        browser.wait_for(f"{state} && window.blindViewer.state().proposal === 1")
        assert browser.js("window.blindViewer.state().labels") == [None] + [False] + [None] * (n - 2)  # kept
        browser.key("r")  # reject with these labels: the unlabelled count as good
        browser.wait_for(f"{state}.proposal === 2", timeout=300)
        assert browser.js("document.getElementById('told').textContent").startswith("What changed:")
        browser.key("a")
        if browser.wait_for("!document.getElementById('modal').hidden || window.blindViewer.state().proposal === null"):
            if browser.js("!document.getElementById('modal').hidden"):  # through the sensed map: confirm
                browser.click("#modal-yes")
        loop.join(120)
        requested = browser.requested()
    finally:
        critic.close()
        browser.close()
    assert "error" not in result, result.get("error")
    episode = result["episode"]
    first, second = episode.queries
    units = LabelUnits.of(len(first.critique.segment_labels), first.guidance)
    assert len(units) == n and not first.critique.accepted
    assert units.labels(first.critique.segment_labels).tolist() == [k != 1 for k in range(n)]
    response = first.critique.response
    assert response.interface == "web" and response.participant == "w1" and len(response.truth_good) == n
    answers = [(asked, answer) for _, asked, answer in response.answers]
    assert answers == [("page", "shown"), ("segment 2", "bad"), ("page", "reloaded"), ("verdict", "reject")]
    assert second.critique.accepted and episode.success
    assert requested and all(u.startswith(url.split("/s/")[0]) for u in requested), requested  # nothing from elsewhere


@needs_browser
def test_the_offline_view_runs_in_a_real_browser_with_one_numbering(scenario, robot, tmp_path):
    from blind_cli.contracts import Guidance
    from blind_cli.viz.html import write_trajectory_html

    problem = sample_problem(scenario, robot, 0)
    Q = np.linspace(problem.start, problem.goal, 21)
    ts = np.array([0, 2, 4, 6, 12, 14, 16, 18, 19, 20])
    guidance = Guidance(np.arange(10), np.arange(9), ts, robot.fk_many(Q[ts]), Q[ts])
    path = write_trajectory_html(tmp_path / "view.html", problem, Q, guidance, title="offline")
    browser = Chromium(CHROMIUM)
    try:
        browser.goto(path.as_uri())
        browser.wait_for("window.blindViewer && window.blindViewer.state().units === 9")
        where = lambda: browser.js("document.getElementById('where').textContent")
        assert where().startswith("segment 1 / 9 · waypoints 0–2")
        browser.key("ArrowRight")
        browser.key("ArrowRight")
        browser.key("ArrowRight")
        assert where().startswith("segment 4 / 9 · waypoints 6–12")  # the slider names the unit, not the segment
        browser.click("#strip div:nth-child(8)")  # offline, a click selects (nothing to answer)
        assert where().startswith("segment 8 / 9 · waypoints 18–19")
        browser.call("Input.dispatchKeyEvent", type="keyDown", key=" ", text=" ")  # play
        browser.wait_for("window.blindViewer.state().frame > 60")
        errors = [e for e in browser.events if e.get("method") == "Runtime.exceptionThrown"]
        assert errors == [] and all(u.startswith("file://") for u in browser.requested())
    finally:
        browser.close()
