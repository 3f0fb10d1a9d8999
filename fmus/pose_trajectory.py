"""PoseTrajectory FMU: rest-to-rest full-pose reference, thesis Eq. 3.46 in position and attitude (flexfmu.flight.trajectory3d)."""
from flexfmu.fmu.multirotor_slaves import PoseTrajectorySlave


class PoseTrajectory(PoseTrajectorySlave):
    description = "Rest-to-rest full-pose reference: Eq. 3.46 in position and about a fixed attitude axis"
