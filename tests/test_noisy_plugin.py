"""The out-of-tree critic plugin ``blind-noisy-critic`` (plugins/): found, built, seeded, honest rate.

Needs ``pip install -e plugins/blind-noisy-critic``.
"""

import ast
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import blind_cli.cli  # noqa: F401  attaches every command
from blind_cli import registry
from blind_cli.app import app
from blind_cli.critics.oracle import Oracle
from blind_cli.methods import build_plugin
from blind_cli.scenario import CriticSection
from blind_cli.world.problems import load_robot, sample_problem

noisy = pytest.importorskip("blind_noisy_critic", reason="pip install -e plugins/blind-noisy-critic")
PLUGIN = Path(__file__).resolve().parents[1] / "plugins" / "blind-noisy-critic"


@pytest.fixture(scope="module")
def problem(scenario):
    return sample_problem(scenario, load_robot(scenario), 0)


COARSE = {"max_joint_step": 0.05, "max_point_step": 0.03}  # the rate, not the geometry, is tested here


def build(scenario, **options):
    return build_plugin(scenario, "critics", CriticSection(name="noisy-oracle", options=COARSE | options))


def test_blind_plugins_lists_the_noisy_oracle():
    result = CliRunner().invoke(app, ["plugins"], terminal_width=200)
    assert result.exit_code == 0, result.output
    line = next(row for row in result.output.splitlines() if "noisy-oracle" in row)
    assert "blind_noisy_critic:" in line and "blind-noisy-critic" in line and "ok" in line
    assert registry.get("critics", "noisy-oracle") is noisy.NoisyOracle


def test_options_are_validated_like_a_builtin(scenario):
    from blind_cli.scenario import ScenarioError

    critic = build(scenario, flip_probability=0.3, seed=4, max_point_step=0.02)
    assert critic.options.flip_probability == 0.3 and critic.oracle.options.max_point_step == 0.02
    with pytest.raises(ScenarioError, match="critic.options.flip_probability"):
        build(scenario, flip_probability=1.5)
    with pytest.raises(ScenarioError, match="critic.options.colour"):
        build(scenario, colour="red")


def test_flip_rate_matches_the_probability():
    rng = np.random.default_rng(0)
    labels = rng.random(100_000) < 0.7
    for p in (0.0, 0.1, 0.35, 1.0):
        flipped = noisy.flip_labels(labels, p, np.random.default_rng(1))
        rate = np.mean(flipped != labels)
        assert abs(rate - p) < 4 * np.sqrt(p * (1 - p) / len(labels)) + 1e-12


def test_reviews_flip_the_oracles_labels_at_the_rate_seeded(scenario, problem):
    Q = np.linspace(problem.start, problem.goal, 21)
    truth = Oracle(Oracle.Options(**COARSE)).review(problem, Q, None)
    assert not truth.segment_labels.all() and truth.segment_labels.any()
    p, n = 0.2, 12
    a, b, c = (
        build(scenario, flip_probability=p, seed=5),
        build(scenario, flip_probability=p, seed=5),
        build(scenario, flip_probability=p, seed=6),
    )
    runs = [[critic.review(problem, Q, None) for _ in range(k)] for critic, k in ((a, n), (b, n), (c, 3))]
    labels = [np.array([r.segment_labels for r in run]) for run in runs]
    assert np.array_equal(labels[0], labels[1])  # same seed, same person
    assert not np.array_equal(labels[0][:3], labels[2])
    flips = np.mean(labels[0] != truth.segment_labels)
    assert abs(flips - p) < 4 * np.sqrt(p * (1 - p) / labels[0].size)
    for r in runs[0]:  # acceptance follows the flipped labels; the true clearance is kept
        assert r.accepted == bool(r.segment_labels.all())
        np.testing.assert_array_equal(r.clearance, truth.clearance)


