"""Imu FMU: planar accelerometer (specific force in body axes at r_x, r_z) and gyro with the
noise density, bias and rate of the TDK ICM-42688-P datasheet (flexfmu.sensing.imu)."""
from flexfmu.fmu.sensing_slaves import ImuSlave


class Imu(ImuSlave):
    description = ("Planar IMU on the body at (r_x, r_z): accelerometer (specific force, body axes) and "
                   "gyro, seeded white noise, bias and sample-and-hold from the ICM-42688-P datasheet")
