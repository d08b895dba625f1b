"""``blind compare``: pooled and paired statistics of real benchmark stores, checked against an
independent computation straight from the SQLite rows; the formulas against textbook values."""

from __future__ import annotations

import itertools
import json
import math
import sqlite3
import statistics
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy import stats as scipy_stats
from typer.testing import CliRunner

from blind_cli.app import app
from blind_cli.benchmark.statistics import mcnemar_exact, mean_se, paired_queries, paired_success, proportion_se
from blind_cli.scenario import BUNDLED

runner = CliRunner()
METHODS = ["p-trajopt", "p-blind", "blind"]


def _tiny() -> dict:
    """fetch_box made small (the settings test_benchmark's tiny_box uses, so the roadmap cache is
    shared), with three methods and up to 3 queries so that the methods differ."""
    data = yaml.safe_load((BUNDLED / "fetch_box.yaml").read_text())
    data["name"] = "tiny_box"
    data["sensor"] = {**data.get("sensor", {}), "width": 64, "height": 48}
    data["roadmap"] = {**data.get("roadmap", {}), "demos": 3, "keyposes": 5, "demo_timeout": 1.0}
    data["planner"] = {**data.get("planner", {}), "waypoints": 9, "options": {"restarts": 0, "max_iterations": 15}}
    data["benchmark"] = {"problems": 3, "max_queries": 3, "methods": METHODS}
    return data


def _invoke(*args: str):
    result = runner.invoke(app, list(args), terminal_width=200, env={"COLUMNS": "200"})
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result


@pytest.fixture(scope="module")
def stores(tmp_path_factory) -> tuple[Path, Path]:
    """Two real benchmark directories: test problems 0-2, and 2-3 on the same roadmap (problem 2 in both)."""
    root = tmp_path_factory.mktemp("compare")
    scenario = root / "tiny_box.yaml"
    scenario.write_text(yaml.safe_dump(_tiny(), sort_keys=False))
    first, second = root / "first", root / "second"
    result = _invoke("benchmark", str(scenario), "-m", ",".join(METHODS), "--jobs", "2", "-o", str(first))
    assert result.exit_code == 0, result.output
    result = _invoke(
        "benchmark",
        str(scenario),
        "-m",
        ",".join(METHODS),
        "--seed",
        "2",
        "--problems",
        "2",
        "--jobs",
        "2",
        "--roadmap",
        str(first / "roadmap.npz"),
        "-o",
        str(second),
    )
    assert result.exit_code == 0, result.output
    return first, second


def _rows(*directories: Path) -> dict[tuple[str, int], tuple[bool, float]]:
    """(method, seed) -> (success, queries with a failure at the cap), read with plain SQL, first seen kept."""
    out: dict[tuple[str, int], tuple[bool, float]] = {}
    for d in directories:
        with sqlite3.connect(d / "results.sqlite") as conn:
            for method, seed, success, queries, cap in conn.execute(
                "SELECT method, seed, success, queries, max_queries FROM episodes WHERE error IS NULL ORDER BY id"
            ):
                out.setdefault((method, seed), (bool(success), float(queries if success else cap)))
    return out


@pytest.mark.slow
def test_compare_pools_real_stores_and_agrees_with_an_independent_computation(stores):
    first, second = stores
    result = _invoke("compare", str(first), str(second), "--methods", ",".join(METHODS), "--json")
    assert result.exit_code == 0, result.output
    got = json.loads(result.output)
    rows = _rows(first, second)
    seeds = sorted({s for _, s in rows})
    assert len(seeds) == 4  # problems 0-3, problem 2 counted once
    assert "3 episodes found in more than one directory were counted once" in got["notes"]
    assert not any("differed" in n for n in got["notes"])  # the same problem gave the same episode twice

    for m in METHODS:
        success = [rows[(m, s)][0] for s in seeds]
        queries = [rows[(m, s)][1] for s in seeds]
        mine = got["methods"][m]
        p = sum(success) / len(success)
        assert mine["n"] == 4 and mine["errors"] == 0
        assert mine["success"]["mean"] == pytest.approx(p)
        assert mine["success"]["se"] == pytest.approx(math.sqrt(p * (1 - p) / 4))
        assert mine["queries"]["mean"] == pytest.approx(statistics.fmean(queries))
        assert mine["queries"]["se"] == pytest.approx(statistics.stdev(queries) / 2)

    assert [(p["a"], p["b"]) for p in got["pairs"]] == list(itertools.combinations(METHODS, 2))
    for pair in got["pairs"]:
        a, b = pair["a"], pair["b"]
        dq = [rows[(a, s)][1] - rows[(b, s)][1] for s in seeds]
        ds = [rows[(a, s)][0] - rows[(b, s)][0] for s in seeds]
        assert pair["n"] == 4
        assert pair["queries"]["diff"]["mean"] == pytest.approx(statistics.fmean(dq))
        assert pair["queries"]["diff"]["se"] == pytest.approx(statistics.stdev(dq) / 2)
        if statistics.stdev(dq) > 0:
            t = statistics.fmean(dq) / (statistics.stdev(dq) / 2)
            assert pair["queries"]["t"] == pytest.approx(t)
            assert pair["queries"]["t_p"] == pytest.approx(2 * scipy_stats.t.sf(abs(t), df=3))
        else:
            assert pair["queries"]["t"] is None
        assert pair["success"]["diff"]["mean"] == pytest.approx(statistics.fmean(ds))
        b_only, c_only = ds.count(1), ds.count(-1)
        assert (pair["success"]["only_a"], pair["success"]["only_b"]) == (b_only, c_only)
        if b_only + c_only:
            k = min(b_only, c_only)
            exact = min(1.0, 2 * sum(math.comb(b_only + c_only, i) for i in range(k + 1)) / 2 ** (b_only + c_only))
            assert pair["success"]["mcnemar_p"] == pytest.approx(exact)
        else:
            assert pair["success"]["mcnemar_p"] is None

    # the tables name every method and pair; a subset keeps the given order
    table = _invoke("compare", str(first), str(second))
    assert table.exit_code == 0, table.output
    for m in METHODS:
        assert m in table.output
    assert "p-trajopt − p-blind" in table.output and "McNemar" in table.output
    sub = json.loads(_invoke("compare", str(second), "-m", "blind,p-trajopt", "--json").output)
    assert list(sub["methods"]) == ["blind", "p-trajopt"] and sub["methods"]["blind"]["n"] == 2
    assert [(p["a"], p["b"]) for p in sub["pairs"]] == [("blind", "p-trajopt")]


