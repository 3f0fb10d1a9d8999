"""ThrustObserver FMU: each rotor's thrust from the arm voltages and the Imu, by an augmented
Kalman filter on the flexible model with thrust rates, cruise/transient IMM
(flexfmu.sensing.thrust_observer); bench parameters only."""
from flexfmu.fmu.sensing_slaves import ThrustObserverSlave


class ThrustObserver(ThrustObserverSlave):
    description = ("Thrust observer: f1_hat, f2_hat from the hinge balance of each arm (bridge voltages "
                   "v1, v2, Imu acc_x, acc_z, gyro), augmented Kalman filter on the flexible model with "
                   "thrust rates, cruise/transient interacting multiple model")
