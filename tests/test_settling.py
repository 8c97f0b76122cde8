"""Settling (granudamp.settling): a bed still falling when its settling time is over says
so in one line; a bed at rest does not."""

import warnings

import numpy as np
import pytest

import granudamp as gd
from granudamp import kernel
from granudamp.settling import STILL_MOVING, kinetic_ratio

from beds import sphere_box


def _poured(n: int, settle_time: float) -> gd.Config:
    cfg = sphere_box(n, layers=2)
    cfg.granules.layout = "random"
    cfg.run.settle_time = settle_time
    return cfg


def _settled(cfg: gd.Config):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        state = gd.initial_state(cfg, settle=True)
    return state, [w for w in caught if "still moving" in str(w.message)]


@pytest.mark.parametrize("shape, inertia_factor", [("sphere", 2 / 5), ("cylinder", 1 / 2)])
def test_the_kinetic_ratio_is_the_fall_height_over_the_radius(shape, inertia_factor):
    """Every granule falling at sqrt(2 g h) has h/r; spinning at w about its axis,
    (I w^2 / 2) / (m g r) = inertia_factor r w^2 / (2 g)."""
    cfg = _poured(12, 0.0) if shape == "sphere" else gd.default_config(0.5)
    text = cfg.to_namelist_text()
    state = gd.initial_state(cfg)
    particles = kernel.particles(text)
    r, g, h, w = cfg.granules.radius, 9.81, 0.03, 40.0
    state.v_v = np.full(state.n, -np.sqrt(2 * g * h))
    assert kinetic_ratio(state, particles, g) == pytest.approx(h / r, rel=1e-12)
    state.v_v = np.zeros(state.n)
    state.omega = np.full(state.n, w)
    assert kinetic_ratio(state, particles, g) == pytest.approx(
        inertia_factor * r * w**2 / (2 * g), rel=1e-12)


def test_a_pour_settled_too_briefly_says_so_in_one_line_and_one_settled_enough_does_not():
    """40 spheres poured: after 0.02 s they are still in the air (0.02 s of free fall is
    g t^2 / (2 r) = 0.39 of kinetic energy, 4x the limit); after 0.4 s they lie still
    (below a tenth of the limit)."""
    _, caught = _settled(_poured(40, 0.02))
    assert len(caught) == 1
    line = str(caught[0].message)
    assert "\n" not in line and "run.settle_time = 0.02 s" in line
    cfg = _poured(40, 0.4)
    state, caught = _settled(cfg)
    assert caught == []
    assert kinetic_ratio(state, kernel.particles(cfg.to_namelist_text()), cfg.run.gravity) \
        < 0.1 * STILL_MOVING
