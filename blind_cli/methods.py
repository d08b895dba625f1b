"""The methods of Table I, built from a scenario: planner, optional learner, whether a roadmap guides."""

from __future__ import annotations

from dataclasses import dataclass

from blind_cli import registry
from blind_cli.contracts import Learner, Planner
from blind_cli.errors import BlindError
from blind_cli.scenario import (
    MethodSpec,
    PluginSection,
    Scenario,
    critic_section,
    method_sections,
    validate_plugin_options,
)


@dataclass
class Method:
    name: str
    spec: MethodSpec
    planner: Planner  # registry.create checked it against the protocol
    learner: Learner | None

    @property
    def uses_roadmap(self) -> bool:
        return self.spec.roadmap


def build_method(scenario: Scenario, name: str) -> Method:
    """The planner and learner plugins of method ``name`` (``scenario.methods``)."""
    if name not in scenario.methods:
        raise BlindError(f"no method named {name!r}; available: {', '.join(scenario.methods)}")
    planner_section, learner_section = method_sections(scenario, name)
    planner = build_plugin(scenario, "planners", planner_section)
    learner = None if learner_section is None else build_plugin(scenario, "learners", learner_section)
    return Method(name, scenario.methods[name], planner, learner)


def resolved_options(scenario: Scenario, name: str) -> dict:
    """Method ``name`` with every plugin option as the plugin will run it, its defaults included:
    a changed default is a changed method (the benchmark's resume key hashes this)."""
    out = {"method": scenario.methods[name].model_dump(mode="json")}
    for kind, section in zip(("planners", "learners"), method_sections(scenario, name)):
        if section is not None:
            options = validate_plugin_options(scenario, kind, section)
            out[kind] = {"name": section.name, "options": None if options is None else options.model_dump(mode="json")}
    return out


def build_critic(scenario: Scenario, name: str | None = None, options: dict | None = None):
    """The critic plugin ``name`` (default: the scenario's)."""
    return build_plugin(scenario, "critics", critic_section(scenario, name, options))


def critic_spec(scenario: Scenario, name: str, options: dict | None = None) -> dict | None:
    """The resolved options of critic ``name`` with ``options`` laid over the scenario's, when that
    is not the scenario's own critic as the scenario sets it (None then): what a benchmark hashes."""
    if name == scenario.critic.name and not options:
        return None
    resolved = validate_plugin_options(scenario, "critics", critic_section(scenario, name, options))
    return {"name": name, "options": None if resolved is None else resolved.model_dump(mode="json")}


def build_plugin(scenario: Scenario, kind: str, section: PluginSection):
    """The plugin a scenario section names, from its options validated against the plugin's
    ``Options`` (errors name the scenario file and field) and checked against its protocol."""
    return registry.create(kind, section.name, validate_plugin_options(scenario, kind, section))


def needs_person(name: str) -> bool:
    """Is critic ``name`` a person (a class with ``person = True``: terminal, web)? Such a critic
    is never run unattended: not in a benchmark, not to vet hundreds of demonstrations."""
    return bool(getattr(registry.get("critics", name), "person", False))


def automatic_critic_section(scenario: Scenario):
    """The critic that judges without a person: the scenario's, or the oracle (with the scenario's
    safety margin) when the scenario's critic is a person. It vets demonstrations (roadmap.vet)."""
    if needs_person(scenario.critic.name):
        return critic_section(scenario, "oracle")
    return scenario.critic


def build_automatic_critic(scenario: Scenario):
    return build_plugin(scenario, "critics", automatic_critic_section(scenario))


def expand_methods(scenario: Scenario, methods: str) -> list[str]:
    """``all`` or a comma-separated list, checked against the scenario's methods."""
    names = (
        list(scenario.benchmark.methods)
        if methods.strip() == "all"
        else [m.strip() for m in methods.split(",") if m.strip()]
    )
    unknown = [m for m in names if m not in scenario.methods]
    if unknown:
        raise BlindError(
            f"--methods: unknown method(s) {', '.join(unknown)}; available: all, {', '.join(scenario.methods)}"
        )
    return names
