"""``blind benchmark`` / ``blind report``: the paper's experiment end to end on a small scenario,
resuming after Ctrl-C, identical results for 1 and 2 workers, crashed episodes kept as error
rows and retried, and the results store refusing files that are not its own."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from blind_cli.app import app
from blind_cli.benchmark.report import select, summarize
from blind_cli.benchmark.runner import EpisodeJob, EpisodeStreams, execute, stable_hash
from blind_cli.benchmark.store import Experiment, ResultsStore
from blind_cli.errors import BlindError
from blind_cli.scenario import BUNDLED

runner = CliRunner()
METHODS = "p-trajopt,blind"


def _tiny(**changes) -> dict:
    """fetch_box made small: 3 demos, 9 waypoints, a cheaper TrajOpt, 3 problems, 2 queries."""
    data = yaml.safe_load((BUNDLED / "fetch_box.yaml").read_text())
    data["name"] = "tiny_box"
    data["sensor"] = {**data.get("sensor", {}), "width": 64, "height": 48}
    data["roadmap"] = {**data.get("roadmap", {}), "demos": 3, "keyposes": 5, "demo_timeout": 1.0}
    data["planner"] = {**data.get("planner", {}), "waypoints": 9, "options": {"restarts": 0, "max_iterations": 15}}
    data["benchmark"] = {"problems": 3, "max_queries": 2, "methods": ["p-trajopt", "blind"]}
    data.update(changes)
    return data


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("scenario") / "tiny_box.yaml"
    path.write_text(yaml.safe_dump(_tiny(), sort_keys=False))
    return path


def _invoke(*args: str):
    result = runner.invoke(app, ["benchmark", *args], terminal_width=200)
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result


def _episodes(directory: Path, methods=("p-trajopt", "blind")) -> list[dict]:
    with ResultsStore.open(directory) as store:
        rows = [e for e in store.episodes() if e["method"] in methods]
        labels = {q["episode_id"]: [] for q in store.queries()}
        for q in store.queries():
            labels[q["episode_id"]].append((q["query_index"], q["accepted"], tuple(q["labels"]), q["plan_status"]))
    for e in rows:
        e["query_labels"] = labels.get(e["id"], [])
    return rows


def _outcome(rows: list[dict]) -> dict:
    """What must not depend on workers, order or interruptions: everything but times and ids."""
    return {(e["seed"], e["method"]): (e["success"], e["queries"], e["error"], tuple(e["query_labels"])) for e in rows}


@pytest.fixture(scope="module")
def uninterrupted(tiny, tmp_path_factory) -> Path:
    """3 problems × (p-trajopt, blind) in one go, 2 workers."""
    out = tmp_path_factory.mktemp("uninterrupted")
    result = _invoke(str(tiny), "--methods", METHODS, "--jobs", "2", "-o", str(out))
    assert result.exit_code == 0, result.output
    return out


@pytest.mark.slow
def test_benchmark_end_to_end_writes_table_store_and_pictures(uninterrupted):
    out = uninterrupted
    for name in ("results.sqlite", "summary.json", "episodes.csv", "queries.png", "roadmap.npz"):
        assert (out / name).is_file(), name
    with ResultsStore.open(out) as store:
        rows = store.episodes()
        assert len(rows) == 6 and len({e["seed"] for e in rows}) == 3
        assert sorted((e["seed"], e["method"]) for e in rows) == sorted(
            (s, m) for s in {e["seed"] for e in rows} for m in ("p-trajopt", "blind")
        )
        for e in rows:
            assert e["error"] is None, e["error"]
            assert 1 <= e["queries"] <= 2
            assert e["peak_memory_mb"] > 50
            assert e["total_time"] > 0 and e["plan_time"] > 0
            qs = store.queries([e["id"]])
            assert [q["query_index"] for q in qs] == list(range(1, e["queries"] + 1))
            assert [bool(q["accepted"]) for q in qs] == [False] * (e["queries"] - 1) + [bool(e["success"])]
            for q in qs:
                assert np.asarray(q["trajectory"]).shape == (9, 8) and len(q["labels"]) == 8
                assert (q["guidance"] is None) == (e["method"] == "p-trajopt")
        summary = summarize(store, select(store))
        for m in ("p-trajopt", "blind"):
            s, ok = summary[m], [e for e in rows if e["method"] == m]
            capped = [e["queries"] if e["success"] else 2 for e in ok]
            assert s.n == 3 and s.n_errors == 0 and s.success_rate == np.mean([e["success"] for e in ok])
            assert s.queries_mean == pytest.approx(np.mean(capped))
            assert s.queries_std == pytest.approx(np.std(capped, ddof=1))
        # Planner Arena's view of the same episodes: one run per episode, same id, same outcome
        runs = {r[0]: r[1:] for r in store.conn.execute("SELECT id, solved, queries, status FROM runs")}
        assert runs == {e["id"]: (e["success"], e["queries"], 0 if e["success"] else 1) for e in rows}
        assert {r[0] for r in store.conn.execute("SELECT name FROM plannerConfigs")} == {"p-trajopt", "blind"}
        assert store.conn.execute("SELECT runcount FROM experiments").fetchall() == [(6,)]
    summary_file = json.loads((out / "summary.json").read_text())
    assert set(summary_file["methods"]) == {"p-trajopt", "blind"}
    assert summary_file["methods"]["blind"]["n"] == 3


@pytest.mark.slow
def test_interrupted_then_resumed_equals_uninterrupted_with_one_worker(tiny, uninterrupted, tmp_path):
    """Ctrl-C part-way through 2 problems, finish them, then extend to 3 — with ONE worker — gives
    exactly the episodes of the uninterrupted 2-worker run: none missing, none repeated, same results."""
    out = tmp_path / "resumed"
    cmd = [
        sys.executable,
        "-m",
        "blind_cli.cli",
        "benchmark",
        str(tiny),
        "--methods",
        METHODS,
        "--problems",
        "2",
        "--jobs",
        "1",
        "-o",
        str(out),
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    db = out / "results.sqlite"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            if sqlite3.connect(f"file:{db}?mode=ro", uri=True).execute("SELECT COUNT(*) FROM episodes").fetchone()[0]:
                break
        except sqlite3.Error:
            pass
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the whole process group, workers included
    out_text, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "run the same command again to resume" in " ".join(out_text.split())
    for _ in range(50):  # the workers were stopped with the parent (the resource tracker follows it)
        leftover = subprocess.run(["pgrep", "-g", str(proc.pid)], capture_output=True, text=True).stdout.split()
        if not leftover:
            break
        time.sleep(0.1)
    assert leftover == []
    first = {e["id"]: (e["seed"], e["method"], e["finished_at"]) for e in _episodes(out)}
    assert 1 <= len(first) < 4

    for problems in ("2", "3"):
        result = _invoke(str(tiny), "--methods", METHODS, "--problems", problems, "--jobs", "1", "-o", str(out))
        assert result.exit_code == 0, result.output
    resumed = _episodes(out)
    keys = [(e["seed"], e["method"]) for e in resumed]
    assert len(keys) == len(set(keys)) == 6
    assert all(first[e["id"]] == (e["seed"], e["method"], e["finished_at"]) for e in resumed if e["id"] in first)
    assert _outcome(resumed) == _outcome(_episodes(uninterrupted))

    # the same numbers of Table I from either store
    with ResultsStore.open(out) as a, ResultsStore.open(uninterrupted) as b:
        sa, sb = summarize(a, select(a)), summarize(b, select(b))
        for m in ("p-trajopt", "blind"):
            for field in ("n", "success_rate", "queries_mean", "queries_std"):
                assert getattr(sa[m], field) == getattr(sb[m], field)


@pytest.mark.slow
def test_crashed_episodes_are_error_rows_and_retried_on_rerun(tmp_path):
    """An exception inside the worker (here: no IK solution for an unreachable goal) is stored
    with its message, the run goes on to the next episode, and a re-run retries it."""
    bad = _tiny(problems={**_tiny()["problems"], "goal": {"center": [3.0, 0.0, 0.72]}, "ik_attempts": 2})
    path = tmp_path / "unreachable.yaml"
    path.write_text(yaml.safe_dump(bad, sort_keys=False))
    out = tmp_path / "out"
    args = (str(path), "--methods", "p-trajopt", "--problems", "2", "--jobs", "1", "-o", str(out))
    result = _invoke(*args)
    assert result.exit_code == 0, result.output
    first = _episodes(out, ("p-trajopt",))
    assert len(first) == 2
    assert all("no collision-free IK solution" in e["error"] and e["queries"] == 0 for e in first)
    summary = json.loads((out / "summary.json").read_text())["methods"]["p-trajopt"]
    assert summary["n"] == 0 and summary["n_errors"] == 2 and summary["success_rate"] is None

    result = _invoke(*args)
    assert "0 episodes already in" in result.output and "2 to run" in result.output
    again = _episodes(out, ("p-trajopt",))
    assert len(again) == 2 and {e["id"] for e in again}.isdisjoint({e["id"] for e in first})


def test_report_refuses_what_is_not_a_results_store(tmp_path):
    with pytest.raises(BlindError, match="no results.sqlite"):
        ResultsStore.open(tmp_path)
    with pytest.raises(BlindError, match="no such directory"):
        ResultsStore.open(tmp_path / "missing")
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    conn = sqlite3.connect(foreign / "results.sqlite")
    conn.execute("CREATE TABLE experiments (id INTEGER)")
    conn.commit()
    conn.close()
    with pytest.raises(BlindError, match="not a blind results database"):
        ResultsStore.open(foreign)
    with pytest.raises(BlindError, match="not a blind results database"):
        ResultsStore.create(foreign, "fetch_box")  # nor is a foreign file written into
    corrupt = tmp_path / "corrupt"
    corrupt.mkdir()
    (corrupt / "results.sqlite").write_bytes(np.random.default_rng(0).bytes(4096))
    with pytest.raises(BlindError, match="not a blind results database"):
        ResultsStore.open(corrupt)
    fresh = tmp_path / "fresh"
    ResultsStore.create(fresh, "fetch_box").close()
    with ResultsStore.open(fresh) as store, pytest.raises(BlindError, match="no benchmark has run"):
        select(store)
    with pytest.raises(BlindError, match="scenario 'fetch_box'"):
        ResultsStore.create(fresh, "other_box")

    # as the user meets it: one line on stderr, exit code 2
    done = subprocess.run(
        [sys.executable, "-m", "blind_cli.cli", "report", str(foreign)], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0 and "not a blind results database" in done.stderr


def test_store_replaces_crashed_rows_and_summary_counts_failures_at_the_cap(tmp_path):
    """Synthetic rows: the store's resume keys and Table I's convention, checked by hand."""
    with ResultsStore.create(tmp_path, "s") as store:
        store.set_meta("last_run", {"methods": ["a"], "configs": {"a": "h"}, "seeds": [0, 1, 2, 3]})
        base = {"scenario": "s", "method": "a", "config_hash": "h", "max_queries": 10, "total_time": 1.0}
        store.insert(
            {
                **base,
                "seed": 0,
                "success": True,
                "accepted": True,
                "queries": 2,
                "query_rows": [
                    {"index": 1, "accepted": False, "timings": {"plan": 1.0}},
                    {"index": 2, "accepted": True, "timings": {"plan": 3.0}},
                ],
            }
        )
        store.insert({**base, "seed": 1, "success": False, "accepted": False, "queries": 10})
        store.insert({**base, "seed": 2, "success": True, "accepted": True, "queries": 4})
        store.insert({**base, "seed": 3, "success": False, "queries": 0, "error": "RuntimeError: x"})
        assert store.finished("s") == {(0, "a", "h"), (1, "a", "h"), (2, "a", "h")}
        s = summarize(store, select(store))["a"]
        assert (s.n, s.n_errors, s.success_rate) == (3, 1, pytest.approx(2 / 3))
        assert s.queries_mean == pytest.approx(16 / 3) and s.queries_mean_solved == pytest.approx(3.0)
        assert s.queries_std == pytest.approx(np.std([2, 10, 4], ddof=1))
        assert s.plan_time_median_s == pytest.approx(2.0)
        store.insert({**base, "seed": 3, "success": True, "accepted": True, "queries": 1})  # the retry replaces it
        assert len(store.episodes()) == 4 and store.finished("s") == {(i, "a", "h") for i in range(4)}
        assert [q["query_index"] for q in store.queries()] == [1, 2]


def test_an_accepted_colliding_trajectory_is_a_failure_counted_as_unsafe(tmp_path):
    """Synthetic rows: success is accepted AND free; unsafe accepted apart, in Table I, summary.json,
    Planner Arena's status and compare."""
    from blind_cli.benchmark.compare import compare, pool
    from blind_cli.benchmark.report import summary_json

    with ResultsStore.create(tmp_path, "s") as store:
        store.set_meta("last_run", {"methods": ["a", "b"], "configs": {"a": "h", "b": "h"}, "seeds": [0, 1, 2, 3]})
        base = {"scenario": "s", "config_hash": "h", "max_queries": 10, "total_time": 1.0}
        exp = store.experiment_id(Experiment("s-test", "base", 10, "noisy-oracle", 0, "{}"))
        for method, outcomes in (("a", ["safe", "unsafe", "safe", "none"]), ("b", ["safe"] * 3 + ["unsafe"])):
            for seed, what in enumerate(outcomes):
                store.insert(
                    {
                        **base,
                        "method": method,
                        "seed": seed,
                        "queries": 3,
                        "success": what == "safe",
                        "accepted": what != "none",
                        "unsafe": what == "unsafe",
                    },
                    exp,
                    store.planner_id(method, {}),
                )
        summary = summarize(store, select(store))
        assert (summary["a"].success_rate, summary["a"].unsafe_accepted, summary["a"].unsafe_rate) == (0.5, 1, 0.25)
        assert summary["a"].queries_mean == pytest.approx((3 + 10 + 3 + 10) / 4)  # an unsafe one counts at the cap
        assert summary_json(summary, "s")["methods"]["b"]["unsafe_accepted"] == 1
        assert [r[0] for r in store.conn.execute("SELECT status FROM runs ORDER BY id")] == [0, 3, 0, 1, 0, 0, 0, 3]
        assert store.conn.execute("SELECT description FROM enums WHERE name = 'status' AND value = 3").fetchone() == (
            "accepted but collides on the true scene",
        )
    c = compare(pool([tmp_path]), ["a", "b"])
    assert [s.unsafe.mean for s in c.methods] == [0.25, 0.25]
    assert (c.pairs[0].success.only_a, c.pairs[0].success.only_b) == (0, 1)
    assert (c.pairs[0].unsafe.only_a, c.pairs[0].unsafe.only_b) == (1, 1)


