"""The flight's speed, old code against this checkout in one run.

    .venv/bin/python benchmarks/bench_flight_speed.py                  # old = 3839341
    .venv/bin/python benchmarks/bench_flight_speed.py --old d715054 --old 3839341 --repeat 3
    .venv/bin/python benchmarks/bench_flight_speed.py --old /path/to/a/worktree --chapter6 --sweep

Each ``--old`` is a commit of this repository (extracted with ``git archive`` into a temporary
folder) or a folder holding a checkout; the new code is this checkout (its working tree, copied).
Every measurement runs
in its own process with ``PYTHONPATH=<tree>/src`` and the tree as working folder, so each side
imports its own flexfmu and builds its own FMUs (the FMU cache is keyed by the code's hash);
the sides alternate (old, new, old, new, ...) ``--repeat`` times. It prints the best time of
each side and their ratio new / old, and the median of the ratios paired within each round
(both sides under the same load: the figure to quote on a shared machine):

* (a) T3 flexible, 4 FMUs, h = 1 ms, 10 s, on the project's master (``cosim_s``) and the same
  models in one Python loop (``loop_s``), each side running its own
  ``benchmarks/bench_cosim.py`` (``flight_core``, ``monolithic``) in its own process; wall
  clock and CPU time (``*_cpu_s``: it holds on a loaded machine, where the wall clock also
  counts the waits for a core);
* ``flexfmu run traj3`` (8 FMUs with the arm sensors): ``wall_time_s`` of its summary.json;
* with ``--chapter6``: the whole-process time of ``orchestration/chapter6.py`` (once per side);
* with ``--sweep``: part (d) of bench_cosim.py (16 points x 2 s, 1 and 2 workers) on the new
  side only.

Wall-clock times: the load average is printed at the start and at the end.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]


def _tree(spec: str, tmp: Path) -> Path:
    """A copy of the code of ``spec`` (a folder, or a commit of this repository) in ``tmp``,
    with the two folders pyproject.toml maps into the package (``fmus/`` as
    flexfmu.fmu.wrappers, ``orchestration/systems/`` as flexfmu.cosim.systems) linked in, so
    that ``PYTHONPATH=<copy>/src`` finds that side's wrappers and systems, not the ones the
    editable install of this checkout maps."""
    p = Path(spec)
    dst = tmp / p.name if p.is_dir() else tmp / spec
    if p.is_dir():
        shutil.copytree(p, dst, ignore=shutil.ignore_patterns(".git", ".venv", "__pycache__", "out", "build"))
    else:
        dst.mkdir(parents=True)
        archive = subprocess.run(["git", "-C", str(HERE), "archive", spec], capture_output=True)
        if archive.returncode != 0:
            sys.exit(f"bench_flight_speed: {spec!r} is neither a folder nor a commit of {HERE}: "
                     f"{archive.stderr.decode().strip()}")
        subprocess.run(["tar", "-x", "-C", str(dst)], input=archive.stdout, check=True)
    import tomllib
    meta = tomllib.loads((dst / "pyproject.toml").read_text())
    mapped = meta.get("tool", {}).get("setuptools", {}).get("package-dir", {})
    for pkg, target in mapped.items():
        if not pkg:
            continue
        link = dst / "src" / Path(*pkg.split("."))
        if link.parent.is_dir() and not link.exists():
            link.symlink_to(dst / target, target_is_directory=True)
    return dst


def _run(tree: Path, args: list, timeout: float = 1800) -> tuple[float, str]:
    """Run ``python ARGS`` in ``tree``; a process killed by a signal (an old side's occasional
    crash in pythonfmu) is run once more and said on stderr."""
    env = dict(os.environ, PYTHONPATH=str(tree / "src"))
    for attempt in range(2):
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, *args], cwd=tree, env=env, capture_output=True,
                           text=True, timeout=timeout)
        wall = time.perf_counter() - t0
        if r.returncode >= 0:
            break
        print(f"bench_flight_speed: in {tree}: {' '.join(args)} died (signal {-r.returncode}: "
              f"{r.stderr.strip().splitlines()[-1:]}); running it again", file=sys.stderr)
    if r.returncode != 0:
        sys.exit(f"bench_flight_speed: in {tree}: {' '.join(args)} failed "
                 f"(exit {r.returncode}): {r.stderr.strip().splitlines()[-1:]}")
    return wall, r.stdout


def child_a(tree: Path) -> None:
    """In a side's process: its own ``benchmarks/bench_cosim.py`` (flight_core, monolithic, its
    master and FMU builder) timed here, wall clock and CPU time of this process (the CPU time
    holds on a loaded machine, where the wall clock also counts the waits for a core)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("side_bench", tree / "benchmarks" / "bench_cosim.py")
    b = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(b)
    fmu_dir = b.default_out() if hasattr(b, "default_out") else b.DEFAULT_OUT
    b.build_all(fmu_dir)
    s = b.flight_core(10.0)
    b.master.simulate(b.flight_core(s.step), fmu_dir=fmu_dir)          # unzip and load once
    out = {}
    for name, fn in (("cosim", lambda: b.master.simulate(s, fmu_dir=fmu_dir)),
                     ("loop", lambda: b.monolithic(s))):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        out[f"{name}_s"] = time.perf_counter() - w0
        out[f"{name}_cpu_s"] = time.process_time() - c0
    print("CHILD " + json.dumps(out))


