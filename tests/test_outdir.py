"""Output folders are written whole or not at all and never over a user's files
(flexfmu.outdir, used by run, bench, characterise and diagnose)."""
from __future__ import annotations

import json

import pytest

from flexfmu.errors import FlexError
from flexfmu.outdir import MANIFEST, check_target, output_dir


def test_written_whole_with_a_manifest(tmp_path):
    out = tmp_path / "o"
    with output_dir(out, "test") as tmp:
        (tmp / "a.csv").write_text("1")
        assert not out.exists()                         # nothing visible before the end
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST, "a.csv"]
    assert json.loads((out / MANIFEST).read_text())["files"] == ["a.csv"]
    assert [p.name for p in tmp_path.iterdir()] == ["o"]     # no temporary folder left


def test_rerun_replaces_the_whole_earlier_output(tmp_path):
    out = tmp_path / "o"
    with output_dir(out, "test") as tmp:
        (tmp / "report.md").write_text("Cause: creep")
        (tmp / "diagnosis.json").write_text("{}")
    with output_dir(out, "test") as tmp:
        (tmp / "diagnosis.json").write_text('{"cause": "hysteresis"}')
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST, "diagnosis.json"]   # no stale report


def test_failure_leaves_the_earlier_output_untouched(tmp_path):
    out = tmp_path / "o"
    with output_dir(out, "test") as tmp:
        (tmp / "a.csv").write_text("old")
    with pytest.raises(RuntimeError):
        with output_dir(out, "test") as tmp:
            (tmp / "a.csv").write_text("new")
            raise RuntimeError("model failed")
    assert (out / "a.csv").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


def test_interrupt_leaves_nothing(tmp_path):
    out = tmp_path / "o"
    with pytest.raises(KeyboardInterrupt):
        with output_dir(out, "test") as tmp:
            (tmp / "a.csv").write_text("x")
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_a_folder_with_user_files_is_refused(tmp_path):
    out = tmp_path / "data"
    out.mkdir()
    (out / "input.csv").write_text("mine")
    with pytest.raises(FlexError, match=r"--out .*data: the folder holds files flexfmu did not "
                                         r"write \(input.csv\)"):
        with output_dir(out, "test") as tmp:
            (tmp / "input.csv").write_text("overwritten")
    assert (out / "input.csv").read_text() == "mine"
    # a user file added to an earlier output is protected too
    out2 = tmp_path / "o2"
    with output_dir(out2, "test") as tmp:
        (tmp / "a.csv").write_text("1")
    (out2 / "notes.txt").write_text("mine")
    with pytest.raises(FlexError, match="notes.txt"):
        check_target(out2)


def test_a_file_target_is_a_one_line_error(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(FlexError, match="is a file, not a folder"):
        check_target(f)
    assert f.read_text() == "x"


def test_stale_temporary_folders_of_dead_runs_are_removed(tmp_path):
    stale = tmp_path / ".o.flexfmu-tmp-999999999"        # no such process
    stale.mkdir()
    (stale / "half.csv").write_text("x")
    with output_dir(tmp_path / "o", "test") as tmp:
        (tmp / "a.csv").write_text("1")
    assert not stale.exists()
