"""Registries: built-ins come through entry points like any third party's; broken and duplicate plugins are reported."""

from importlib.metadata import EntryPoint

import pytest

from blind_cli import registry
from blind_cli.registry import Plugin, PluginError


def test_builtins_register_through_entry_points():
    for kind, names in {"planners": {"trajopt", "ompl"}, "critics": {"oracle", "terminal"},
                        "learners": {"birl", "penalty", "random"}, "robots": {"fetch", "panda"}}.items():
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
