"""What an episode is stored under: a hash of every setting that shapes it (the scenario but its
benchmark bookkeeping, the query cap, the critic, the method's resolved options, the roadmap's
content). Re-running the same command resumes exactly when the hashes are equal."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from blind_cli.benchmark.worker import error_message
from blind_cli.errors import BlindError


def npz_digest(path: Path) -> str:
    """Hash of a roadmap file's CONTENT (every array of the .npz), not of its bytes: a roadmap
    saved twice hashes the same although the archive's timestamps differ."""
    import numpy as np

    h = hashlib.sha256()
    try:
        with np.load(path, allow_pickle=False) as z:
            for name in sorted(z.files):
                a = z[name]
                h.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
                h.update(np.ascontiguousarray(a).tobytes())
    except Exception as exc:
        raise BlindError(f"{path}: cannot read roadmap ({error_message(exc)})") from None
    return h.hexdigest()[:16]


def base_config(scenario, max_queries: int, critic: str, critic_options: dict | None = None) -> dict[str, Any]:
    """Every setting that shapes an episode, except the method and the roadmap. ``critic_options``:
    the critic's resolved options when it is not the scenario's own critic as the scenario sets it
    (hashed then; the scenario's own critic is in the scenario's dump, so existing keys stay)."""
    cfg = scenario.model_dump(mode="json", exclude={"benchmark", "methods", "source", "description"})
    if not cfg["critic"].get("second_look"):  # off: the keys of every store written before it existed
        cfg["critic"].pop("second_look", None)
    cfg["max_queries"] = int(max_queries)
    cfg["critic_name"] = critic
    if critic_options is not None:
        cfg["critic_options"] = critic_options
    return cfg


def digest(value: Any) -> str:
    return hashlib.sha256(json.dumps(value, sort_keys=True).encode()).hexdigest()[:16]


# Plugin options added after stores were written, each with the value at which the method runs as
# it did before the option existed: at that value an option stays out of the key, so those stores
# still resume (a NEW option goes here; a changed default of an old one must change the key).
LATER_OPTIONS: dict[tuple[str, str], Any] = {
    ("learners", "label_noise"): 0.0,
    ("planners", "guidance_tube"): 0.0,
    ("planners", "guidance_tube_swept"): False,
    ("planners", "initialisations"): ["random"],
    ("planners", "min_approx_improve_frac"): 0.0,
    ("planners", "ompl_timeout"): 1.0,
    ("planners", "random_candidates"): 0,
}


def without_later_options(method_spec: dict[str, Any]) -> dict[str, Any]:
    """``method_spec`` (:func:`blind_cli.methods.resolved_options`) without the :data:`LATER_OPTIONS`
    that are at their earlier behaviour's value."""
    out = dict(method_spec)
    for (kind, option), earlier in LATER_OPTIONS.items():
        options = (out.get(kind) or {}).get("options")
        if isinstance(options, dict) and option in options and options[option] == earlier:
            out[kind] = {**out[kind], "options": {k: v for k, v in options.items() if k != option}}
    return out


def config_hash(base: dict[str, Any], method_spec: dict[str, Any], roadmap_digest: str | None) -> str:
    """The key an episode is stored under (with scenario, seed, method): resuming means equal hashes."""
    return digest({"base": base, "method": without_later_options(method_spec), "roadmap": roadmap_digest})