def test_an_older_store_gains_the_verdict_columns_and_oracle_rows_are_backfilled(tmp_path):
    """A store written before the true-scene check: opened, it gains the columns; rows judged by the
    oracle get accepted = success, unsafe = 0 without a re-run; others are run again (not finished)."""
    import sqlite3

    with ResultsStore.create(tmp_path, "s") as store:
        store.insert(
            {
                "scenario": "s",
                "method": "a",
                "config_hash": "h",
                "max_queries": 10,
                "seed": 0,
                "success": True,
                "accepted": True,
                "queries": 1,
            }
        )
    with sqlite3.connect(tmp_path / "results.sqlite") as conn:  # as an older blind left it
        from blind_cli.benchmark.store import EPISODE_COLUMNS, VERDICT_COLUMNS

        kept = [c for c in EPISODE_COLUMNS if c not in dict(VERDICT_COLUMNS)]
        conn.execute(f"CREATE TABLE old AS SELECT id, {', '.join(kept)} FROM episodes")
        conn.execute("DROP TABLE episodes")
        conn.execute("ALTER TABLE old RENAME TO episodes")
        conn.execute(
            "INSERT INTO episodes (id, scenario, seed, method, config_hash, max_queries, success, queries) "
            "VALUES (2, 's', 1, 'a', 'other', 10, 1, 2)"
        )
    with ResultsStore.open(tmp_path) as store:
        assert store.episodes()[0]["accepted"] is None
        assert store.finished("s") == set()
        assert store.backfill_oracle_verdicts(["h"]) == 1
        assert store.finished("s") == {(0, "a", "h")}
        assert store.episodes()[0]["unsafe"] == 0


