"""
A stepped-sine frequency response
=================================

``granudamp frf`` drives the coupled system at one frequency after another,
as a shaker test does: the bed is never reset, each step starts from the state
the last one left. Here 1 kg of granules, four frequencies stepped up, 12
cycles each, against the closed-form responses of the empty system and of the
granules carried as a rigid mass.
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import granudamp as gd
from granudamp.frffile import closed_form_amplitude

work = Path(tempfile.mkdtemp())
r = gd.frf(masses=[1], frequencies=[26, 28, 29.5, 31], direction="up", cycles=12,
           precision=None, out=work / "frf.h5", workers=1, progress=False)
s = r.summary
for k in range(len(s["frequency"])):
    print(f"f = {s['frequency'][k]:5.2f} Hz: X = {1e6 * s['X'][k]:7.1f} +- "
          f"{1e6 * s['X_error'][k]:.1f} um, xi = {s['xi'][k]:.4f}")

# %%
# The response with its closed-form bounds (the same primary, the same base
# acceleration, 1.0 m/s^2).

cfg = gd.default_config()
p, a_b = cfg.primary, cfg.excitation.acceleration
f = np.linspace(24, 33, 400)
fig, ax = plt.subplots(figsize=(6, 3.4), layout="constrained")
ax.semilogy(f, 1e6 * closed_form_amplitude(p.mass, p.stiffness, p.damping, a_b, f),
            color="0.5", lw=1, label="empty container (closed form)")
ax.semilogy(f, 1e6 * closed_form_amplitude(p.mass, p.stiffness, p.damping, a_b, f,
                                           added_mass=float(s["total_mass"][0])),
            color="0.5", lw=1, ls="--", label="granules as a rigid mass (closed form)")
ax.errorbar(s["frequency"], 1e6 * s["X"], 1e6 * s["X_error"], marker="o", ls="-",
            capsize=3, label="1 kg of granules, stepped up")
ax.set_xlabel("frequency [Hz]")
ax.set_ylabel("amplitude X of x_m - x_b [um]")
ax.set_title("12-cycle steps; error bars: one standard error", fontsize=9)
ax.legend(fontsize=8)
plt.show()
