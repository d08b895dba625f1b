"""Plugin registries: one Python entry-point group per kind, scanned lazily and cached.

Built-in planners, critics, learners and robots register through our own ``pyproject.toml``
exactly like a third party's; nothing here knows their names.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from importlib.metadata import EntryPoint, entry_points

from blind_cli.errors import BlindError

KINDS = ("planners", "critics", "learners", "robots")


class PluginError(BlindError):
    """An unknown, duplicate or broken plugin."""


@dataclass(frozen=True)
class Plugin:
    kind: str
    name: str
    value: str  # "module:attr"
    distribution: str
    entry_point: EntryPoint

    def load(self):
        return _load(self)


def _group(kind: str) -> str:
    if kind not in KINDS:
        raise PluginError(f"unknown plugin kind {kind!r}; kinds are {', '.join(KINDS)}")
    return f"blind.{kind}"


@cache
def scan(kind: str) -> dict[str, list[Plugin]]:
    """Every entry point of a kind by name (a list: two distributions may claim one name)."""
    found: dict[str, list[Plugin]] = {}
    for ep in entry_points(group=_group(kind)):
        dist = ep.dist.name if ep.dist is not None else "?"
        plugin = Plugin(kind, ep.name, ep.value, dist, ep)
        same = found.setdefault(ep.name, [])
        if all(p.value != plugin.value for p in same):  # an editable install can list a dist twice
            same.append(plugin)
    return found


@cache
def _load(plugin: Plugin):
    try:
        return plugin.entry_point.load()
    except Exception as exc:  # a broken plugin is reported, not hidden
        raise PluginError(f"{plugin.kind[:-1]} {plugin.name!r} ({plugin.value}) fails to import: "
                          f"{type(exc).__name__}: {exc}") from None


def get(kind: str, name: str):
    """The loaded object registered as ``name``; an unknown name lists the available ones."""
    plugins = scan(kind)
    if name not in plugins:
        available = ", ".join(sorted(plugins)) or "none"
        raise PluginError(f"no {kind[:-1]} named {name!r}; available: {available}")
    same = plugins[name]
    if len(same) > 1:
        where = ", ".join(f"{p.value} ({p.distribution})" for p in same)
        raise PluginError(f"{kind[:-1]} name {name!r} is registered more than once: {where}")
    return same[0].load()


def status(plugin: Plugin) -> str:
    """"ok", or the import error of a broken plugin."""
    try:
        plugin.load()
        return "ok"
    except PluginError as exc:
        return str(exc)


def create(kind: str, section, scenario):
    """Build the plugin a scenario section names, with its validated ``Options``."""
    from blind_cli.scenario import validate_plugin_options

    cls = get(kind, section.name)
    options = validate_plugin_options(scenario, kind, section)
    return cls(options, scenario) if options is not None else cls(scenario)
