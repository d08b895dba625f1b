"""Named presets: the settings a scenario starts from before its own (``preset:`` in the file,
``--preset`` on the command line).

``blind`` (the default) is nothing but the class defaults: the configuration measured best on
fetch_box and kept on every variant of the task it was not tuned for (docs/experiments.md) —
80 demonstrations vetted by the critic and registered to the sensed box, 12 start/goal edges,
TrajOpt initialised along a two-way IK chain, BIRL with a reward bound of 0.1 on a 0.02 grid and
the bad edges no linear reward honours raised by P-BLIND's cost.

``paper`` is the protocol of the paper as this project first implemented it: 10 demonstrations
kept as planned (colliding ones too), not registered, 4 start/goal edges, TrajOpt initialised by
IK along the start-goal line, BIRL with a bound of 1 on a 0.2 grid and nothing raised. Its
Table I is in README.

A preset only fills what the scenario leaves out: a value written in the file (or given as a
method's ``learner_options``) wins. Plugin options are laid under a section's own options by
plugin name, so ``paper``'s BIRL values reach every method whose learner is ``birl``.
"""

from __future__ import annotations

from typing import Any

PRESETS: dict[str, dict[str, Any]] = {
    "blind": {},
    "paper": {
        "roadmap": {"demos": 10, "vet": False, "vet_slots": 400, "register_demos": False, "connect_k": 4},
        "planners": {"trajopt": {"init_ik": "line"}},
        "learners": {"birl": {"bound": 1.0, "step": 0.2, "contradicted_cost": 0.0}},
    },
}
DEFAULT_PRESET = "blind"


def section_defaults(preset: str, part: str) -> dict[str, Any]:
    """What ``preset`` sets in a core section (``roadmap``)."""
    return dict(PRESETS[preset].get(part, {}))


def plugin_defaults(preset: str, kind: str, name: str) -> dict[str, Any]:
    """What ``preset`` sets in the options of plugin ``name`` of ``kind`` (``planners``, ``learners``)."""
    return dict(PRESETS[preset].get(kind, {}).get(name, {}))
