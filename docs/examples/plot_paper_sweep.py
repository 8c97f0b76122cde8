"""
The paper's mass sweep, at reduced length
=========================================

The main job, ``granudamp sweep``, runs the built-in case at 1 to 7 kg of
granules, each case until its damping ratio is known to 3 %. Here three masses
run for 20 cycles each (of which the first 5 ramp the excitation up), which
takes a few seconds; the error bars are one standard error, and at this length
they are wide.
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

import granudamp as gd

work = Path(tempfile.mkdtemp())
sw = gd.sweep(masses=[1, 3, 5], precision=None, overrides={"run.cycles": 20},
              out=work / "sweep.h5", workers=2, progress=False)
s = sw.summary
for k in range(len(s["total_mass"])):
    print(f"m = {s['total_mass'][k]:.2f} kg: xi = {s['xi'][k]:.4f} +- {s['xi_error'][k]:.4f}, "
          f"m_eq = {s['m_eq'][k]:.2f} +- {s['m_eq_error'][k]:.2f} kg, "
          f"{int(s['cycles_used'][k])} cycles analysed")

# %%
# The paper's Figs. 5 and 6 from the summary: the damping ratio and the relative
# motion mass ``m_rel = m - m_eq`` against the granular mass.

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(8, 3.2), layout="constrained")
ax1.errorbar(s["total_mass"], s["xi"], s["xi_error"], marker="o", capsize=3)
ax1.set_xlabel("granular mass m [kg]")
ax1.set_ylabel("damping ratio xi [-]")
ax2.errorbar(s["total_mass"], s["m_rel"], s["m_rel_error"], marker="s", capsize=3,
             label="relative motion mass m_rel")
ax2.errorbar(s["total_mass"], s["m_eq"], s["m_eq_error"], marker="^", capsize=3,
             label="equivalent added mass m_eq")
ax2.set_xlabel("granular mass m [kg]")
ax2.set_ylabel("mass [kg]")
ax2.legend(fontsize=8)
fig.suptitle("20-cycle runs; error bars: one standard error", fontsize=9)
plt.show()
