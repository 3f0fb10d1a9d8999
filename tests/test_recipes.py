"""docs/adding-a-variant.md works as written, for the rotor effect and the diagnosis candidate
(the sensor recipe: tests/test_adding_a_variant.py). Each test copies the package, applies the
recipe's code blocks to the copy exactly as the page shows them, and runs what the recipe runs
in a child Python that imports the copy; the checks are written here, independently of the
code the recipe adds (closed forms, the unswapped flight, the snapshot of the FMUs' variables).

The head line of a block says what to do with it:
``# file: PATH`` (a new file), ``# in: PATH NAME`` (lines added at the top of the table
``NAME = {`` or tuple ``NAME = (``), ``# after: PATH: TEXT`` (lines added after the one line
holding TEXT), ``# replace: PATH: TEXT`` (the one line holding TEXT replaced), ``# end: PATH``
(appended to the module), ``# run`` (the script the recipe runs)."""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from test_adding_a_variant import (
    _package_copy,  # the installed layout, as the sensor recipe's test
)

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "adding-a-variant.md"
SNAPSHOT = ROOT / "tests" / "data" / "fmi2_model_descriptions_before.json"


def _blocks(section: str, next_section: str | None) -> list[tuple[str, str]]:
    text = DOC.read_text()
    sec = text[text.index(section):text.index(next_section) if next_section else len(text)]
    return re.findall(r"```python\n# (.*?)\n(.*?)```", sec, re.S)


def _target(pkg: Path, where: str) -> Path:
    rel = Path(where)
    return pkg / rel.relative_to("src/flexfmu") if rel.parts[0] == "src" \
        else pkg / "fmu" / "wrappers" / rel.relative_to("fmus")


def _one_line(src: str, text: str, where: str) -> int:
    lines = [i for i, line in enumerate(src.splitlines(keepends=True)) if text in line]
    assert len(lines) == 1, f"the recipe's anchor {text!r} is on {len(lines)} lines of {where}"
    return lines[0]


def _follow(pkg: Path, blocks) -> str:
    """Apply the recipe's blocks to the copy; returns its run block."""
    run = None
    for head, code in blocks:
        kind, _, rest = head.partition(":")
        kind, rest = kind.strip(), rest.strip()
        if kind == "run":
            run = code
            continue
        where, _, text = rest.partition(": ")
        if kind == "in":
            where, text = rest.split()
        target = _target(pkg, where.strip())
        if kind == "file":
            assert not target.exists(), f"the recipe overwrites {where}"
            target.write_text(code)
            continue
        src = target.read_text()
        if kind == "in":
            m = list(re.finditer(rf"^{re.escape(text)}(: [\w.\[\], ]+)? = [{{(]\n", src, re.M))
            assert len(m) == 1, f"{where} has no table {text}"
            src = src[:m[0].end()] + code + src[m[0].end():]
        elif kind in ("after", "replace"):
            lines = src.splitlines(keepends=True)
            i = _one_line(src, text, where)
            lines[i:i + 1] = [lines[i], code] if kind == "after" else [code]
            src = "".join(lines)
        elif kind == "end":
            src = src.rstrip("\n") + "\n\n\n" + code
        else:
            raise AssertionError(f"unknown block head {head!r}")
        target.write_text(src)
    assert run is not None, "the recipe has no run block"
    return run


