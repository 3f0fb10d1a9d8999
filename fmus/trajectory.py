"""Trajectory FMU: the rest-to-rest reference of thesis Eq. 3.46 (flexfmu.flight.trajectory)."""
from flexfmu.fmu.flight_slaves import TrajectorySlave


class Trajectory(TrajectorySlave):
    description = "9th-order rest-to-rest reference trajectory in the xz plane (thesis Eq. 3.46)"
