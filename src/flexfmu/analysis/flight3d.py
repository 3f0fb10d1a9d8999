"""Summary and plots of a 3D multirotor flight (``flexfmu run hexarotor``).

A pose system is one whose ``trajectory`` component is a ``PoseTrajectory``. Its results
carry the pose (``x, y, z, qw..qz``), the reference (``x_ref..z_ref, qw_ref..qz_ref``), the
thrusts ``f<i>`` and, with arm sensors, the recorded voltages ``v<i>`` and ``v_bridge<i>``.

* position error: |p - p_ref| [m]; attitude error: the angle of R_ref^T R [rad]
  (:func:`flexfmu.flight.multirotor.rotation_angle`);
* ``final_*``: at the last sample, against the reference there (the end of the move);
* ``converged``: the move has ended before the last ``window`` = 1 s, and over that window
  the position error stays <= 0.02 m and the attitude error <= 1 deg (the issue's numbers
  for the manoeuvre).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from flexfmu.flight.multirotor import quat_to_rot, rotation_angle

#: convergence limits (the manoeuvre's targets): position [m], attitude [rad], over the last window [s]
POSITION_TOL, ATTITUDE_TOL, WINDOW = 0.02, math.radians(1.0), 1.0


def is_pose_system(system) -> bool:
    """True for a system whose ``trajectory`` component is a PoseTrajectory."""
    c = system.components.get("trajectory")
    return c is not None and Path(str(c.fmu)).stem.startswith("PoseTrajectory")


#: parameters a rigid 3D airframe has (the craft and the initial pose, flexfmu.fmu.multirotor_slaves)
RIGID_PARAMETERS = ("m", "Jxx", "Jyy", "Jzz", "L", "alpha", "psi0", "h_r", "kappa", "c_f", "g", "m_a",
                    "J_a", "l_a", "f_min", "f_max", "x0", "y0", "z0", "roll0", "pitch0", "yaw0",
                    "vx0", "vy0", "vz0", "wx0", "wy0", "wz0")


def with_airframe(system, kind: str):
    """A copy of a pose system whose ``Rigid<Craft>`` / ``Flexible<Craft>`` airframe is swapped
    to ``kind`` (``"rigid"`` or ``"flexible"``); to rigid, the flexible's own parameters are
    dropped. None when the airframe's model name is neither."""
    fmu = Path(str(system.components["airframe"].fmu)).stem
    craft = next((fmu[len(k):] for k in ("Rigid", "Flexible") if fmu.startswith(k)), None)
    if craft is None:
        return None
    s = system.copy()
    s.set_fmu("airframe", ("Rigid" if kind == "rigid" else "Flexible") + craft)
    if kind == "rigid":
        comp = s.components["airframe"]
        comp.parameters = {k: v for k, v in comp.parameters.items() if k in RIGID_PARAMETERS}
    return s


def rigid_counterpart(system):
    """For a pose system flying a ``Flexible<Craft>`` airframe, a copy flying ``Rigid<Craft>``
    (:func:`with_airframe`); None when the airframe is not a flexible one."""
    if not Path(str(system.components["airframe"].fmu)).stem.startswith("Flexible"):
        return None
    return with_airframe(system, "rigid")


def comparison(result, reference) -> dict:
    """The flight against its rigid reference: largest position difference [m] and attitude
    difference [rad], and each flight's final errors."""
    n = min(len(result.time), len(reference.time))
    d = np.sqrt(sum((np.asarray(result[k][:n]) - np.asarray(reference[k][:n])) ** 2
                    for k in ("x", "y", "z")))
    qa = np.column_stack([result[k][:n] for k in ("qw", "qx", "qy", "qz")])
    qb = np.column_stack([reference[k][:n] for k in ("qw", "qx", "qy", "qz")])
    da = np.array([rotation_angle(quat_to_rot(a), quat_to_rot(b)) for a, b in zip(qa, qb)])
    return {"reference_airframe": reference.system.components["airframe"].fmu,
            "max_position_diff_m": float(d.max()), "max_attitude_diff_rad": float(da.max()),
            "reference_final_position_error_m": float(position_error(reference)[-1]),
            "reference_final_attitude_error_rad": float(attitude_error(reference)[-1])}


def n_rotors(result) -> int:
    n = 0
    while f"f{n + 1}" in result.columns:
        n += 1
    return n


def position_error(result) -> np.ndarray:
    d = [np.asarray(result[k]) - np.asarray(result[f"{k}_ref"]) for k in ("x", "y", "z")]
    return np.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)


def attitude_error(result) -> np.ndarray:
    q = np.column_stack([result[k] for k in ("qw", "qx", "qy", "qz")])
    qr = np.column_stack([result[f"{k}_ref"] for k in ("qw", "qx", "qy", "qz")])
    return np.array([rotation_angle(quat_to_rot(b / np.linalg.norm(b)), quat_to_rot(a / np.linalg.norm(a)))
                     for a, b in zip(q, qr)])


def _hover_mask(result) -> np.ndarray:
    t = np.asarray(result.time)
    p = result.system.components["trajectory"].parameters
    sel = t < float(p.get("t_start", 1.0))
    if not sel.any():
        sel[0] = True
    return sel


