"""ControllerThrustFeedback FMU: the Controller (rigid model) with an inner PI loop on the observed
thrusts f1_hat, f2_hat so the delivered thrust tracks the allocation (flexfmu.flight.thrust_feedback)."""
from flexfmu.fmu.flight_slaves import ControllerThrustFeedbackSlave


class ControllerThrustFeedback(ControllerThrustFeedbackSlave):
    description = ("Geometric controller of thesis 3.5.1 on the rigid model with an inner PI loop on the "
                   "observed thrusts (inputs f1_hat, f2_hat): delivered thrust tracks the allocation")