def test_acceptance_follows_the_flipped_labels(scenario, problem):
    Q = np.linspace(problem.start, problem.goal, 21)
    truth = Oracle(Oracle.Options(**COARSE)).review(problem, Q, None)
    honest = build(scenario, flip_probability=0.0).review(problem, Q, None)
    assert honest.accepted == truth.accepted and np.array_equal(honest.segment_labels, truth.segment_labels)
    contrary = build(scenario, flip_probability=1.0).review(problem, Q, None)
    np.testing.assert_array_equal(contrary.segment_labels, ~truth.segment_labels)
    safe = np.stack([problem.start, problem.start])
    assert Oracle(Oracle.Options()).review(problem, safe, None).accepted
    assert not build(scenario, flip_probability=1.0).review(problem, safe, None).accepted


def test_plugin_uses_only_the_public_api():
    """No underscore name of blind_cli is imported or reached into by the plugin."""
    for path in (PLUGIN / "blind_noisy_critic").rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("blind_cli"):
                assert not any(part.startswith("_") for part in node.module.split(".")), node.module
                assert not any(alias.name.startswith("_") for alias in node.names), path
            if isinstance(node, ast.Import):
                assert not any(a.name.startswith("blind_cli") and "._" in a.name for a in node.names)
            if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
                raise AssertionError(f"{path.name}: private attribute {node.attr}")
    pyproject = (PLUGIN / "pyproject.toml").read_text()
    assert '[project.entry-points."blind.critics"]' in pyproject
    for name in ("noisy-oracle", "psychometric-oracle", "first-bad-oracle"):
        assert name in pyproject and registry.get("critics", name) is not None


def four_edge_guidance(problem):
    """A guidance of four edges over 20 segments (the critics read only its timesteps)."""
    from blind_cli.contracts import Guidance

    tau = np.array([0, 5, 10, 15, 20])
    return Guidance(np.arange(5), np.arange(4), tau, np.repeat(np.eye(4)[None], 5, 0), np.zeros((5, problem.robot.dof)))


def test_flips_are_per_label_the_person_gives(scenario, problem):
    """With guidance she labels guidance edges: each is flipped with p, not each of its segments."""
    from blind_cli.contracts import LabelUnits

    Q = np.linspace(problem.start, problem.goal, 21)
    gd = four_edge_guidance(problem)
    units = LabelUnits.of(20, gd)
    truth = units.labels(Oracle(Oracle.Options(**COARSE)).review(problem, Q, gd).segment_labels)
    critic = build(scenario, flip_probability=0.25, seed=1)
    answers = np.array([units.labels(critic.review(problem, Q, gd).segment_labels) for _ in range(400)])
    assert abs(np.mean(answers != truth) - 0.25) < 4 * np.sqrt(0.25 * 0.75 / answers.size)
    per_segment = build(scenario, flip_probability=0.25, seed=1, per="segment")
    seg = np.array([units.labels(per_segment.review(problem, Q, gd).segment_labels) for _ in range(100)])
    assert np.mean(seg[:, truth]) < 0.5  # a good edge of 5 segments survives with 0.75^5 = 0.24 only


def test_psychometric_errors_grow_near_the_obstacle():
    p = noisy.p_called_bad(np.array([-0.05, -0.01, 0.0, 0.01, 0.02, 0.05, 0.2, np.inf]), width=0.01, lapse=0.01)
    assert p[2] == pytest.approx(0.5)
    assert p[3] == pytest.approx(0.01 + 0.98 / (1 + np.e)) and p[3] > 0.25  # 1 cm clear: called bad 27 %
    assert p[6] == pytest.approx(0.01) and p[7] == pytest.approx(0.01)  # 20 cm: lapses only
    assert np.all(np.diff(p[:7]) < 0)  # the closer, the more often called bad
    assert 1 - p[1] == pytest.approx(p[3])  # symmetric: 1 cm into it is called good as often


