"""PNG plots of the kinds of thesis chapters 5 (Figs. 5.6, 5.8, 5.10, 5.14) and 6 (Figs. 6.2-6.15)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from flexfmu._checks import array
from flexfmu.analysis.flight_metrics import (
    implied_thrust,
    rel_percent,
    sensor_calibration,
)
from flexfmu.plotting import pyplot
from flexfmu.sensing import characterise

plt = pyplot()


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _xz_panels(series: dict, ylabels, title: str, path: Path) -> Path:
    """Two stacked panels (x above, z below) of ``{label: (t, x, z)}``."""
    fig, ax = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for label, (t, x, z) in series.items():
        ax[0].plot(t, x, label=label[0])
        ax[1].plot(t, z, label=label[1])
    ax[0].set_ylabel(ylabels[0])
    ax[1].set_ylabel(ylabels[1])
    ax[1].set_xlabel("time [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(loc="best")
    ax[0].set_title(title)
    return _save(fig, path)


def trajectory_errors(results: dict, path: Path, title: str = "") -> Path:
    """Figs. 6.2/6.5/6.8: position error to the trajectory [%] per model."""
    series = {(f"ex-{k[0]}", f"ez-{k[0]}"): (r.time, rel_percent(r["x"], r["x_ref"]),
                                            rel_percent(r["z"], r["z_ref"]))
              for k, r in results.items()}
    return _xz_panels(series, ("error x [%]", "error z [%]"),
                      f"{title} position error to the trajectory, 100 (p - p_ref) / p_ref", path)


def flexible_vs_rigid(flex, rigid, path: Path, title: str = "") -> Path:
    """Figs. 6.3/6.6/6.9: position of the flexible model w.r.t. the rigid one [%]."""
    n = min(len(flex.time), len(rigid.time))
    series = {("ex-fr", "ez-fr"): (flex.time[:n], rel_percent(flex["x"][:n], rigid["x"][:n]),
                                   rel_percent(flex["z"][:n], rigid["z"][:n]))}
    return _xz_panels(series, ("x flexible vs rigid [%]", "z flexible vs rigid [%]"),
                      f"{title} position of the flexible model w.r.t. the rigid model", path)


def thrust_difference(flex, rigid, path: Path, title: str = "") -> Path:
    """Figs. 6.4/6.7/6.10: thrust of the flexible model w.r.t. the rigid one [%]."""
    fig, ax = plt.subplots(figsize=(8, 3.8))
    n = min(len(flex.time), len(rigid.time))
    t = flex.time[:n]
    ax.plot(t, rel_percent(flex["f1"][:n], rigid["f1"][:n]), label="ef1-fr")
    ax.plot(t, rel_percent(flex["f2"][:n], rigid["f2"][:n]), label="ef2-fr")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("thrust difference [%]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    ax.set_title(f"{title} thrust of the flexible model w.r.t. the rigid model")
    return _save(fig, path)


def thrust_vs_joint_angle(flex, path: Path, title: str = "") -> Path:
    """Figs. 6.13-6.15: each rotor's thrust and its joint angle over time."""
    fig, ax = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    t = flex.time
    for i, a in enumerate(ax, start=1):
        a.plot(t, flex[f"f{i}"], color="C0", label=f"f{i} [N]")
        a.set_ylabel(f"f{i} [N]", color="C0")
        b = a.twinx()
        b.plot(t, flex[f"beta{i}"], color="C1", label=f"beta{i} [rad]")
        b.set_ylabel(f"beta{i} [rad]", color="C1")
        a.grid(True, alpha=0.3)
    ax[1].set_xlabel("time [s]")
    ax[0].set_title(f"{title} thrust and joint angle, rotor 1 (top) and 2 (bottom)")
    return _save(fig, path)


