"""flexfmu: FMI co-simulation of a 2D multirotor with elastic, strain-sensing arms.

Physics lives here as plain Python (one module per modelled thing); the FMUs
in ``fmus/`` wrap it, ``flexfmu.cosim.master`` co-simulates them with fmpy and the
scenarios live in ``orchestration/``. Thesis equation numbers are cited in the
docstrings ("Eq. 3.20").
"""
import os as _os

# One BLAS thread: the models use tiny matrices, and a process that loaded FMU libraries
# and ran OpenBLAS's thread pool was seen to abort at interpreter exit ("corrupted
# double-linked list", 3 of 34 runs; 0 of 22 with one thread). Set before numpy loads.
for _k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_k, "1")

__version__ = "0.1.0"