def part_a(tree: Path, tmp: Path) -> dict:
    _, stdout = _run(tree, [str(Path(__file__).resolve()), "--child-a", str(tree)])
    line = [x for x in stdout.splitlines() if x.startswith("CHILD ")][-1]
    return json.loads(line[6:])


def run_traj3(tree: Path, tmp: Path) -> dict:
    out = tmp / f"t3_{abs(hash(tree))}"
    shutil.rmtree(out, ignore_errors=True)
    _run(tree, ["-c", "import sys; from flexfmu.cli import main; sys.exit(main(sys.argv[1:]))",
                "run", "traj3", "--out", str(out)])
    return {"run_traj3_wall_time_s": float(json.loads((out / "summary.json").read_text())["wall_time_s"])}


def chapter6(tree: Path, tmp: Path) -> dict:
    out = tmp / f"ch6_{abs(hash(tree))}"
    wall, _ = _run(tree, ["orchestration/chapter6.py", "--out", str(out)], timeout=3600)
    return {"chapter6_s": wall}


def warm(tree: Path) -> None:
    """Build (or find in the cache) the side's FMUs and import it once."""
    _run(tree, ["-c", "from flexfmu.fmu.build import build_all, default_out; build_all(default_out())"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--old", action="append", metavar="COMMIT_OR_FOLDER",
                    help="old code to compare with (repeatable; default 3839341)")
    ap.add_argument("--repeat", type=int, default=3, help="rounds (best of, default 3)")
    ap.add_argument("--chapter6", action="store_true", help="also time orchestration/chapter6.py")
    ap.add_argument("--sweep", action="store_true", help="also run bench_cosim.py part (d), new side")
    ap.add_argument("--json", type=Path, metavar="FILE", help="also write the figures as JSON")
    ap.add_argument("--child-a", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child_a:
        child_a(args.child_a)
        return 0
    olds = args.old or ["3839341"]
    tmp = Path(tempfile.mkdtemp(prefix="flexfmu_speed_"))
    print(f"load average at start: {os.getloadavg()}", flush=True)
    try:
        sides = {o: _tree(o, tmp) for o in olds}
        sides["new"] = _tree(str(HERE), tmp)
        for tree in sides.values():
            warm(tree)
        best: dict = {k: {} for k in sides}
        rounds: list = []
        for r in range(args.repeat):
            this: dict = {k: {} for k in sides}
            for name, tree in sides.items():
                for fn in (part_a, run_traj3):
                    this[name].update(fn(tree, tmp))
            for name, v in this.items():
                for k, x in v.items():
                    best[name][k] = min(x, best[name].get(k, float("inf")))
            rounds.append(this)
            print(f"round {r + 1}/{args.repeat} (load {os.getloadavg()[0]:.1f}): " + json.dumps(this), flush=True)
        if args.chapter6:
            for name, tree in sides.items():
                best[name].update(chapter6(tree, tmp))
        for v in best.values():
            v["cosim_over_loop"] = v["cosim_s"] / v["loop_s"]
            v["cosim_over_loop_cpu"] = v["cosim_cpu_s"] / v["loop_cpu_s"]
        sweep = None
        if args.sweep:
            out = tmp / "d.json"
            _run(sides["new"], ["benchmarks/bench_cosim.py", "--only", "d", "--json", str(out)], timeout=3600)
            sweep = json.loads(out.read_text())["d"]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    keys = [k for k in best["new"]]
    w = max(len(k) for k in keys) + 2
    head = "".join(f"{n:>12}" for n in sides) + "".join(f"{'new/' + o:>14}" for o in olds)
    lines = [f"{'':<{w}}{head}"]
    for k in keys:
        row = "".join(f"{best[n][k]:>12.3f}" for n in sides)
        row += "".join(f"{best['new'][k] / best[o][k]:>14.3f}" for o in olds)
        lines.append(f"{k:<{w}}{row}")
    print("\n".join(lines))
    ratios = {f"new_over_{o}": {k: best["new"][k] / best[o][k] for k in keys} for o in olds}
    # the same ratios paired within each round (both sides under the same load), their median
    import statistics
    paired = {f"new_over_{o}": {k: statistics.median(r["new"][k] / r[o][k] for r in rounds)
                                for k in rounds[0]["new"]} for o in olds}
    print("median of the per-round ratios (paired, same load): " + json.dumps(
        {o: {k: round(v, 3) for k, v in d.items()} for o, d in paired.items()}))
    if sweep is not None:
        print(f"sweep {sweep['points']} points x {sweep['stop_s']:g} s: 1 worker {sweep['workers1_s']:.2f} s, "
              f"2 workers {sweep['workers2_s']:.2f} s, speedup {sweep['speedup_2_over_1']:.2f}x; mean point "
              f"{sweep['point_mean_s_w1']:.2f} / {sweep['point_mean_s_w2']:.2f} s")
    print(f"load average at end: {os.getloadavg()}")
    print("RATIOS " + json.dumps(ratios))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"best": best, "ratios": ratios, "paired_ratios": paired,
                                         "rounds": rounds, "sweep": sweep}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
