"""docs/adding-a-variant.md works as written: its sensor recipe's code blocks, written into a
copy of the package, give a new FMU that validates, swaps into T3 in one line and flies, and
arm 1 then reads the linear sensor's strain through the lag the recipe describes."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "adding-a-variant.md"


def _sensor_blocks() -> list[tuple[str, str]]:
    text = DOC.read_text()
    sec = text[text.index("## A new sensor model"):text.index("## A new rotor effect")]
    blocks = re.findall(r"```python\n# (.*?)\n(.*?)```", sec, re.S)
    assert [b[0].split(":")[0] for b in blocks] == ["file", "file", "in", "run"], blocks
    return blocks


def _package_copy(dest: Path) -> Path:
    """The installed layout: flexfmu with its wrappers and shipped systems inside."""
    pkg = dest / "flexfmu"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(ROOT / "src" / "flexfmu", pkg, ignore=ignore)
    shutil.copytree(ROOT / "fmus", pkg / "fmu" / "wrappers", ignore=ignore)
    shutil.copytree(ROOT / "orchestration" / "systems", pkg / "cosim" / "systems", ignore=ignore)
    return pkg


def _follow_recipe(pkg: Path, blocks) -> str:
    """Write the recipe's files into the copy, apply its one-line registration; the run block."""
    run = None
    for head, code in blocks:
        kind, _, where = head.partition(":")
        where = where.strip()
        if kind == "file":
            rel = Path(where)
            target = (pkg / rel.relative_to("src/flexfmu") if rel.parts[0] == "src"
                      else pkg / "fmu" / "wrappers" / rel.relative_to("fmus"))
            assert not target.exists(), f"the recipe overwrites {where}"
            target.write_text(code)
        elif kind == "in":
            path, table = where.split()
            build = pkg / Path(path).relative_to("src/flexfmu")
            src = build.read_text()
            assert f"{table} = {{\n" in src
            build.write_text(src.replace(f"{table} = {{\n", f"{table} = {{\n{code}", 1))
        else:
            run = code
    return run


@pytest.mark.slow
def test_the_sensor_recipe_builds_swaps_and_flies(tmp_path):
    blocks = _sensor_blocks()
    pkg = _package_copy(tmp_path / "site")
    run = _follow_recipe(pkg, blocks)
    check = run + (
        "\nimport numpy as np\n"
        "from fmpy.validation import validate_fmu\n"
        "from flexfmu.fmu.build import build_one\n"
        "problems = validate_fmu(str(build_one('StrainSensorLag')))\n"
        "assert not problems, problems\n"
        "s0 = flexfmu.load_system('traj3')\n"
        "s0.stop = 2.0\n"
        "r0 = flexfmu.simulate(s0)\n"
        "np.savez('out.npz', t=r.time, lag1=r['strain1'], lag2=r['strain2'], lin1=r0['strain1'],\n"
        "         lin2=r0['strain2'], v1=r['v1'], v1_lin=r0['v1'])\n")
    (tmp_path / "run.py").write_text(check)
    env = {**os.environ, "PYTHONPATH": str(pkg.parent), "FLEXFMU_CACHE": str(tmp_path / "cache"),
           "MPLBACKEND": "Agg"}
    p = subprocess.run([sys.executable, "run.py"], cwd=tmp_path, env=env, capture_output=True,
                       text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    assert re.search(r"strain1 [-\d.e+]+ \(lagged\), strain2 [-\d.e+]+ \(linear\)", p.stdout)
    # the copy was used, not the checkout (the checkout has no StrainSensorLag)
    assert (tmp_path / "cache").is_dir() and list((tmp_path / "cache").rglob("StrainSensorLag.fmu"))
    d = np.load(tmp_path / "out.npz")
    h = float(d["t"][1] - d["t"][0])
    a = np.exp(-h / 0.05)
    # the exact discrete first-order lag of the linear sensor's strain, written here
    y = np.empty_like(d["lin1"])
    y[0] = d["lin1"][0]
    for k in range(1, y.size):
        y[k] = a * y[k - 1] + (1 - a) * d["lin1"][k]
    span = np.ptp(d["lin1"])
    assert np.max(np.abs(d["lag1"] - y)) < 1e-9 * span
    # the lag is visible (T3's manoeuvre, 50 ms) and arm 2, not swapped, is unchanged
    assert np.max(np.abs(d["lag1"] - d["lin1"])) > 0.01 * span
    np.testing.assert_array_equal(d["lag2"], d["lin2"])
    assert np.max(np.abs(d["v1"] - d["v1_lin"])) > 0
