"""orchestration/chapter6.py on the sweep's pool writes the numbers it writes flying one flight
after the other: ``--workers 2`` against ``--workers 1``, every number of
chapter6.json but the flights' wall times, with the two bisections interleaved on the pool,
and a progress bar on stderr that counts every flight."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _without_wall_times(x):
    if isinstance(x, dict):
        return {k: _without_wall_times(v) for k, v in x.items() if k != "wall_time_s"}
    return [_without_wall_times(v) for v in x] if isinstance(x, list) else x


def _chapter6(out: Path, workers: int) -> tuple[dict, str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    r = subprocess.run([sys.executable, str(ROOT / "orchestration" / "chapter6.py"), "--quick",
                        "--stop", "2", "--workers", str(workers), "--out", str(out)],
                       capture_output=True, text=True, env=env, cwd=ROOT, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads((out / "chapter6.json").read_text()), r.stderr


@pytest.mark.slow
def test_chapter6_on_two_workers_writes_the_numbers_of_one(tmp_path):
    one, _ = _chapter6(tmp_path / "one", 1)
    two, err = _chapter6(tmp_path / "two", 2)
    assert _without_wall_times(two) == _without_wall_times(one)
    st = one["stability_T3"]                    # the bisections ran their 4 steps each
    assert 0.05 < st["K_highest_failing"] < st["K_min_converging_at_c_0.606"] <= 83.9
    assert "chapter 6 flights" in err and "/15 [" in err          # 6 + 1 flights, 2 x 4 bisection steps
    assert sorted(p.name for p in (tmp_path / "two").glob("*.png")) == \
        sorted(p.name for p in (tmp_path / "one").glob("*.png"))
