"""Registries: built-ins come through entry points like any third party's; broken and duplicate plugins are reported."""

from importlib.metadata import EntryPoint

import pytest

from blind_cli import registry
from blind_cli.registry import Plugin, PluginError


def test_builtins_register_through_entry_points():
    for kind, names in {
        "planners": {"trajopt", "ompl"},
        "critics": {"oracle", "terminal"},
        "learners": {"birl", "penalty", "random"},
        "robots": {"fetch", "panda"},
    }.items():
        found = registry.scan(kind)
        assert names <= set(found)
        assert all(p[0].distribution == "blind" for n, p in found.items() if n in names)


def test_broken_plugin_is_reported_not_dropped():
    ep = EntryPoint(name="broken", value="blind_cli.no_such_module:Thing", group="blind.critics")
    plugin = Plugin("critics", "broken", ep.value, "thirdparty", ep)
    state = registry.status(plugin)
    assert "fails to import" in state and "ModuleNotFoundError" in state


def test_duplicate_names_are_an_error(monkeypatch):
    ep1 = EntryPoint(name="dup", value="blind_cli.learners.birl:BIRL", group="blind.learners")
    ep2 = EntryPoint(name="dup", value="blind_cli.learners.penalty:Penalty", group="blind.learners")
    fake = {"dup": [Plugin("learners", "dup", ep1.value, "a", ep1), Plugin("learners", "dup", ep2.value, "b", ep2)]}
    monkeypatch.setattr(registry, "scan", lambda kind: fake)
    with pytest.raises(PluginError, match="registered more than once"):
        registry.get("learners", "dup")


def test_unknown_kind():
    with pytest.raises(PluginError, match="unknown plugin kind"):
        registry.scan("widgets")


class NoPlan:
    """A planner plugin that forgot ``plan``."""

    def __init__(self, options=None):
        pass

    def solve(self, problem):
        return None


class OldPlanner(NoPlan):
    """A planner from before the time budget: ``plan(problem, guidance, rng)``."""

    def plan(self, problem, guidance, rng):
        return None


class HalfLearner:
    def reset(self, roadmap, rng):
        return None


real_scan = registry.scan


def test_a_plugin_is_checked_against_its_protocol_at_creation(monkeypatch):
    fakes = {"planners": {"noplan": NoPlan, "old": OldPlanner}, "learners": {"half": HalfLearner}}
    monkeypatch.setattr(
        registry,
        "scan",
        lambda kind: {
            **real_scan(kind),
            **{
                name: [
                    Plugin(
                        kind,
                        name,
                        f"test_registry:{cls.__name__}",
                        "thirdparty",
                        EntryPoint(name=name, value=f"test_registry:{cls.__name__}", group=f"blind.{kind}"),
                    )
                ]
                for name, cls in fakes.get(kind, {}).items()
            },
        },
    )
    with pytest.raises(
        PluginError,
        match=r"planner 'noplan' \(test_registry:NoPlan\) has no method "
        r"plan\(problem, guidance, rng, budget\)",
    ):
        registry.create("planners", "noplan")
    with pytest.raises(PluginError, match="planner 'old'.*plan cannot be called as plan"):
        registry.create("planners", "old")
    with pytest.raises(PluginError, match=r"learner 'half'.*has no method update\(roadmap, guidance, labels\)"):
        registry.create("learners", "half")
    for kind, name in (
        ("planners", "trajopt"),
        ("planners", "ompl"),
        ("critics", "oracle"),
        ("learners", "birl"),
        ("learners", "penalty"),
        ("learners", "random"),
    ):
        registry.check(kind, name, registry.get(kind, name))  # the built-ins pass


def test_a_broken_plugin_is_one_line_and_exit_2_on_the_command_line():
    import subprocess
    import sys
    from pathlib import Path

    code = (
        "import sys\n"
        "from importlib.metadata import EntryPoint\n"
        "from blind_cli import registry\n"
        "real = registry.scan\n"
        "ep = EntryPoint(name='noplan', value='test_registry:NoPlan', group='blind.planners')\n"
        "fake = {'noplan': [registry.Plugin('planners', 'noplan', ep.value, 'thirdparty', ep)]}\n"
        "registry.scan = lambda kind: {**real(kind), **(fake if kind == 'planners' else {})}\n"
        "from blind_cli.cli import main\n"
        "sys.argv = ['blind', 'plan', 'fetch_box', '--planner', 'noplan']\n"
        "main()\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=Path(__file__).parent
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().count("\n") == 0 and "has no method plan(" in proc.stderr, proc.stderr
