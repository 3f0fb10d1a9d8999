import matplotlib.pyplot as plt

import flexfmu

s = flexfmu.load_system("traj3")                  # shipped T3 system (or a .toml / .ssp)
s.set_fmu("sensor1", "StrainSensorHysteresis")    # swap the arm-1 sensor model: one line
r = flexfmu.simulate(s)                           # the fmpy master; r[name] is a numpy array
plt.plot(r.time, r["beta1"] * 1e3)
plt.xlabel("t [s]"), plt.ylabel("beta1 [mrad]")
plt.savefig("beta1.png")
print(f"max beta1 {r['beta1'].max():.6f} rad, v1 peak {r['v1'].max() * 1e3:.6f} mV")