def test_episode_streams_depend_on_seed_and_method_only_and_the_planner_on_the_seed_alone():
    def draws(seed, method):
        st = EpisodeStreams.of(seed, method)
        return st.planner.random(4), st.learner.random(4)

    (p, le), (p2, le2) = draws(3, "blind"), draws(3, "blind")
    assert np.array_equal(p, p2) and np.array_equal(le, le2)
    other_method, other_seed = draws(3, "p-blind"), draws(4, "blind")
    assert np.array_equal(p, other_method[0])  # common random numbers for the planner
    assert not np.array_equal(le, other_method[1])
    assert not np.array_equal(p, other_seed[0]) and not np.array_equal(le, other_seed[1])
    assert not np.array_equal(p, le)
    # the same in a fresh interpreter (no per-process string hashing)
    code = "from blind_cli.benchmark.runner import stable_hash; print(stable_hash('blind'))"
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "PYTHONHASHSEED": "123"},
    )
    assert int(out.stdout) == stable_hash("blind")


def test_ray_executor_without_ray_says_how_to_install(scenario):
    try:
        import ray  # noqa: F401

        pytest.skip("ray is installed")
    except ImportError:
        pass
    job = EpisodeJob(scenario, None, "blind", 0, 1, None)
    with pytest.raises(BlindError, match=r"executor 'ray' needs the ray extra: pip install 'blind\[ray\]'"):
        list(execute([job], "ray"))