def sensor_summary(result) -> dict:
    """Per arm (``arm<i>``): hover mean, max and min of ``v<i>`` (and the bridge output) [V];
    ``{}`` without sensors."""
    out = {}
    h = _hover_mask(result)
    for i in range(1, n_rotors(result) + 1):
        if f"v{i}" not in result.columns:
            continue
        v = np.asarray(result[f"v{i}"])
        a = {"hover_v_out_V": float(v[h].mean()), "max_v_out_V": float(v.max()),
             "min_v_out_V": float(v.min())}
        if f"v_bridge{i}" in result.columns:
            vb = np.asarray(result[f"v_bridge{i}"])
            a["hover_v_bridge_V"] = float(vb[h].mean())
            a["final_v_bridge_V"] = float(vb[-1])
        a["hover_thrust_N"] = float(np.asarray(result[f"f{i}"])[h].mean())
        out[f"arm{i}"] = a
    return out


def summary(result) -> dict:
    """The numbers of one 3D flight (module docstring)."""
    t = np.asarray(result.time)
    ep, ea = position_error(result), attitude_error(result)
    sel = t >= t[-1] - WINDOW
    n = n_rotors(result)
    out = {
        "airframe": result.system.components["airframe"].fmu,
        "rotors": n,
        "step": result.system.step,
        "stop": result.system.stop,
        "wall_time_s": round(result.wall_time, 3),
        "final_position_error_m": float(ep[-1]),
        "final_attitude_error_rad": float(ea[-1]),
        "final_attitude_error_deg": float(math.degrees(ea[-1])),
        "max_position_error_m": float(ep.max()),
        "max_attitude_error_rad": float(ea.max()),
        "hover_thrusts_N": [float(result[f"f{i}"][0]) for i in range(1, n + 1)],
    }
    tp = result.system.components["trajectory"].parameters
    t_end = float(tp.get("t_start", 1.0)) + float(tp.get("duration", 5.0))
    ended = t[-1] - WINDOW >= t_end - 1e-9
    out["converged"] = bool(ended and ep[sel].max() <= POSITION_TOL and ea[sel].max() <= ATTITUDE_TOL)
    if not ended:
        out["not_converged_reason"] = (
            f"the flight stops at {t[-1]:g} s, less than {WINDOW:g} s after the move ends at "
            f"{t_end:g} s")
    elif not out["converged"]:
        out["not_converged_reason"] = (
            f"over the last {WINDOW:g} s of {t[-1]:g} s the position error reaches "
            f"{ep[sel].max():.3g} m and the attitude error {math.degrees(ea[sel].max()):.3g} deg "
            f"(limits {POSITION_TOL:g} m, {math.degrees(ATTITUDE_TOL):g} deg)")
    s = sensor_summary(result)
    if s:
        out["sensors"] = s
    return out


# ------------------------------------------------------------------------------ plots

def _plt():
    from flexfmu.plotting import pyplot
    return pyplot()


def _save(plt, fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def path_3d(result, path: Path, title: str = "") -> Path:
    """The flown path and the reference in 3D."""
    plt = _plt()
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(result["x_ref"], result["y_ref"], result["z_ref"], "k--", lw=1, label="reference")
    ax.plot(result["x"], result["y"], result["z"], lw=1.5, label="flown")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(loc="best")
    ax.set_title(f"{title} path")
    return _save(plt, fig, path)


def errors(result, path: Path, title: str = "", reference=None) -> Path:
    """Position error [mm] and attitude error [deg] against time (and the reference's)."""
    plt = _plt()
    fig, ax = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    runs = [(result, result.system.components["airframe"].fmu)]
    if reference is not None:
        runs.append((reference, reference.system.components["airframe"].fmu))
    for r, label in runs:
        ax[0].plot(r.time, 1e3 * position_error(r), label=label)
        ax[1].plot(r.time, np.degrees(attitude_error(r)), label=label)
    ax[0].legend(loc="best")
    ax[0].set_ylabel("|p - p_ref| [mm]")
    ax[1].set_ylabel("attitude error [deg]")
    ax[1].set_xlabel("time [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
    ax[0].set_title(f"{title} errors to the reference")
    return _save(plt, fig, path)


def thrusts(result, path: Path, title: str = "") -> Path:
    """Each rotor's thrust against time."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4))
    for i in range(1, n_rotors(result) + 1):
        ax.plot(result.time, result[f"f{i}"], label=f"f{i}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("thrust [N]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", ncol=3)
    ax.set_title(f"{title} rotor thrusts")
    return _save(plt, fig, path)


def arm_voltages(result, path: Path, title: str = "") -> Path:
    """Each arm's recorded voltage v<i> [mV] against time."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4))
    for i in range(1, n_rotors(result) + 1):
        if f"v{i}" in result.columns:
            ax.plot(result.time, 1e3 * np.asarray(result[f"v{i}"]), lw=0.8, label=f"v{i}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("bridge voltage [mV]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", ncol=3)
    ax.set_title(f"{title} arm sensor voltages")
    return _save(plt, fig, path)


def has_sensors(result) -> bool:
    return "v1" in result.columns


def write_plots(result, out: Path, name: str, reference=None) -> list:
    """All plots of a 3D flight into ``out`` (with ``reference``, its rigid reference's errors
    beside); returns their paths."""
    paths = [path_3d(result, out / "path_3d.png", name),
             errors(result, out / "errors.png", name, reference),
             thrusts(result, out / "thrusts.png", name)]
    if has_sensors(result):
        paths.append(arm_voltages(result, out / "arm_voltages.png", name))
    return paths
