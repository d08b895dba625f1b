"""The roadmaps shipped for the bundled scenarios (blind_cli/roadmaps/, built by tools/bundled_roadmap.py):
a first ``blind solve`` loads one instead of planning its demonstrations; a shipped file is always
the one for its scenario's current settings. (That it equals a fresh build is checked by .ci/run:
``python tools/bundled_roadmap.py --check`` plans every demonstration again.)"""

import io
import sys
from pathlib import Path

import numpy as np
import pytest
from rich.console import Console

from blind_cli import roadmap_cache
from blind_cli.errors import BlindError
from blind_cli.roadmap import Roadmap
from blind_cli.scenario import load_scenario, resolve_scenario, with_demos

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
import bundled_roadmap  # noqa: E402  tools/bundled_roadmap.py


def small_roadmap(metadata: dict) -> Roadmap:
    """Two demonstrations of two keyposes each: a roadmap small enough to write in a test."""
    q = np.zeros((4, 7))
    return Roadmap(
        positions=np.arange(12.0).reshape(4, 3),
        quaternions=np.tile([0.0, 0.0, 0.0, 1.0], (4, 1)),
        t=np.array([0.0, 1.0, 0.0, 1.0]),
        demo=np.array([0, 0, 1, 1]),
        index=np.array([0, 1, 0, 1]),
        configurations=q,
        edges=np.array([[0, 1], [2, 3]]),
        joint_names=[f"j{i}" for i in range(7)],
        metadata=metadata,
    )


def test_a_shipped_roadmap_is_loaded_when_the_cache_has_none(scenario, tmp_path, monkeypatch):
    monkeypatch.setattr(roadmap_cache, "BUNDLED", tmp_path / "shipped")
    monkeypatch.setenv("BLIND_CACHE", str(tmp_path / "cache"))
    (tmp_path / "shipped").mkdir()
    shipped = small_roadmap({"scenario": scenario.name})
    shipped.save(tmp_path / "shipped" / roadmap_cache.roadmap_file_name(scenario))
    out = io.StringIO()
    got = roadmap_cache.cached_roadmap(scenario, robot=None, console=Console(file=out, width=200))
    assert bundled_roadmap.differences(got, shipped) == []
    assert "shipped with blind for these settings" in out.getvalue()
    assert not (tmp_path / "cache").exists()  # read in place, nothing written
    # other demonstration settings have another key: the shipped file is not theirs
    assert roadmap_cache.bundled_roadmap(with_demos(scenario, scenario.roadmap.demos + 1)) is None


def test_the_check_names_what_differs_from_a_fresh_build():
    a, b = small_roadmap({"demos": 2}), small_roadmap({"demos": 2})
    assert bundled_roadmap.differences(a, b) == []
    b.configurations[3, 2] = 1e-12
    b.metadata["demos"] = 3
    assert bundled_roadmap.differences(a, b) == ["configurations", "metadata.demos"]


def test_every_shipped_roadmap_is_for_its_scenario_s_current_settings():
    """A change to a bundled scenario's demonstration settings (roadmap, sensor, seeds, ...) must
    rebuild its shipped roadmap (python tools/bundled_roadmap.py), or the file would never be used."""
    for path in sorted(roadmap_cache.BUNDLED.glob("*.roadmap.npz")):
        name = path.name.split("-")[0]
        assert name in bundled_roadmap.SHIPPED, f"{path}: not a shipped scenario's"
        sc = load_scenario(resolve_scenario(name))
        assert path.name == roadmap_cache.roadmap_file_name(sc), f"{path}: stale; run python tools/bundled_roadmap.py"
        assert Roadmap.load(path).metadata["demos_requested"] == sc.roadmap.demos


def test_a_cache_that_cannot_be_written_is_one_line_before_any_demonstration(scenario, tmp_path, monkeypatch):
    """BLIND_CACHE naming a file used to cost the whole build, then a FileExistsError traceback."""
    (tmp_path / "a-file").write_text("mine")
    monkeypatch.setenv("BLIND_CACHE", str(tmp_path / "a-file"))
    monkeypatch.setattr(roadmap_cache, "BUNDLED", tmp_path / "nothing-shipped")
    with pytest.raises(BlindError, match=r"roadmap cache .*a-file: is a file, expected a directory \(BLIND_CACHE"):
        roadmap_cache.cached_roadmap(with_demos(scenario, 1), robot=None)  # robot=None: it never got to building
