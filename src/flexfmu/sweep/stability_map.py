"""The stability map of a sweep: the status of every point over the first two
axes (PNG), with the thesis' two stability statements (6.2) and this
project's measured limits marked."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from flexfmu import thesis
from flexfmu.sweep.axes import value_key

#: the thesis' two stability statements (6.2) and this project's limits (docs/chapter6.md)
THESIS_POINTS = {
    f"thesis: converges at K = {thesis.K_STABLE_PRINTED:g} (c = {thesis.C_PRINTED:g})":
        (thesis.K_STABLE_PRINTED, thesis.C_PRINTED),
    f"thesis: converges at c = {thesis.C_STABLE_PRINTED:g} (K = {thesis.K_MEASURED:g})":
        (thesis.K_MEASURED, thesis.C_STABLE_PRINTED)}


PROJECT_LIMITS = {f"flexfmu: lowest K = 1.71 (c = {thesis.C_PRINTED:g})": (1.71, thesis.C_PRINTED),
                  f"flexfmu: lowest c = 0.0017 (K = {thesis.K_MEASURED:g})": (thesis.K_MEASURED, 0.0017)}


_COLOURS = {"converged": "#2ca02c", "ok": "#2ca02c", "not converged": "#ff7f0e",
            "diverged": "#d62728", "error": "#7f7f7f"}


def _edges(values, log):

    v = np.asarray(sorted(values), dtype=float)
    if len(v) == 1:
        return (np.array([v[0] / 1.5, v[0] * 1.5]) if log and v[0] > 0
                else np.array([v[0] - 0.5, v[0] + 0.5]))
    if log and v[0] > 0:
        lv = np.log10(v)
        mid = (lv[1:] + lv[:-1]) / 2
        return 10 ** np.concatenate([[lv[0] - (mid[0] - lv[0])], mid, [lv[-1] + (lv[-1] - mid[-1])]])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def _widen(ax, which: str, v: float, log: bool) -> None:
    """Widen a log axis to show a mark up to a decade outside the swept range."""
    lo, hi = ax.get_xlim() if which == "x" else ax.get_ylim()
    if not log or lo <= v <= hi or v <= 0 or not (lo / 10 <= v <= hi * 10):
        return
    lo, hi = min(lo, v / 1.3), max(hi, v * 1.3)
    (ax.set_xlim if which == "x" else ax.set_ylim)(lo, hi)


def plot_map(rows, axes, path: Path, title: str = "") -> Path:
    """Heatmap of the first two axes (the first on x): green converged (or ran,
    for a non-flight system), orange flew but did not converge, red diverged,
    grey error, white not run. With more axes each cell shows the fraction of
    converged points over the others. For K x c of the flexible airframe the
    thesis' two points and the project's limits are marked."""
    from matplotlib.colors import ListedColormap

    from flexfmu.plotting import pyplot
    plt = pyplot()

    ax_x = axes[0]
    ax_y = axes[1] if len(axes) > 1 else None
    xs = sorted(ax_x.values)
    ys = sorted(ax_y.values) if ax_y else [0.0]
    xi = {value_key(v): i for i, v in enumerate(xs)}
    yi = {value_key(v): i for i, v in enumerate(ys)}
    cats = list(_COLOURS)
    good = np.zeros((len(ys), len(xs)))
    total = np.zeros((len(ys), len(xs)))
    cat = np.full((len(ys), len(xs)), np.nan)
    for r in rows:
        i = xi[value_key(float(r[ax_x.key]))]
        j = yi[value_key(float(r[ax_y.key]))] if ax_y else 0
        total[j, i] += 1
        good[j, i] += r["status"] in ("converged", "ok")
        cat[j, i] = cats.index(r["status"])
    fig, ax = plt.subplots(figsize=(7.5, 5.6) if ax_y else (7.5, 2.6), constrained_layout=True)
    ex, ey = _edges(xs, ax_x.log), _edges(ys, ax_y.log if ax_y else False)
    if len(axes) > 2:
        frac = np.where(total > 0, good / np.maximum(total, 1), np.nan)
        m = ax.pcolormesh(ex, ey, frac, cmap="RdYlGn", vmin=0, vmax=1, shading="flat")
        fig.colorbar(m, ax=ax, label=f"fraction converged over {', '.join(a.key for a in axes[2:])}")
    else:
        cmap = ListedColormap([_COLOURS[c] for c in cats])
        ax.pcolormesh(ex, ey, np.ma.masked_invalid(cat), cmap=cmap, vmin=-0.5,
                      vmax=len(cats) - 0.5, shading="flat", edgecolors="white", linewidth=0.3)
        from matplotlib.patches import Patch

        present = sorted({r["status"] for r in rows}, key=cats.index)
        handles = [Patch(color=_COLOURS[c], label=c) for c in present]
    if ax_x.log:
        ax.set_xscale("log")
    if ax_y and ax_y.log:
        ax.set_yscale("log")
    ax.set_xlim(ex[0], ex[-1])
    ax.set_ylim(ey[0], ey[-1])
    ax.set_xlabel(ax_x.key)
    if ax_y:
        ax.set_ylabel(ax_y.key)
    else:
        ax.set_yticks([])
    keys = [a.key for a in axes[:2]]
    if keys in (["airframe.K", "airframe.c"], ["airframe.c", "airframe.K"]):
        flip = keys[0] == "airframe.c"
        for labels, style in ((THESIS_POINTS, dict(marker="*", s=200, c="k")),
                              (PROJECT_LIMITS, dict(marker="o", s=70, facecolors="none",
                                                    edgecolors="k", linewidths=1.6))):
            for k, (K, c) in labels.items():
                x, y = (c, K) if flip else (K, c)
                _widen(ax, "x", x, ax_x.log)
                _widen(ax, "y", y, ax_y.log)
                ax.scatter([x], [y], zorder=5, **style)
                short = k.split(": ")[1].split(" (")[0].replace("converges at ", "")
                who = "thesis" if labels is THESIS_POINTS else "flexfmu"
                ax.annotate(f"{who}: {short}", (x, y), textcoords="offset points",
                            xytext=(7, 6 if labels is THESIS_POINTS else -11), fontsize=7.5,
                            zorder=6, annotation_clip=True)
        from matplotlib.lines import Line2D

        extra = [Line2D([], [], marker="*", color="k", ls="", ms=11,
                        label="thesis: converges (6.2)"),
                 Line2D([], [], marker="o", color="k", mfc="none", ls="",
                        label="flexfmu: lowest converging\n(chapter 6 bisection)")]
    else:
        extra = []
    if len(axes) <= 2:
        ax.legend(handles=handles + extra, loc="upper left", bbox_to_anchor=(1.01, 1),
                  fontsize=8, frameon=False)
    elif extra:
        ax.legend(handles=extra, loc="lower right", fontsize=8)
    n_run = int(total.sum())
    ax.set_title(f"{title}\n{n_run} of {len(xs) * len(ys) if len(axes) <= 2 else len(rows)} "
                 f"points", fontsize=9)
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