def _cli(*args: str):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "blind_cli.cli", *args], capture_output=True, text=True)


@pytest.mark.slow
def test_an_unknown_method_is_one_line_and_exit_2(stores):
    result = _cli("compare", str(stores[0]), "-m", "blind,nope")
    assert result.returncode == 2 and result.stderr.count("\n") == 1
    assert "no episodes of nope" in result.stderr and "p-trajopt, p-blind, blind" in result.stderr


def test_bad_directories_are_one_line_and_exit_2(tmp_path):
    missing = _cli("compare", str(tmp_path / "nowhere"))
    assert missing.returncode == 2 and missing.stderr.count("\n") == 1 and "no such directory" in missing.stderr
    empty = _cli("compare", str(tmp_path))
    assert empty.returncode == 2 and "results.sqlite" in empty.stderr and "Traceback" not in empty.stderr


def test_mean_and_proportion_standard_errors():
    e = mean_se([2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0])  # s = 2.138 (the sample std of this classic set)
    assert (e.mean, e.n) == (5.0, 8)
    assert e.se == pytest.approx(math.sqrt(32 / 7) / math.sqrt(8))
    assert mean_se([3.0]).se == 0.0 and mean_se([]).mean is None
    p = proportion_se([True] * 279 + [False] * 21)  # 0.93 of 300: README's ± 0.015
    assert p.mean == pytest.approx(0.93) and p.se == pytest.approx(0.01473, abs=1e-5)


def test_paired_t_test_by_hand():
    a, b = [3, 5, 2, 10, 10], [2, 2, 2, 4, 10]  # d = 1, 3, 0, 6, 0: mean 2, s_d = sqrt(26/4)
    r = paired_queries(a, b)
    s_d = math.sqrt(26 / 4)
    assert r.diff.mean == 2 and r.diff.se == pytest.approx(s_d / math.sqrt(5))
    assert r.t == pytest.approx(2 / (s_d / math.sqrt(5)))
    assert r.t_p == pytest.approx(2 * scipy_stats.t.sf(r.t, df=4))
    assert r.nonzero == 3
    same = paired_queries([4, 4, 4], [4, 4, 4])
    assert same.t is None and same.wilcoxon_p is None and same.diff.mean == 0


def test_wilcoxon_exact_matches_enumeration_of_signs():
    d = np.array([1.5, -0.5, 3.0, 2.0, -4.5, 6.0, 2.5, 0.0])  # distinct |d|, one zero (dropped)
    nz = d[d != 0]
    ranks = scipy_stats.rankdata(np.abs(nz))
    observed = min(ranks[nz > 0].sum(), ranks[nz < 0].sum())
    count = 0
    for signs in itertools.product([1, -1], repeat=len(nz)):
        plus = sum(r for r, s in zip(ranks, signs) if s > 0)
        count += min(plus, ranks.sum() - plus) <= observed
    r = paired_queries(d, np.zeros_like(d))
    assert r.wilcoxon_p == pytest.approx(count / 2 ** len(nz))


def test_mcnemar_exact_and_paired_success():
    assert mcnemar_exact(1, 7) == pytest.approx(18 / 256)  # 2 * (C(8,0) + C(8,1)) / 2^8
    assert mcnemar_exact(4, 4) == pytest.approx(1.0)
    assert mcnemar_exact(0, 0) is None
    a = [True, True, False, True, False, True]
    b = [True, False, False, False, True, True]
    r = paired_success(a, b)  # d = 0, 1, 0, 1, -1, 0
    assert (r.only_a, r.only_b) == (2, 1)
    assert r.diff.mean == pytest.approx(1 / 6)
    assert r.diff.se == pytest.approx(statistics.stdev([0, 1, 0, 1, -1, 0]) / math.sqrt(6))
    assert r.mcnemar_p == pytest.approx(1.0)
    with pytest.raises(ValueError):
        paired_success([True], [True, False])
