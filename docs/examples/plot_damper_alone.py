"""
The damper on its own
=====================

With ``excitation.drive = 'container'`` the container follows a prescribed
sine and the primary system plays no part: the damper is characterised by its
apparent mass, the force it takes over the container's acceleration. Here 2 kg
of granules are driven at 27 Hz at three accelerations, 12 cycles each. At
1 and 5 m/s^2 the granules roll and slide on the floor and carry a fraction of
their mass (a cylinder rolling without slip carries a third of its own: see
:doc:`/model`); at 20 m/s^2 the container's amplitude (0.7 mm) is close to the
1 mm gap and the bed is carried almost whole.
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

import granudamp as gd

work = Path(tempfile.mkdtemp())
sw = gd.sweep(masses=[2], accelerations=[1, 5, 20], frequencies=[27], precision=None,
              overrides={"excitation.drive": "container", "run.cycles": 12,
                         "excitation.ramp_cycles": 2},
              out=work / "damper.h5", workers=2, progress=False)
s = sw.summary
for k in range(len(s["acceleration"])):
    print(f"A = {s['acceleration'][k]:5.1f} m/s^2: m_eff/m = {s['m_eff_ratio'][k]:.3f} "
          f"+- {s['m_eff_ratio_error'][k]:.3f}, E_d = {1e3 * s['E_d'][k]:.3f} "
          f"+- {1e3 * s['E_d_error'][k]:.3f} mJ/cycle")

# %%
# The effective mass over the granular mass, and the energy dissipated per cycle,
# against the container's acceleration amplitude.

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(8, 3.2), layout="constrained")
ax1.errorbar(s["acceleration"], s["m_eff_ratio"], s["m_eff_ratio_error"], marker="o", capsize=3)
ax1.axhline(1.0, color="0.6", lw=0.8)
ax1.set_xlabel("container acceleration A [m/s^2]")
ax1.set_ylabel("m_eff / m [-]")
ax2.errorbar(s["acceleration"], 1e3 * s["E_d"], 1e3 * s["E_d_error"], marker="s", capsize=3)
ax2.set_xlabel("container acceleration A [m/s^2]")
ax2.set_ylabel("E_d [mJ/cycle]")
fig.suptitle("2 kg at 27 Hz, 12-cycle runs; error bars: one standard error", fontsize=9)
plt.show()
