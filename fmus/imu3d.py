"""Imu3D FMU: three-axis accelerometer (specific force in body axes at r) and gyro with the noise
density, bias and rate of the TDK ICM-42688-P datasheet (flexfmu.sensing.imu3d)."""
from flexfmu.fmu.multirotor_slaves import Imu3DSlave


class Imu3D(Imu3DSlave):
    description = ("3D IMU on the body at (r_x, r_y, r_z): accelerometer (specific force, body axes) "
                   "and gyro, seeded white noise, bias and sample-and-hold from the ICM-42688-P datasheet")
