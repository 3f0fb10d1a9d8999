"""The one plotting setup of the diagnosis' outputs: matplotlib on the Agg backend (files,
no display), set once here; every record kind's plots come through :func:`pyplot` and
:func:`save`."""
from __future__ import annotations

from pathlib import Path


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (imported on first use: a diagnosis without
    plots never loads matplotlib)."""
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