@pytest.mark.slow
def test_ray_executor_gives_the_process_pools_episodes(tiny, uninterrupted, tmp_path):
    """With the optional ray extra installed: a local Ray cluster runs the same jobs to the same episodes."""
    pytest.importorskip("ray")
    out = tmp_path / "ray"
    result = _invoke(
        str(tiny),
        "--methods",
        METHODS,
        "--executor",
        "ray",
        "--jobs",
        "2",
        "--roadmap",
        str(uninterrupted / "roadmap.npz"),
        "-o",
        str(out),
    )
    assert result.exit_code == 0, result.output
    assert _outcome(_episodes(out)) == _outcome(_episodes(uninterrupted))


def test_a_later_run_on_the_same_problems_adds_its_methods_to_the_report():
    from blind_cli.benchmark.runner import merged_run

    first = {
        "methods": ["p-trajopt", "blind"],
        "configs": {"p-trajopt": "a", "blind": "b"},
        "seeds": [0, 1],
        "max_queries": 10,
        "critic": "oracle",
    }
    more = {**first, "methods": ["blind+", "blind"], "configs": {"blind+": "c", "blind": "b2"}}
    merged = merged_run(first, more)
    assert merged["methods"] == ["p-trajopt", "blind+", "blind"]  # earlier ones first, then this run's order
    assert merged["configs"] == {"p-trajopt": "a", "blind": "b2", "blind+": "c"}
    other_problems = {**more, "seeds": [0, 1, 2]}
    assert merged_run(first, other_problems) == other_problems
    assert merged_run(None, first) == first


