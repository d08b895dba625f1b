"""Property: whatever a scenario file holds, ``blind validate`` and then ``blind inspect`` either
succeed or fail with one line per error and exit code 2 — never a traceback, never unbounded
memory (the worker runs under an address-space cap), never unbounded time (a deadline per file).

The files are the bundled fetch_box with one to three settings replaced by values generated from
the JSON schema of the scenario and of its plugins' options: within the bounds, exactly on them,
just past them, of the wrong type, NaN and ±inf, huge and tiny numbers, long lists, odd strings.
The run is derandomised (the same examples every time, so the suite's time is steady); set
BLIND_FUZZ_EXAMPLES to try more, and BLIND_FUZZ_RANDOM=1 for new ones on every run.
"""

from __future__ import annotations

import json
import math
import os
import resource
import select
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings, strategies as st

from blind_cli import registry
from blind_cli.scenario import Scenario, resolve_scenario

ADDRESS_SPACE = 2 * 2**30  # the worker's cap; inspect of fetch_box runs within 0.5 GiB
MEMORY_LIMIT = "768M"  # BLIND_MEMORY_LIMIT in the worker: estimates above it must fail first, as one line
DEADLINE = 90.0  # CPU seconds of the worker for validate + inspect of one file: bounded at any load
WALL_CAP = 10 * DEADLINE  # and wall seconds, whatever the CPU clock says
EXAMPLES = int(os.environ.get("BLIND_FUZZ_EXAMPLES", "15"))  # 25 took 36 s of a 9.5 min suite

BASE = yaml.safe_load(resolve_scenario("fetch_box").read_text())
ROOT = Scenario.model_json_schema()
DEFS = ROOT["$defs"]

# ---------------------------------------------------------------------------- values from a schema node

ODD_NUMBERS = [math.nan, math.inf, -math.inf, 0.0, -0.0, 1e-300, -1e-300, 1e-9, 1e300, -1e300, 1e18, -1.0]
ODD_INTEGERS = [0, -1, 1, 2**31, 2**63, -(2**63), 10**30]
ODD_STRINGS = ["", " ", "../../x", "a" * 300, "nul\x00byte", "ünïcode", "[red]markup[/]", "1e3", "null"]
json_scalars = st.one_of(st.none(), st.booleans(), st.integers(), st.floats(), st.text(max_size=12))
any_json = st.recursive(
    json_scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=3)),
    max_leaves=8,
)


def resolve(node: dict, defs: dict) -> dict:
    while "$ref" in node:
        node = defs[node["$ref"].split("/")[-1]]
    return node


def edges(node: dict, integer: bool) -> list:
    """The bounds of a number node, and the values just past them."""
    out = []
    for key in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
        if key in node:
            b = node[key]
            out += [b, b - 1, b + 1] if integer else [b, math.nextafter(b, -math.inf), math.nextafter(b, math.inf)]
    return out


