"""FMU builds: one per code version in the content-hash cache, copies into an explicit folder."""
from __future__ import annotations

from flexfmu import resources
from flexfmu.fmu.build import build_one, default_out


def test_cache_is_keyed_by_the_code_hash():
    p = build_one("Rotors")
    assert p.parent == default_out() == resources.cache_root() / "fmus" / resources.code_hash()
    assert len(resources.code_hash()) == 16


def test_copy_into_a_folder_is_made_once_and_remade_when_it_differs(tmp_path):
    a = build_one("Rotors", tmp_path)
    assert a.read_bytes() == build_one("Rotors").read_bytes()
    ino = a.stat().st_ino
    assert build_one("Rotors", tmp_path).stat().st_ino == ino        # up to date: not copied again
    a.write_bytes(b"broken")                                          # a damaged copy
    b = build_one("Rotors", tmp_path)
    assert b.read_bytes() == build_one("Rotors").read_bytes()
    assert not list(tmp_path.glob(".*.part"))