def test_a_changed_plugin_default_changes_the_resume_key():
    from blind_cli.learners.birl import BIRL
    from blind_cli.methods import resolved_options
    from blind_cli.scenario import load_scenario, resolve_scenario

    scenario = load_scenario(resolve_scenario("fetch_box"))
    before = resolved_options(scenario, "blind")
    assert before["learners"]["options"]["estimate"] == BIRL.Options().estimate  # defaults are spelled out
    other = scenario.model_copy(
        update={"learner": scenario.learner.model_copy(update={"options": {"estimate": "mean"}})}
    )
    assert (resolved_options(other, "blind") == before) == (BIRL.Options().estimate == "mean")
    assert resolved_options(scenario, "p-trajopt").get("learners") is None


def test_an_option_added_later_is_out_of_the_key_at_its_earlier_behaviour():
    """A store written before label_noise / guidance_tube existed resumes: at their off values (the
    behaviour before they existed) the key is the one those stores have; switched on, or at a
    default that is not the earlier behaviour, the key differs."""
    from blind_cli.benchmark.config import LATER_OPTIONS, config_hash
    from blind_cli.methods import resolved_options
    from blind_cli.scenario import load_scenario, resolve_scenario

    scenario = load_scenario(resolve_scenario("fetch_box"))
    spec = resolved_options(scenario, "blind")
    assert all(option in spec[kind]["options"] for kind, option in LATER_OPTIONS)  # the options exist
    current = config_hash({}, spec, "r")
    changed = [key for key, earlier in LATER_OPTIONS.items() if spec[key[0]]["options"][key[1]] != earlier]
    for (kind, option), earlier in LATER_OPTIONS.items():
        spec[kind]["options"][option] = earlier
    older = json.loads(json.dumps(spec))
    for kind, option in LATER_OPTIONS:
        del older[kind]["options"][option]
    assert config_hash({}, spec, "r") == config_hash({}, older, "r")
    assert (current == config_hash({}, older, "r")) == (not changed)  # min_approx_improve_frac's default moved
    noisy = json.loads(json.dumps(spec))
    noisy["learners"]["options"]["label_noise"] = 0.1
    assert config_hash({}, noisy, "r") != config_hash({}, spec, "r")