def _run_child(tmp_path: Path, pkg: Path, script: str) -> dict:
    (tmp_path / "run.py").write_text(script)
    env = {**os.environ, "PYTHONPATH": str(pkg.parent), "FLEXFMU_CACHE": str(tmp_path / "cache"),
           "MPLBACKEND": "Agg"}
    p = subprocess.run([sys.executable, "run.py"], cwd=tmp_path, env=env, capture_output=True,
                       text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    return {"stdout": p.stdout, **json.loads((tmp_path / "out.json").read_text())}


# ------------------------------------------------------------------ a new rotor effect

ROTOR_CHECK = '''
import json
import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu
from flexfmu.fmu.build import build_one

out = {}
path = build_one("RotorsStall")
out["problems"] = validate_fmu(str(path))
md = read_model_description(str(path))
out["variables"] = [v.name for v in md.modelVariables]
out["effects_variables"] = [v.name for v in read_model_description(str(build_one("RotorsEffects"))).modelVariables]
s0 = flexfmu.load_system("traj3")
s0.stop = 2.0
r0 = flexfmu.simulate(s0)
out["columns"] = sorted(r0.columns)
out["differ"] = sorted(k for k in r0.columns if not np.array_equal(r[k], r0[k]))
vr = {v.name: v.valueReference for v in md.modelVariables}
fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                modelIdentifier=md.coSimulation.modelIdentifier, instanceName="stall")
fmu.instantiate()
fmu.setupExperiment(startTime=0.0)
fmu.setReal([vr["w_min"]], [W_MIN])
fmu.enterInitializationMode()
fmu.exitInitializationMode()
got = []
for k, (u1, u2) in enumerate(COMMANDS):
    fmu.setReal([vr["u1"], vr["u2"]], [u1, u2])
    fmu.doStep(currentCommunicationPoint=0.01 * k, communicationStepSize=0.01)
    got.append(fmu.getReal([vr["f1"], vr["f2"]]))
fmu.terminate()
fmu.freeInstance()
out["thrust"] = got
json.dump(out, open("out.json", "w"))
'''

#: rotor commands |w| w [rad2/s2] either side of w_min = 30 rad/s (900 rad2/s2)
COMMANDS = [(400.0, 1600.0), (899.0, 901.0), (900.0, 2500.0), (1600.0, 100.0), (0.0, 3000.0)]
W_MIN = 30.0
C_F = 12.5e-4          # Table 6.1, the Rotors default


@pytest.mark.slow
def test_the_rotor_effect_recipe_builds_swaps_and_flies(tmp_path):
    blocks = _blocks("## A new rotor effect", "## A new diagnosis candidate")
    assert [b[0].split(":")[0] for b in blocks] == ["after", "end", "replace", "file", "in", "in", "run"]
    pkg = _package_copy(tmp_path / "site")
    run = _follow(pkg, blocks)
    out = _run_child(tmp_path, pkg, run + ROTOR_CHECK.replace("W_MIN", repr(W_MIN))
                     .replace("COMMANDS", repr(COMMANDS)))
    assert out["problems"] == []
    assert re.search(r"f1 [-\d.]+ \.\. [-\d.]+ N with RotorsStall", out["stdout"])
    # the copy was used (the checkout has no RotorsStall)
    assert list((tmp_path / "cache").rglob("RotorsStall.fmu"))
    # swapped in at its neutral default, T3 flies exactly as with Rotors
    assert {"f1", "f2", "x", "z"} <= set(out["columns"]) and out["differ"] == []
    # the new port comes after the rotor ports: no value reference of the earlier builds moves
    assert out["variables"] == ["c_f", "u1", "u2", "height", "f1", "f2", "w_min"]
    before = [v["name"] for v in json.loads(SNAPSHOT.read_text())["RotorsEffects"]["variables"]]
    assert out["effects_variables"] == before + ["w_min"]
    # the effect, against its closed form: no thrust below w_min, Eq. 3.26 at and above it
    want = [C_F * u if abs(u) >= W_MIN ** 2 else 0.0 for pair in COMMANDS for u in pair]
    got = [f for pair in out["thrust"] for f in pair]
    assert got == pytest.approx(want, rel=1e-12, abs=0.0)
    assert got.count(0.0) == 4 and min(abs(f) for f in got if f) > 0.1


# ------------------------------------------------------------------ a new diagnosis candidate

DIAG_RECORDS = '''
import sys
sys.path.insert(0, TESTS)
from pathlib import Path
import independent_bench as ib
_, TRUTH_BENT = ib.make_record(Path("."), "bent", ["nonlinearity"], seed=51)
_, TRUTH_SCALED = ib.make_record(Path("."), "scaled", ["gain"], seed=5)
'''

DIAG_CHECK = '''
import json
out = {"bent": {"cause": d.cause, "parameters": d.parameters, "q": TRUTH_BENT[0]["q"],
                "ranking": [r["cause"] if isinstance(r, dict) else str(r) for r in d.ranking]}}
d2 = diagnose_bench(read("scaled.csv"), causes=("gain", "quadratic", "nonlinearity"))
out["scaled"] = {"cause": d2.cause, "parameters": d2.parameters, "gain": TRUTH_SCALED[0]["gain"]}
for name, dd in (("bent", d), ("scaled", d2)):
    out[name]["heldout"] = {"baseline": dd.metrics(dd.baseline_pred)["rmse"],
                            "extended": dd.metrics(dd.extended_pred)["rmse"]}
json.dump(out, open("out.json", "w"), default=float)
'''


@pytest.mark.slow
def test_the_diagnosis_candidate_recipe_names_the_new_cause(tmp_path):
    blocks = _blocks("## A new diagnosis candidate", None)
    assert [b[0].split(":")[0] for b in blocks] == ["after", "after", "run"]
    pkg = _package_copy(tmp_path / "site")
    run = _follow(pkg, blocks)
    out = _run_child(tmp_path, pkg, DIAG_RECORDS.replace("TESTS", repr(str(ROOT / "tests"))) + run
                     + DIAG_CHECK)
    assert re.search(r"cause quadratic, n2 = [-\d.e]+", out["stdout"]), out["stdout"]
    bent, scaled = out["bent"], out["scaled"]
    # the bend is named by the new candidate, with the generator's sign, and explains the held-out part
    assert bent["cause"] == "quadratic", bent
    assert bent["parameters"]["n2"] * bent["q"] > 0
    assert bent["heldout"]["extended"] < 0.5 * bent["heldout"]["baseline"]
    # a record without the bend: no wrong extra cause, the gain it has is named
    assert scaled["cause"] == "gain", scaled
    assert scaled["parameters"]["gain"] == pytest.approx(scaled["gain"], abs=0.01)
