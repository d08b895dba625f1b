"""Plugin registries: one Python entry-point group per kind, scanned lazily and cached.

Built-in planners, critics, learners and robots register through our own ``pyproject.toml``
exactly like a third party's; nothing here knows their names.
"""

from __future__ import annotations

import inspect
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
        raise PluginError(
            f"{plugin.kind[:-1]} {plugin.name!r} ({plugin.value}) fails to import: {type(exc).__name__}: {exc}"
        ) from None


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


def missing_requirements(distribution: str, extras: list[str]) -> list[str]:
    """The requirements of ``distribution``'s ``extras`` that are not installed (``["example-robot-data>=4"]``)."""
    import re
    from importlib.metadata import PackageNotFoundError, distribution as installed

    try:
        requires = installed(distribution).requires or []
    except PackageNotFoundError:
        return []
    missing = []
    for req in requires:
        spec, _, marker = req.partition(";")
        wanted = re.findall(r"""extra\s*==\s*["']([^"']+)["']""", marker)
        if not any(e in wanted for e in extras):
            continue
        if (match := re.match(r"[A-Za-z0-9._-]+", spec.strip())) is None:
            continue  # not a requirement (PEP 508 names start with a letter or digit)
        name = match.group(0)
        try:
            installed(name)
        except PackageNotFoundError:
            missing.append(spec.strip())
    return missing


def status(plugin: Plugin) -> str:
    """ "ok", the requirements its entry point's extras name that are missing, or its import error."""
    extras = list(getattr(plugin.entry_point, "extras", []) or [])
    missing = missing_requirements(plugin.distribution, extras) if extras else []
    if missing:
        return f"needs {', '.join(missing)}: pip install '{plugin.distribution}[{','.join(extras)}]'"
    try:
        plugin.load()
        return "ok"
    except PluginError as exc:
        return str(exc)


# What each kind must provide: (method, the arguments it is called with), as in blind_cli.contracts.
PROTOCOLS: dict[str, tuple[tuple[str, tuple[str, ...], dict[str, None]], ...]] = {
    "planners": (("plan", ("problem", "guidance", "rng"), {"budget": None}),),
    "critics": (("review", ("problem", "trajectory", "guidance"), {}),),
    "learners": (("reset", ("roadmap", "rng"), {}), ("update", ("roadmap", "guidance", "labels"), {})),
}


def check(kind: str, name: str, cls) -> None:
    """Raise :class:`PluginError` unless ``cls`` has the methods of its kind's protocol
    (:mod:`blind_cli.contracts`), callable the way Algorithm 1 calls them."""
    for method, args, keywords in PROTOCOLS.get(kind, ()):
        fn = getattr(cls, method, None)
        call = f"{method}({', '.join(args + tuple(keywords))})"
        if not callable(fn):
            raise PluginError(f"{kind[:-1]} {name!r} ({_where(cls)}) has no method {call}")
        try:
            inspect.signature(fn).bind(None, *args, **keywords)  # None: self
        except TypeError as exc:
            raise PluginError(
                f"{kind[:-1]} {name!r} ({_where(cls)}): {method} cannot be called as {call}: {exc}"
            ) from None
        except ValueError:  # no signature (a builtin): trust it
            pass


def _where(cls) -> str:
    return f"{getattr(cls, '__module__', '?')}:{getattr(cls, '__qualname__', cls)}"


def create(kind: str, name: str, options=None):
    """The plugin ``name`` of ``kind`` built from its validated ``Options`` instance (None: a
    plugin without options), after checking it against its protocol (:func:`check`).

    Validating a scenario section's options is the scenario's job
    (:func:`blind_cli.methods.build_plugin` does both).
    """
    if not isinstance(name, str):
        raise TypeError(
            "registry.create(kind, name, options) takes a plugin name and its Options; "
            "build from a scenario section with blind_cli.methods.build_plugin(scenario, kind, section)"
        )
    cls = get(kind, name)
    check(kind, name, cls)
    return cls(options) if options is not None else cls()