def flight_path(results: dict, path: Path, title: str = "") -> Path:
    """Fig. 6.1: the path flown in the xz plane."""
    fig, ax = plt.subplots(figsize=(5, 5))
    for label, r in results.items():
        ax.plot(r["x"], r["z"], label=label)
    r0 = next(iter(results.values()))
    ax.plot(r0["x_ref"], r0["z_ref"], "k--", lw=1, label="reference")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_aspect("equal", "datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    ax.set_title(f"{title} flight path")
    return _save(fig, path)


def stability_runs(runs: dict, path: Path, title: str = "") -> Path:
    """Figs. 6.11/6.12: position states of runs at the stability limits."""
    fig, ax = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for label, r in runs.items():
        if r is None:
            continue
        ax[0].plot(r.time, r["x"], label=label)
        ax[1].plot(r.time, r["z"], label=label)
    ax[0].set_ylabel("x [m]")
    ax[1].set_ylabel("z [m]")
    ax[1].set_xlabel("time [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(loc="best", fontsize=8)
    ax[0].set_title(title)
    return _save(fig, path)


def thrust_map_errors(scores: dict, path: Path) -> Path:
    """Figs. 6.19-6.21: error of the thrust computed from the joint angles [%]."""
    fig, ax = plt.subplots(len(scores), 1, figsize=(8, 2.6 * len(scores)), sharex=True,
                           squeeze=False)
    for a, (label, (t, e1, e2)) in zip(ax[:, 0], scores.items()):
        a.plot(t, e1, label="f1")
        a.plot(t, e2, label="f2")
        a.set_ylabel("error [%]")
        a.set_title(label, fontsize=9)
        a.grid(True, alpha=0.3)
        a.legend(loc="best")
    ax[-1, 0].set_xlabel("time [s]")
    return _save(fig, path)


def bridge_voltages(result, path: Path, title: str = "") -> Path:
    """The two arm sensors in flight (Figs. 6.13-6.15 style, one panel per quantity):

    * the recorded voltages v1, v2 (readout ``v_out``, thin) and the noiseless
      bridge outputs v_bridge1, v_bridge2 over time;
    * each rotor's thrust f1, f2 next to the thrust its recorded voltage implies
      with the static calibration (``v / bridge slope + m_a g``,
      :func:`flexfmu.analysis.flight_metrics.implied_thrust`);
    * the difference of the bridge outputs next to the thrust difference f1 - f2.
    """
    fig, ax = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    t = result.time
    cal = sensor_calibration(result.system, 1)
    for i, color in ((1, "C0"), (2, "C1")):
        ax[0].plot(t, 1e3 * result[f"v{i}"], color=color, lw=0.5, alpha=0.35, label=f"v{i} recorded")
        ax[1].plot(t, implied_thrust(result, i), color=color, lw=0.5, alpha=0.35, label=f"f{i} from v{i}")
    for i, color in ((1, "C0"), (2, "C1")):
        ax[0].plot(t, 1e3 * result[f"v_bridge{i}"], color=color, lw=1.4,
                   ls="-" if i == 1 else "--", label=f"v_bridge{i}")
        ax[1].plot(t, result[f"f{i}"], color=color, lw=1.4, label=f"f{i} rotor")
    ax[0].set_ylabel("bridge voltage [mV]")
    ax[0].set_title(f"{title} arm sensor voltages (arm 1 left, arm 2 right)")
    ax[1].set_ylabel("thrust [N]")
    ax[1].set_title(f"thrust implied by the voltage: v / {1e3 * cal['bridge_slope_V_per_N']:.4g} mV/N "
                    f"+ m_a g (static calibration)", fontsize=9)
    ax[2].plot(t, 1e6 * (result["v_bridge1"] - result["v_bridge2"]), color="C2",
               label="v_bridge1 - v_bridge2")
    ax[2].set_ylabel("voltage difference [uV]", color="C2")
    b = ax[2].twinx()
    b.plot(t, result["f1"] - result["f2"], color="C3", lw=0.8, ls="--", label="f1 - f2")
    b.set_ylabel("f1 - f2 [N]", color="C3")
    ax[2].set_title("difference of the arms against the thrust difference", fontsize=9)
    ax[2].set_xlabel("time [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
    ax[0].legend(loc="best", fontsize=8, ncol=2)
    ax[1].legend(loc="best", fontsize=8, ncol=2)
    h1, l1 = ax[2].get_legend_handles_labels()
    h2, l2 = b.get_legend_handles_labels()
    ax[2].legend(h1 + h2, l1 + l2, loc="best", fontsize=8)
    return _save(fig, path)


__all__ = ["trajectory_errors", "flexible_vs_rigid", "thrust_difference",
           "thrust_vs_joint_angle", "flight_path", "stability_runs", "thrust_map_errors",
           "bridge_voltages"]


# ---------------------------------------------------------------- the bench (thesis chapter 5)

def force_vs_measured(t, force, measured, path, title: str = "Actuated vs measured force"):
    """Figs. 5.6/5.8: measured force against actuated force, coloured by time. Returns the path."""
    t = array("t", t, ndim1=True)
    fig, ax = plt.subplots(figsize=(5, 4.5))
    sc = ax.scatter(force, measured, c=t, s=3, cmap="viridis")
    lo = float(min(np.min(force), np.min(measured)))
    hi = float(max(np.max(force), np.max(measured)))
    ax.plot([lo, hi], [lo, hi], "k--", lw=0.8)
    ax.set_xlabel("actuated force [N]")
    ax.set_ylabel("measured force [N]")
    ax.set_title(title)
    fig.colorbar(sc, ax=ax, label="time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def stair(t, force, measured, path, title: str = "Stair with creep"):
    """Fig. 5.14: actuated (blue) and measured (orange) force over time. Returns the path."""
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(t, force, color="tab:blue", label="actuated")
    ax.plot(t, measured, color="tab:orange", label="measured")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force [N]")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def spectrum(x, fs: float, path, title: str | None = None):
    """Fig. 5.10: amplitude spectrum in dB with the SINAD in the title. Returns the path."""
    f, X = characterise.spectrum(x, fs)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.semilogx(f[1:], 20 * np.log10(X[1:] + 1e-300))
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("amplitude [dB re 1 V]")
    ax.set_title(title or f"SINAD: {characterise.sinad(x, fs):.2f} dB")
    ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
