"""One exception type for every user-facing error.

The command line catches :class:`FlexError` and prints its message as one
line (``flexfmu: error: <message>``) with exit status 2, so bad input never
ends in a traceback. Messages name the file, row, column, variable or time
and say what is wrong.
"""


class FlexError(Exception):
    """A user-facing error: bad input, bad parameter or a failed simulation."""


class SimulationError(FlexError):
    """A co-simulation stopped: an FMU failed or produced a non-finite value.

    ``instance`` (the component's name), ``variable`` (the output or input at
    fault, if one is known) and ``time`` [s] (the communication point, if known)
    say where; the message says the same in one line."""

    def __init__(self, message: str, *, instance: str | None = None, variable: str | None = None,
                 time: float | None = None):
        super().__init__(message)
        self.instance = instance
        self.variable = variable
        self.time = time

    def __reduce__(self):            # picklable with its attributes (sweep worker processes)
        return (_rebuild_simulation_error, (str(self), self.instance, self.variable, self.time))


def _rebuild_simulation_error(message, instance, variable, time):
    return SimulationError(message, instance=instance, variable=variable, time=time)
