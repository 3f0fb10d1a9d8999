"""Sum the test suite's CPU seconds written with ``FLEXFMU_TEST_CPU=DIR`` (tests/conftest.py).

    FLEXFMU_TEST_CPU=out/cpu .venv/bin/python -m pytest -q -n auto --dist loadgroup
    python ci/suite_cpu.py out/cpu [--workers 2] [--top 30]

Prints the total, the longest tests (setup + call + teardown; a shared fixture's cost lands in
the setup of the first test that uses it), the files and the xdist groups by CPU seconds, and
the lower bound of the wall time with ``--dist loadgroup`` on N workers: max(total / N, the
longest group), so whether one group is the critical path.
"""
from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--top", type=int, default=30)
    a = ap.parse_args(argv)
    files = sorted(a.dir.glob("cpu-*.jsonl"))
    if not files:
        print(f"{a.dir}: no cpu-*.jsonl files (run pytest with FLEXFMU_TEST_CPU={a.dir})", file=sys.stderr)
        return 2
    test, group, per_file = defaultdict(float), defaultdict(float), defaultdict(float)
    for f in files:
        for n, line in enumerate(f.read_text().splitlines(), 1):
            try:
                r = json.loads(line)
                s = float(r["cpu_s"])
            except (ValueError, KeyError, TypeError) as e:
                print(f"{f}:{n}: not a CPU line ({e})", file=sys.stderr)
                return 2
            test[r["nodeid"]] += s
            per_file[r["nodeid"].split("::", 1)[0]] += s
            group[r["group"] or r["nodeid"]] += s
    total = sum(test.values())
    longest = max(group.items(), key=lambda kv: kv[1])
    print(f"{len(test)} tests, {total:.1f} CPU s in {len(files)} processes")
    print(f"\ntop {a.top} tests (CPU s):")
    for k, v in sorted(test.items(), key=lambda kv: -kv[1])[:a.top]:
        print(f"{v:8.1f}  {k}")
    print(f"\ntop {a.top} files (CPU s):")
    for k, v in sorted(per_file.items(), key=lambda kv: -kv[1])[:a.top]:
        print(f"{v:8.1f}  {k}")
    print("\ngroups of more than one test (CPU s):")
    for k, v in sorted(group.items(), key=lambda kv: -kv[1]):
        if "::" in k and k not in test:
            print(f"{v:8.1f}  {k}")
    bound = max(total / a.workers, longest[1])
    print(f"\nloadgroup on {a.workers} workers: wall >= {bound:.0f} s (total / {a.workers} = "
          f"{total / a.workers:.0f} s; longest group {longest[1]:.0f} s, {longest[0]}: "
          f"{100 * longest[1] / total:.0f} % of the total)")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except BrokenPipeError:            # the reader stopped early (| head): not an error of ours
        sys.stderr.close()
        sys.exit(0)