def test_psychometric_oracle_draws_at_its_rate_seeded(scenario, problem):
    Q = np.linspace(problem.start, problem.goal, 21)
    o = Oracle(Oracle.Options(**COARSE))
    c = o.clearances(problem, Q)
    margin = np.minimum(c.scene, c.self)
    options = CriticSection(name="psychometric-oracle", options=COARSE | {"width": 0.05, "seed": 3})
    a, b = (build_plugin(scenario, "critics", options) for _ in range(2))
    ra = np.array([a.review(problem, Q, None).segment_labels for _ in range(300)])
    rb = np.array([b.review(problem, Q, None).segment_labels for _ in range(300)])
    assert np.array_equal(ra, rb)
    expected = noisy.p_called_bad(margin, 0.05, 0.01)
    called_bad = np.mean(~ra, axis=0)
    assert np.all(np.abs(called_bad - expected) < 4 * np.sqrt(expected * (1 - expected) / 300) + 0.02)
    r = a.review(problem, Q, None)
    assert r.accepted == bool(r.segment_labels.all()) and r.labelled is None


def test_first_bad_oracle_leaves_the_rest_unlabelled(scenario, problem):
    from blind_cli.contracts import LabelUnits, edge_labelled, edge_labels

    Q = np.linspace(problem.start, problem.goal, 21)
    gd = four_edge_guidance(problem)
    truth = edge_labels(gd, Oracle(Oracle.Options(**COARSE)).review(problem, Q, gd))
    assert not truth.all()
    first = int(np.flatnonzero(~truth)[0])
    critic = build_plugin(scenario, "critics", CriticSection(name="first-bad-oracle", options=COARSE))
    r = critic.review(problem, Q, gd)
    assert not r.accepted
    said = edge_labelled(gd, r)
    np.testing.assert_array_equal(said, np.arange(4) <= first)
    np.testing.assert_array_equal(edge_labels(gd, r)[: first + 1], truth[: first + 1])
    np.testing.assert_array_equal(r.labels().labelled, LabelUnits.of(20, gd).segment_labels(said))
    only = build_plugin(
        scenario, "critics", CriticSection(name="first-bad-oracle", options=COARSE | {"mark_before": False})
    )
    np.testing.assert_array_equal(edge_labelled(gd, only.review(problem, Q, gd)), np.arange(4) == first)
    safe = np.stack([problem.start, problem.start])
    assert critic.review(problem, safe, None).accepted


def test_first_bad_answers():
    good, labelled = noisy.first_bad.first_bad_answers(np.array([True, False, True, False]))
    np.testing.assert_array_equal(good, [True, False, True, True])
    np.testing.assert_array_equal(labelled, [True, True, False, False])
    good, labelled = noisy.first_bad.first_bad_answers(np.array([True, True]))
    assert good.all() and labelled.all()


def test_a_second_look_asks_again_where_an_answer_decides(scenario, problem):
    """With the oracle nothing changes; with flips at p a safe motion of four edges is accepted as
    often as the majority-of-three protocol says (blind_cli/second_look.py), far more than without."""
    from blind_cli.second_look import look_again

    gd = four_edge_guidance(problem)
    safe = np.repeat(problem.start[None], 21, axis=0)
    colliding = np.linspace(problem.start, problem.goal, 21)
    oracle = Oracle(Oracle.Options(**COARSE))
    for Q in (safe, colliding):
        first = oracle.review(problem, Q, gd)
        again, reviews = look_again(oracle, problem, Q, gd, first)
        assert again is first and reviews == 1
    assert not oracle.review(problem, colliding, gd).accepted
    p, n, K = 0.3, 300, 4
    critic = build(scenario, flip_probability=p, seed=2)
    looked = [look_again(critic, problem, safe, gd, critic.review(problem, safe, gd)) for _ in range(n)]
    q = p + (1 - p) * p  # a unit called bad once ends bad: her second look, or the third
    expected = (1 - p * q) ** K * (1 - p * p) ** K
    rate = np.mean([c.accepted for c, _ in looked])
    assert abs(rate - expected) < 4 * np.sqrt(expected * (1 - expected) / n)
    assert expected > (1 - p) ** K + 0.1  # against taking her first answer (0.35 against 0.24)
    assert all(c.accepted == bool(c.segment_labels.all()) and 1 <= r <= 4 for c, r in looked)
