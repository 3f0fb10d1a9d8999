"""flexfmu: FMI co-simulation of a 2D multirotor with elastic, strain-sensing arms.

Physics lives here as plain Python (one module per modelled thing); the FMUs
in ``fmus/`` wrap it, ``flexfmu.master`` co-simulates them with fmpy and the
scenarios live in ``orchestration/``. Thesis equation numbers are cited in the
docstrings ("Eq. 3.20").
"""
__version__ = "0.1.0"
