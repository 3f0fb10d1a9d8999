"""The one plotting setup: matplotlib on its file backend (Agg, PNG), chosen once.

Every module that draws calls :func:`pyplot` instead of ``matplotlib.use("Agg")`` and
``import matplotlib.pyplot``, so the backend is set in one place and matplotlib is imported
only when a plot is made (a run without plots does not pay for it).
"""
from __future__ import annotations


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (PNG files, no display needed)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt
