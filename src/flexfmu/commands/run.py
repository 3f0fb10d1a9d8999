"""``flexfmu run``: fly a scenario and write results, summary and plots."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from flexfmu._checks import option
from flexfmu.cosim.scenario import AIRFRAMES, Options, fly
from flexfmu.outdir import check_target, output_dir


def register(sub):
    p = sub.add_parser(
        "run", help="fly a scenario (traj1|traj2|traj3 or a system file)",
        description=(
            "Co-simulate a flight system on the fmpy master and write DIR/results.csv "
            "(time, x, z, phi, x_ref, z_ref, f1, f2, beta1, beta2, ..., and with the arm sensors of "
            "traj1-3 strain1/2, v_bridge1/2 and the recorded voltages v1/2), DIR/summary.json "
            "(with per-arm voltage numbers under 'sensors') and PNG plots of the thesis' kinds "
            "(errors to the trajectory, flexible w.r.t. rigid, thrust difference, thrust vs joint "
            "angle, bridge voltages). Unless --no-reference, the other airframe is flown too "
            "(DIR/reference.csv) for the comparison plots."),
        epilog="Example: flexfmu run traj3 --airframe flexible --out out/traj3")
    p.add_argument("system", help="scenario name (traj1, traj2, traj3; the 3D hexarotor, "
                   "hexarotor_rigid, hexarotor_hover_tilted, hexarotor_translation, quadrotor) "
                   "or a system .toml/.ssp file")
    p.add_argument("--airframe", choices=sorted(AIRFRAMES),
                   help="swap the airframe FMU (default: as in the system file)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument("--K", type=option(positive=True), help="hinge stiffness [N m/rad] (flexible; default 83.9)")
    p.add_argument("--c", type=option(nonneg=True), help="hinge damping [N m s/rad] (flexible; thesis 0.606, "
                                           "consistent 0.0218)")
    p.add_argument("--rigid-set", choices=["equivalent", "thesis"], default="equivalent",
                   help="rigid inertia: the flexible model's mass distribution (0.02678 kg m2, "
                        "default) or Table 6.1's 0.0146 kg m2; used by the rigid airframe and "
                        "the controller")
    p.add_argument("--step", type=option(positive=True, hi=1.0), help="communication step [s] (default from the file)")
    p.add_argument("--stop", type=option(positive=True), help="stop time [s] (default from the file)")
    p.add_argument("--algorithm", choices=["gauss-seidel", "jacobi"],
                   help="master algorithm (default from the file)")
    p.add_argument("--no-sensors", action="store_true",
                   help="drop the arm sensors and readouts (no v1/v2; the flight is the same, faster)")
    p.add_argument("--no-reference", action="store_true",
                   help="do not fly the other airframe for comparison")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.set_defaults(func=run)


def _progress(label):
    from tqdm import tqdm

    bar = tqdm(total=100, desc=label, unit="%", file=sys.stderr, leave=False,
               disable=not sys.stderr.isatty())

    def cb(frac):
        bar.n = int(frac * 100)
        bar.refresh()
    return cb, bar


def run(args):
    from flexfmu.analysis import flight, flight3d, plots
    from flexfmu.cosim import loader
    from flexfmu.flight.params import FlexibleParams

    if flight3d.is_pose_system(loader.load(args.system)):
        return run_pose(args)
    opts = Options(airframe=args.airframe, K=args.K, c=args.c, rigid_set=args.rigid_set,
                   step=args.step, stop=args.stop, algorithm=args.algorithm,
                   sensors=not args.no_sensors)
    check_target(Path(args.out))                  # refuse a bad --out before flying
    sysm, runs = fly(args.system, opts, reference=not args.no_reference, progress=_progress)
    kind = next(iter(runs))
    ref = runs.get("rigid" if kind == "flexible" else "flexible")
    out = Path(args.out)
    with output_dir(out, "run") as tmp:          # no partial output on failure
        runs[kind].write_csv(tmp / "results.csv")
        if ref is not None:
            ref.write_csv(tmp / "reference.csv")
        summ = flight.summary(runs[kind], runs.get("rigid") if kind == "flexible" else ref)
        summ["system"] = sysm.label
        summ["options"] = {k: v for k, v in vars(opts).items() if v is not None}
        if kind == "flexible":
            s, d = sysm.components["airframe"].parameters, FlexibleParams()
            summ["K"] = s.get("K", d.K)
            summ["c"] = s.get("c", d.c)
        (tmp / "summary.json").write_text(json.dumps(summ, indent=2))
        if not args.no_plots:
            name = Path(str(args.system)).stem
            plots.trajectory_errors(runs, tmp / "errors_to_trajectory.png", name)
            plots.flight_path(runs, tmp / "flight_path.png", name)
            if "flexible" in runs and "rigid" in runs:
                plots.flexible_vs_rigid(runs["flexible"], runs["rigid"],
                                        tmp / "flexible_vs_rigid.png", name)
                plots.thrust_difference(runs["flexible"], runs["rigid"],
                                        tmp / "thrust_difference.png", name)
            if "flexible" in runs:
                plots.thrust_vs_joint_angle(runs["flexible"], tmp / "thrust_vs_joint_angle.png", name)
            if flight.has_sensors(runs[kind]):
                plots.bridge_voltages(runs[kind], tmp / "bridge_voltages.png", f"{name} {kind}")
    line = {k: summ[k] for k in ("airframe", "hover_thrust_sum_N", "max_abs_error_x_m",
                                 "max_abs_error_z_m", "converged", "wall_time_s")}
    if "sensors" in summ:
        line.update({f"hover_v{i}_V": summ["sensors"][f"arm{i}"]["hover_v_out_V"] for i in (1, 2)})
    print(json.dumps(line))
    print(f"wrote {out}/results.csv, summary.json and plots")
    if not summ["converged"]:
        print(f"flexfmu: note: the flight did not reach its goal: {summ['not_converged_reason']}",
              file=sys.stderr)
    return 0


def run_pose(args):
    """The 3D branch (a system with a PoseTrajectory): fly it (--airframe swaps
    Rigid<Craft> / Flexible<Craft>; the hinge and rigid-set options are the planar craft's), and
    unless --no-reference a flexible
    airframe's rigid counterpart too (reference.csv); write results.csv, summary.json
    (flexfmu.analysis.flight3d) and the 3D plots."""
    from flexfmu.analysis import flight3d
    from flexfmu.cosim import loader, master, scenario, system
    from flexfmu.errors import FlexError

    for k in ("K", "c"):
        if getattr(args, k) is not None:
            raise FlexError(f"--{k} applies to the planar flight systems, not to the 3D {args.system}")
    check_target(Path(args.out))
    s = loader.load(args.system)
    if args.airframe:
        swapped = flight3d.with_airframe(s, args.airframe)
        if swapped is None:
            raise FlexError(f"--airframe: {s.label}'s airframe {s.components['airframe'].fmu!r} is "
                            "not a Rigid<Craft> or Flexible<Craft> FMU")
        s = swapped
    if args.no_sensors:
        s = scenario.without_sensors(s)
    for k in ("step", "stop", "algorithm"):
        if getattr(args, k) is not None:
            setattr(s, k, getattr(args, k))
    system.validate(s, keys={k: f"--{k}" for k in ("step", "stop", "algorithm")
                             if getattr(args, k) is not None})
    plan = [("flight", s)]
    rigid = None if args.no_reference else flight3d.rigid_counterpart(s)
    if rigid is not None:
        plan.append(("rigid", rigid))
    runs = {}
    for k, sk in plan:
        cb, bar = _progress(k)
        try:
            runs[k] = master.simulate(sk, progress=cb)
        finally:
            bar.close()
    res, ref = runs["flight"], runs.get("rigid")
    out = Path(args.out)
    name = Path(str(args.system)).stem
    with output_dir(out, "run") as tmp:
        res.write_csv(tmp / "results.csv")
        summ = flight3d.summary(res)
        summ["system"] = s.label
        if ref is not None:
            ref.write_csv(tmp / "reference.csv")
            summ.update(flight3d.comparison(res, ref))
        (tmp / "summary.json").write_text(json.dumps(summ, indent=2))
        if not args.no_plots:
            flight3d.write_plots(res, tmp, name, ref)
    print(json.dumps({k: summ[k] for k in ("airframe", "final_position_error_m",
                                           "final_attitude_error_rad", "converged", "wall_time_s")}))
    print(f"wrote {out}/results.csv, summary.json" + ("" if args.no_plots else " and plots"))
    if not summ["converged"]:
        print(f"flexfmu: note: the flight did not reach its goal: {summ['not_converged_reason']}",
              file=sys.stderr)
    return 0
