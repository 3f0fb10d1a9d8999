"""The one plotting setup: matplotlib on its file backend (Agg, PNG), chosen once.

Every module that draws calls :func:`pyplot` instead of ``matplotlib.use("Agg")`` and
``import matplotlib.pyplot``, so the backend is set in one place and matplotlib is imported
only when a plot is made (a run without plots does not pay for it).
"""
from __future__ import annotations

from pathlib import Path


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (PNG files, no display needed)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save(fig, path: Path, tight: bool = False, dpi: int = 110) -> Path:
    """Write ``fig`` to ``path`` and close it. Fixed margins unless ``tight`` (a layout pass
    costs as much as drawing the figure)."""
    plt = pyplot()
    if tight:
        fig.tight_layout()
    else:
        for ax in fig.axes:
            if ax.get_yscale() == "linear":
                ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 4))
            if ax.get_xscale() == "linear":
                ax.ticklabel_format(axis="x", style="sci", scilimits=(-2, 5))
        fig.subplots_adjust(left=0.14, right=0.97, bottom=0.12, top=0.91, wspace=0.3, hspace=0.25)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return Path(path)