def values(node: dict, defs: dict, wild: bool = True, depth: int = 0) -> st.SearchStrategy:
    """Values for a schema node. ``wild``: mostly of its type (inside, on and past its bounds, NaN,
    ±inf), sometimes anything; else only values the schema accepts, its bounds included, so that the
    checks after validation (memory estimates, problem sampling, sensing) are reached."""
    node = resolve(node, defs)
    sub = lambda n: values(n, defs, wild, depth + 1)  # noqa: E731
    if "anyOf" in node:
        return st.one_of(*[values(n, defs, wild, depth) for n in node["anyOf"]])
    if "enum" in node:
        typed = st.sampled_from(node["enum"])
        return st.one_of(typed, st.sampled_from(ODD_STRINGS)) if wild else typed
    kind = node.get("type")
    if kind == "number":
        lo = node.get("minimum", node.get("exclusiveMinimum"))
        hi = node.get("maximum", node.get("exclusiveMaximum"))
        inside = st.floats(
            min_value=lo,
            max_value=hi,
            allow_nan=False,
            allow_infinity=False,
            exclude_min="exclusiveMinimum" in node,
            exclude_max="exclusiveMaximum" in node,
        )
        on = [b for b in (node.get("minimum"), node.get("maximum")) if b is not None]
        typed = (
            st.one_of(inside, st.sampled_from(edges(node, False) + ODD_NUMBERS), st.floats())
            if wild
            else st.one_of(inside, *([st.sampled_from(on)] if on else []))
        )
    elif kind == "integer":
        lo = node.get("minimum", node["exclusiveMinimum"] + 1 if "exclusiveMinimum" in node else None)
        hi = node.get("maximum", node["exclusiveMaximum"] - 1 if "exclusiveMaximum" in node else None)
        inside = st.integers(min_value=lo, max_value=hi)
        on = [b for b in (lo, hi) if b is not None]
        typed = (
            st.one_of(
                inside,
                st.sampled_from(edges(node, True) + ODD_INTEGERS),
                st.sampled_from([float(v) for v in edges(node, True)] or [1.0]),
            )
            if wild
            else st.one_of(inside, *([st.sampled_from(on)] if on else []))
        )
    elif kind == "string":
        pattern = [st.from_regex(node["pattern"], fullmatch=True)] if "pattern" in node else []
        typed = (
            st.one_of(st.text(max_size=20), st.sampled_from(ODD_STRINGS), *pattern)
            if wild or not pattern
            else pattern[0]
        )
    elif kind == "boolean":
        typed = st.one_of(st.booleans(), st.sampled_from([0, 1, "yes", "maybe"])) if wild else st.booleans()
    elif kind == "array":
        if "prefixItems" in node:
            items = [sub(n) for n in node["prefixItems"]]
            typed = st.tuples(*items).map(list)
            if wild:
                typed = st.one_of(typed, st.lists(items[0], max_size=len(items) + 2))
        else:
            item = sub(node.get("items", {})) if depth < 3 else json_scalars
            lo, hi = node.get("minItems", 0), node.get("maxItems")
            typed = st.lists(item, min_size=0 if wild else lo, max_size=min(hi if hi is not None else 6, 6))
            if hi is not None and hi < 100:  # the longest list allowed, and (wild) one longer
                typed = st.one_of(typed, st.lists(item, min_size=hi + wild, max_size=hi + wild))
    elif kind == "object" and "properties" in node and depth < 3:
        props = node["properties"]
        required = {k: sub(props[k]) for k in node.get("required", [])}
        optional = {k: sub(v) for k, v in props.items() if k not in required}
        typed = st.fixed_dictionaries(required, optional=optional)
    elif kind == "object" and isinstance(node.get("additionalProperties"), dict) and depth < 3:
        typed = st.dictionaries(st.text(max_size=10), sub(node["additionalProperties"]), max_size=3)
    else:
        typed = any_json
    return st.one_of(typed, typed, typed, any_json) if wild else typed


# ---------------------------------------------------------------------------- where values go


def leaves(node: dict, defs: dict, doc, path: tuple = ()) -> list[tuple[tuple, dict, dict]]:
    """(path, schema node, defs) of every setting, descending into the sections and into the
    bundled file's lists (``scene.objects[2].pose.position``)."""
    node = resolve(node, defs)
    out = [(path, node, defs)] if path else []
    if node.get("type") == "object" and "properties" in node:
        for key, sub in node["properties"].items():
            out += leaves(sub, defs, doc.get(key, {}) if isinstance(doc, dict) else {}, path + (key,))
    elif node.get("type") == "array" and isinstance(doc, list) and "items" in node:
        for i, item in enumerate(doc):
            out += leaves(node["items"], defs, item, path + (i,))
    return out


def plugin_leaves() -> list[tuple[tuple, dict, dict]]:
    """The options of the bundled file's planner, critic and learner, from their Options schemas."""
    out = []
    for section, kind in (("planner", "planners"), ("critic", "critics"), ("learner", "learners")):
        name = BASE.get(section, {}).get("name") or Scenario.model_fields[section].default.name
        schema = registry.get(kind, name).Options.model_json_schema()
        for key, sub in schema.get("properties", {}).items():
            out.append(((section, "options", key), sub, schema.get("$defs", {})))
    return out


LEAVES = leaves(ROOT, DEFS, BASE) + plugin_leaves()


