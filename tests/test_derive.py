"""The committed numeric EOM is what the sympy derivation produces.

The derivation (``flexfmu.flight.derive.generate``: about 32 CPU s, nearly all in
``sympy.simplify``) runs only when ``ci/generated_stamps.json`` does not cover the files as they
are (``ci/generated_stamps.py``): a stamp says that a regeneration produced exactly this
generated module from exactly this derivation source with this sympy version. A changed
derivation, a changed generated module or another sympy version is not covered, so it is
regenerated and compared, and a stale module fails as before."""
import importlib.util
import json
from pathlib import Path

import pytest

from flexfmu.flight import derive

_spec = importlib.util.spec_from_file_location(
    "generated_stamps", Path(__file__).resolve().parents[1] / "ci" / "generated_stamps.py")
stamps = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(stamps)


def check_up_to_date(name, module, tmp_path):
    if stamps.covered(name):
        return "covered by its stamp"
    fresh = module.generate(tmp_path / "eom.py")
    assert fresh == module.GENERATED.read_text(), f"run: python -m {module.__name__}"
    return "regenerated"


@pytest.mark.slow
def test_generated_code_up_to_date(tmp_path):
    print(check_up_to_date("flexible", derive, tmp_path))


def test_a_stamp_covers_only_the_files_it_was_made_of(tmp_path, monkeypatch):
    """The stamp check fails on a changed generated module, a changed derivation source and
    another sympy version (so those are regenerated), and holds on the fingerprint itself."""
    f = tmp_path / "stamps.json"
    f.write_text(json.dumps({"flexible": stamps.fingerprint("flexible")}))
    assert stamps.covered("flexible", f)
    for key in ("derivation_sha256", "generated_sha256", "sympy"):
        changed = stamps.fingerprint("flexible") | {key: "something else"}
        f.write_text(json.dumps({"flexible": changed}))
        assert not stamps.covered("flexible", f), key
    gen = tmp_path / "_flexible_eom.py"                          # a hand edit of the generated file
    gen.write_text(derive.GENERATED.read_text() + "\n# edited\n")
    f.write_text(json.dumps({"flexible": stamps.fingerprint("flexible")}))
    monkeypatch.setattr(derive, "GENERATED", gen)
    assert not stamps.covered("flexible", f)
    f.write_text("not json")
    assert not stamps.covered("flexible", f)
