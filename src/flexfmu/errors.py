"""One exception type for every user-facing error.

The command line catches :class:`FlexError` and prints its message as one
line (``flexfmu: error: <message>``) with exit status 2, so bad input never
ends in a traceback. Messages name the file, row, column, variable or time
and say what is wrong.
"""


class FlexError(Exception):
    """A user-facing error: bad input, bad parameter or a failed simulation."""


class SimulationError(FlexError):
    """A co-simulation stopped: an FMU failed or produced a non-finite value."""