def put(doc, path: tuple, value):
    """``doc`` with ``value`` at ``path`` (sections created when missing)."""
    cur = doc
    for key in path[:-1]:
        nxt = cur[key] if isinstance(cur, list) else cur.get(key)
        if not isinstance(nxt, (dict, list)):
            nxt = {}
            cur[key] = nxt
        cur = nxt
    cur[path[-1]] = value


@st.composite
def scenario_documents(draw):
    doc = json.loads(json.dumps(BASE))
    changed = []
    wild = draw(st.booleans())
    for _ in range(draw(st.integers(1, 3))):
        path, node, defs = draw(st.sampled_from(LEAVES))
        value = draw(values(node, defs, wild))
        put(doc, path, value)
        changed.append((".".join(map(str, path)), value))
    return doc, changed


# ---------------------------------------------------------------------------- the worker under a cap


def worker_cpu_seconds(pid: int) -> float:
    """CPU seconds (user + system) the worker has used, from /proc; wall seconds where there is none.
    A bound in CPU time holds on a loaded machine, where a wall-clock one fails the slow cases."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return time.monotonic()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class Worker:
    def __init__(self):
        self.proc = None

    def start(self):
        def cap():
            resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))

        env = {**os.environ, "BLIND_MEMORY_LIMIT": MEMORY_LIMIT, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
        self.proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).with_name("scenario_fuzz_worker.py"))],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=env,
            preexec_fn=cap,
        )

    def ask(self, path: Path, out: Path) -> dict | None:
        """The worker's answer, or None if it took more than DEADLINE CPU seconds (or WALL_CAP wall
        seconds): the worker is then replaced."""
        if self.proc is None or self.proc.poll() is not None:
            self.start()
        self.proc.stdin.write(json.dumps({"path": str(path), "out": str(out)}) + "\n")
        self.proc.stdin.flush()
        start, cpu0 = time.monotonic(), worker_cpu_seconds(self.proc.pid)
        ready: list = []
        while not ready and time.monotonic() - start < WALL_CAP:
            ready, _, _ = select.select([self.proc.stdout], [], [], 1.0)
            if worker_cpu_seconds(self.proc.pid) - cpu0 > DEADLINE:
                break
        line = self.proc.stdout.readline() if ready else ""
        if not line:
            self.stop()
            return None
        return json.loads(line)

    def stop(self):
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            self.proc = None


@pytest.fixture(scope="module")
def worker():
    w = Worker()
    yield w
    w.stop()


def check_command(name: str, result: dict, path: Path, changed) -> None:
    where = f"{name} of {changed}"
    assert result["traceback"] is None, f"{where}: traceback\n{result['traceback']}"
    assert result["code"] in (0, 2), f"{where}: exit {result['code']}\n{result['stderr']}"
    if result["code"] == 2:
        lines = result["stderr"].strip().splitlines()
        assert lines, f"{where}: exit 2 and nothing said"
        if name == "validate":  # every error on its own line, each naming the file
            assert all(line.startswith(f"{path}: ") for line in lines), f"{where}: {lines}"
        else:
            assert len(lines) == 1 and lines[0].startswith("error: "), f"{where}: {lines}"
    assert "Traceback" not in result["stderr"], f"{where}: {result['stderr']}"


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=not os.environ.get("BLIND_FUZZ_RANDOM"),
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture],
)
@given(case=scenario_documents())
def test_any_scenario_file_validates_and_inspects_or_fails_in_one_line(case, worker, tmp_path_factory):
    doc, changed = case
    folder = tmp_path_factory.mktemp("fuzz")
    path = folder / "case.yaml"
    path.write_text(yaml.safe_dump(doc, allow_unicode=True))
    answer = worker.ask(path, folder / "inspect")
    assert answer is not None, f"{changed}: validate + inspect took longer than {DEADLINE} s of CPU"
    check_command("validate", answer["validate"], path, changed)
    event(f"validate exit {answer['validate']['code']}")
    if "inspect" in answer:
        check_command("inspect", answer["inspect"], path, changed)
        event(f"inspect exit {answer['inspect']['code']}")