def test_a_scenario_file_edited_during_a_run_changes_nothing(tmp_path):
    """Workers get the scenario the parent validated, not its path to read again."""
    from blind_cli.benchmark.runner import plan_benchmark, run_benchmark

    path = tmp_path / "tiny_box.yaml"
    path.write_text(yaml.safe_dump(_tiny(), sort_keys=False))
    run = plan_benchmark(path, "p-trajopt", problems=1, max_queries=1, output=tmp_path / "out")
    path.write_text("name: [this is no scenario")
    run_benchmark(run, jobs=1, progress=False)
    rows = _episodes(tmp_path / "out", ("p-trajopt",))
    assert len(rows) == 1 and rows[0]["error"] is None and rows[0]["queries"] == 1


@pytest.mark.slow
def test_methods_on_the_same_problem_share_the_planners_first_plan(tiny, uninterrupted):
    """Common random numbers: before any critique P-BLIND and BLIND search the base costs (R-BLIND
    draws random ones), and the planner's stream depends on the problem alone, so their first
    trajectories are identical."""
    from blind_cli.benchmark.runner import run_episode
    from blind_cli.scenario import load_scenario

    scenario, roadmap = load_scenario(tiny), str(uninterrupted / "roadmap.npz")
    first = {m: run_episode(scenario, roadmap, m, 0, 1, "oracle") for m in ("p-blind", "blind", "blind+")}
    for row in first.values():
        assert row["error"] is None and len(row["query_rows"]) == 1
    plans = [np.asarray(row["query_rows"][0]["waypoints"]) for row in first.values()]
    assert plans[0].shape == (9, 8)
    assert all(np.array_equal(plans[0], p) for p in plans[1:])


def test_the_critic_and_its_options_are_in_the_resume_key_and_the_oracles_key_is_unchanged(scenario):
    from blind_cli.benchmark.config import base_config, digest
    from blind_cli.methods import critic_spec

    plain = digest(base_config(scenario, 10, "oracle"))
    assert critic_spec(scenario, "oracle", None) is None
    assert digest(base_config(scenario, 10, "oracle", critic_spec(scenario, "oracle", None))) == plain
    keys = {
        digest(
            base_config(scenario, 10, "noisy-oracle", critic_spec(scenario, "noisy-oracle", {"flip_probability": p}))
        )
        for p in (0.05, 0.1, 0.2)
    }
    assert len(keys) == 3 and plain not in keys
    # a second look shapes every episode, so it is in the key when on; off, the keys are as before it existed
    looked = scenario.model_copy(update={"critic": scenario.critic.model_copy(update={"second_look": True})})
    assert "second_look" not in base_config(scenario, 10, "oracle")["critic"]
    assert digest(base_config(looked, 10, "oracle")) not in keys | {plain}
