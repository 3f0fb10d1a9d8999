"""What a Python FMU costs per FMI call in a C host, with and without a kept Python thread state.

    .venv/bin/python benchmarks/bench_c_host.py             # about 1-2 min on 2 cores
    .venv/bin/python benchmarks/bench_c_host.py --calls 5000 --stop 1

(1) The project's C host (tests/c_host/host.c) on the RigidAirframe FMU: wall time per
    fmi2DoStep, fmi2SetReal (1 value) and fmi2GetReal (1 value), in three settings:
    * plain: the host thread has no Python thread state (pythonfmu's binary then makes
      and frees one in every call, in PyGILState_Ensure/Release);
    * kept by the host: the host gives its thread one first (HOST_KEEP_TSTATE=1);
    * kept by the shim: tests/c_host/keep_tstate.c preloaded, host unchanged.
(2) libcosim (its worker threads have no thread state) on T3's four flight FMUs
    (Jacobi, 1 ms), without and with the shim preloaded, in paired, interleaved child
    processes (best of --repeat): the time per macro step, from a run of --stop seconds
    minus one of 10 steps (loading and initialising cancel).

Not pass/fail: it prints the figures and their ratios; the load average is printed
with them (other load on the machine shows in wall times).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LIBPYTHON = Path(sysconfig.get_config_var("LIBDIR") or "") / (sysconfig.get_config_var("LDLIBRARY") or "")


def compile_tools(tmp: Path) -> tuple[Path, Path]:
    host, shim = tmp / "host", tmp / "keep_tstate.so"
    subprocess.run(["gcc", "-O1", "-o", str(host), str(ROOT / "tests/c_host/host.c"), "-ldl"], check=True)
    subprocess.run(["gcc", "-O2", "-shared", "-fPIC", "-o", str(shim),
                    str(ROOT / "tests/c_host/keep_tstate.c"), "-ldl"], check=True)
    return host, shim


def c_host(host: Path, shim: Path, tmp: Path, calls: int) -> dict:
    from fmpy import read_model_description

    from flexfmu.fmu.build import build_one, default_out

    fmu = build_one("RigidAirframe", default_out())
    d = tmp / "RigidAirframe"
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(d)
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    so = d / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    args = [str(host), str(so), md.guid, (d / "resources").as_uri(), "0.001", "10", str(vr["z"]),
            f"{vr['f1']}=2.2563", f"{vr['f2']}=2.2563"]
    base = {"PATH": "/usr/bin:/bin", "PYTHONNOUSERSITE": "1", "PYTHONHOME": sys.base_prefix,
            "PYTHONPATH": sysconfig.get_paths()["purelib"], "HOST_BENCH": str(calls),
            "OPENBLAS_NUM_THREADS": "1"}
    modes = {"plain": {"LD_PRELOAD": str(LIBPYTHON)},
             "kept_by_host": {"LD_PRELOAD": str(LIBPYTHON), "HOST_KEEP_TSTATE": "1"},
             "kept_by_shim": {"LD_PRELOAD": f"{shim} {LIBPYTHON}"}}
    out = {}
    for name, extra in modes.items():
        p = subprocess.run(args, env={**base, **extra}, capture_output=True, text=True, timeout=600)
        if p.returncode != 0:
            raise SystemExit(f"C host ({name}) failed: {p.stderr.strip()}")
        line = next(ln for ln in p.stdout.splitlines() if ln.startswith("bench "))
        out[name] = {k: float(v) for k, v in (kv.split("=") for kv in line.split()[1:])}
    for k in ("doStep_us", "setReal_us", "getReal_us"):
        out[f"ratio_{k}_plain_over_shim"] = out["plain"][k] / out["kept_by_shim"][k]
    return out


_LIBCOSIM = """
import json, sys, time
sys.path.insert(0, {bench!r})
from bench_cosim import flight_core
from flexfmu.cosim import ssp
from flexfmu.cosim.libcosim import run_libcosim
s = flight_core({stop})
path = ssp.export_ssp(s, {ssp_path!r}) if not __import__("os").path.exists({ssp_path!r}) else {ssp_path!r}
short = run_libcosim(path, stop=0.01, record={{"x": "airframe.x"}})      # load + 10 steps
r = run_libcosim(path, stop={stop}, record={{"x": "airframe.x"}})
print(json.dumps({{"run_s": r["_wall_time"], "short_s": short["_wall_time"], "x_end": r["x"][-1]}}))
"""


def libcosim(shim: Path, tmp: Path, stop: float, repeat: int) -> dict:
    code = _LIBCOSIM.format(bench=str(ROOT / "benchmarks"), stop=stop, ssp_path=str(tmp / "flight.ssp"))
    envs = {"plain": dict(os.environ), "shim": {**os.environ, "LD_PRELOAD": f"{shim} {LIBPYTHON}"}}
    best: dict = {}
    for _ in range(repeat):
        for name, env in envs.items():
            p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                               timeout=1200)
            if p.returncode != 0:
                raise SystemExit(f"libcosim ({name}) failed: {p.stderr.strip()[-500:]}")
            r = json.loads(p.stdout.strip().splitlines()[-1])
            r["per_step_us"] = 1e6 * (r["run_s"] - r["short_s"]) / (round(stop / 1e-3) - 10)
            if name not in best or r["per_step_us"] < best[name]["per_step_us"]:
                best[name] = r
    return {"stop_s": stop, "plain_run_s": best["plain"]["run_s"], "shim_run_s": best["shim"]["run_s"],
            "plain_us_per_step": best["plain"]["per_step_us"],
            "shim_us_per_step": best["shim"]["per_step_us"],
            "ratio_per_step_plain_over_shim": best["plain"]["per_step_us"] / best["shim"]["per_step_us"],
            "same_x_end": best["plain"]["x_end"] == best["shim"]["x_end"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--calls", type=int, default=20000, help="(1): calls of each kind")
    ap.add_argument("--stop", type=float, default=2.0, help="(2): libcosim run length [s]")
    ap.add_argument("--repeat", type=int, default=2, help="(2): best of N interleaved pairs")
    ap.add_argument("--json", type=Path, help="also write the figures as JSON")
    args = ap.parse_args(argv)
    r = {"loadavg_at_start": os.getloadavg()}
    with tempfile.TemporaryDirectory(prefix="flexfmu_c_host_") as t:
        tmp = Path(t)
        host, shim = compile_tools(tmp)
        r["c_host"] = c_host(host, shim, tmp, args.calls)
        try:
            import libcosimpy  # noqa: F401
            r["libcosim"] = libcosim(shim, tmp, args.stop, args.repeat)
        except ImportError:
            r["libcosim"] = None
    r["loadavg_at_end"] = os.getloadavg()
    print(json.dumps(r, indent=1))
    if args.json:
        args.json.write_text(json.dumps(r, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
