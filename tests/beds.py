"""Beds shared by tests and benchmarks (a plain module: benchmarks import it too)."""

import numpy as np

import granudamp as gd


def wide_bed(n: int) -> gd.Config:
    """n granules in a hexagonal bed, a container 2 sqrt(n) diameters wide (at least 20),
    a primary mass 4x the granules' (at least the default 20 kg) tuned to the default
    frequency; unsettled, no granule snapshots.  The beds of benchmarks/bench_scaling.py."""
    cfg = gd.default_config()
    cfg.granules.number = n
    cfg.granules.columns = max(20, int(2 * np.sqrt(n)))
    cfg.container.width = 2 * cfg.granules.radius * cfg.granules.columns * 1.02
    cfg.granules.layout = "hex"
    cfg.primary.mass = max(20.0, 4 * n * 0.031)
    cfg.primary.stiffness = 7.1e5 * cfg.primary.mass / 20.0
    cfg.run.settle_time = 0.0
    cfg.output.granule_every = 0
    return cfg


def sampled_every_step(cfg: gd.Config, steps: int) -> gd.Config:
    """`cfg` run for `steps` RK4 steps with a sample and a granule snapshot at every one."""
    cfg.run.output_every = 1
    cfg.output.granule_every = 1
    cfg.run.duration = 1e-3                     # (a length to validate dt with)
    cfg.run.duration = steps * cfg.validate()["dt"]
    return cfg


def sphere_box(n: int, layers: int = 10) -> gd.Config:
    """n spheres in a hexagonal bed `layers` deep, a box as wide as deep holding
    n / layers spheres a layer (width sqrt(n / layers) diameters, at least 10, and 2 %
    room), the container driven horizontally (27 Hz, 500 um); unsettled, no granule
    snapshots.  The beds of benchmarks/bench_scaling_3d.py."""
    cfg = gd.default_config()
    cfg.granules.shape = "sphere"
    cfg.granules.number = n
    cfg.granules.layout = "hex"
    side = max(10.0, float(np.sqrt(n / layers)))
    cfg.container.width = cfg.container.depth = 2 * cfg.granules.radius * side * 1.02
    cfg.excitation.drive = "container"
    cfg.excitation.frequency = 27.0
    cfg.excitation.acceleration = 500e-6 * (2 * np.pi * 27.0) ** 2
    cfg.run.settle_time = 0.0
    cfg.output.granule_every = 0
    return cfg


def shaken_lidded_bed(shape: str, **changes) -> gd.Config:
    """A small bed under a lid (4 columns, 42 mm wide, lid at 50 mm), its container shaken
    horizontally hard (30 m/s^2, 25 Hz, one ramp cycle, two cycles) so that every mechanism
    of the ledger works: normal damping and friction at the walls and between granules.
    `changes` (field: value) set the law under test; the step is t_c/32."""
    cfg = gd.default_config(total_mass=0.08 if shape == "sphere" else 0.3)
    for key, value in {"granules.shape": shape, "granules.columns": 4,
                       "container.width": 0.042, "container.lid_height": 0.05,
                       "excitation.drive": "container", "excitation.acceleration": 30.0,
                       "excitation.frequency": 25.0, "excitation.ramp_cycles": 1,
                       "run.cycles": 2, "run.settle_time": 0.03, "output.granule_every": 0,
                       **changes}.items():
        cfg.set(key, value)
    cfg.run.dt = cfg.validate()["contact_time"] / 32
    return cfg


def every_mechanism_booked(res) -> bool:
    """Does each dissipation entry of the ledger hold more than 1e-4 of the work input?"""
    e = res.energy
    return all(e[key][-1] > 1e-4 * e["input"][-1]
               for key in ("normal_wall", "normal_granule", "friction_wall", "friction_granule"))


def ramped_sine(t, a, f, ramp_cycles):
    """d^2/dt^2 of -(a/w^2) R(t) sin(w t), the built-in excitation (quintic ramp R)."""
    w = 2 * np.pi * f
    tr = ramp_cycles / f
    tau = np.clip(t / tr, 0, 1)
    R = tau**3 * (10 - 15 * tau + 6 * tau**2)
    R1 = 30 * tau**2 * (1 - tau) ** 2 / tr
    R2 = 60 * tau * (1 - tau) * (1 - 2 * tau) / tr**2
    return -(a / w**2) * (R2 * np.sin(w * t) + 2 * R1 * w * np.cos(w * t) - R * w**2 * np.sin(w * t))
