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
