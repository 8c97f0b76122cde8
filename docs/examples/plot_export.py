"""
Exporting a run for ParaView and OVITO
======================================

A run that keeps granule snapshots (``output.granule_every`` > 0) can be
exported as XDMF, which points into the HDF5 result (ParaView, VisIt), or as a
LAMMPS text dump (OVITO, VMD). Here 1 kg of granules with the container driven
at 20 m/s^2 for 3 cycles, a snapshot every 5 samples.
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import EllipseCollection

import granudamp as gd
from granudamp.export import container_outline, export_lammps_dump, export_xdmf

work = Path(tempfile.mkdtemp())
cfg = gd.default_config(total_mass=1.0)
for key, value in {"excitation.drive": "container", "excitation.acceleration": 20.0,
                   "excitation.frequency": 27.0, "excitation.ramp_cycles": 1,
                   "run.cycles": 3, "output.granule_every": 5}.items():
    cfg.set(key, value)
res = gd.simulate(cfg, out=work / "run.h5", progress=False)
dump = export_lammps_dump(work / "run.h5")       # an existing output needs overwrite=True
for path in (work / "run.h5", export_xdmf(work / "run.h5"), dump):
    print(f"{path.name:10s} {path.stat().st_size / 1e3:10.1f} kB")
print(dump.read_text().splitlines()[:9])

# %%
# The last snapshot, drawn to scale and coloured by speed, as the viewers show it.

k = len(res.granule_t) - 1
z_h, z_v = np.asarray(res.z_h[k]), np.asarray(res.z_v[k])
speed = np.hypot(np.asarray(res.v_h[k]), np.asarray(res.v_v[k]))
x_m = float(res.x_m[res.granule_index[k]])
r = cfg.granules.radius
fig, ax = plt.subplots(figsize=(6, 2.6), layout="constrained")
disks = EllipseCollection(widths=2 * r, heights=2 * r, angles=0, units="xy",
                          offsets=np.column_stack([z_h, z_v]), offset_transform=ax.transData,
                          array=speed, cmap="viridis", edgecolor="k", linewidths=0.3)
ax.add_collection(disks)
ax.plot(*container_outline(cfg, x_m, float(z_v.max()) + 3 * r).T, color="k", lw=1.5)
ax.set_aspect("equal")
ax.set_xlim(x_m - 2 * r, x_m + cfg.container.width + 2 * r)
ax.set_ylim(-r, float(z_v.max()) + 4 * r)
fig.colorbar(disks, ax=ax, label="speed [m/s]")
ax.set_title(f"t = {res.granule_t[k]:.4f} s")
ax.set_xlabel("x [m]")
ax.set_ylabel("y [m]")
plt.show()
