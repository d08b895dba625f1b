"""numba's compiled kernels are cached per exact set of kernel sources (blind_cli/cache.py): a
change to any kernel file, callee or caller, gives an empty cache, never a stale caller."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from blind_cli.cache import KERNEL_MODULES, kernel_cache_dir

PACKAGE = Path(__file__).resolve().parents[1] / "blind_cli"


def test_every_cached_kernel_module_is_hashed():
    cached = {
        str(p.relative_to(PACKAGE))
        for p in PACKAGE.rglob("*.py")
        if "from numba import" in p.read_text() and "cache=True" in p.read_text()
    }
    assert cached == set(KERNEL_MODULES)


def test_a_change_in_a_callee_file_is_another_cache(tmp_path):
    copy = tmp_path / "blind_cli"
    for name in KERNEL_MODULES:
        (copy / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(PACKAGE / name, copy / name)
    before = kernel_cache_dir(copy)
    assert before == kernel_cache_dir(copy)  # deterministic
    with open(copy / "box_distance.py", "a") as f:
        f.write("\n# a callee edited\n")
    assert kernel_cache_dir(copy) != before


def test_kernels_compile_into_the_blind_cache(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["BLIND_CACHE"] = str(tmp_path)
    code = (
        "import os, numpy as np; from blind_cli.box_distance import box_sd_values; "
        "print(box_sd_values(np.zeros((2, 3)), np.ones(3))); print(os.environ['NUMBA_CACHE_DIR'])"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    directory = Path(out.stdout.strip().splitlines()[-1])
    assert directory.parent == tmp_path / "numba"
    assert any(directory.rglob("*.nbi")), "no compiled kernel was cached there"
