"""One configuration, two front doors: Python Config and the Fortran namelist reader agree."""

import f90nml
import pytest

import granudamp as gd
from granudamp import kernel


def test_python_defaults_equal_the_kernel_defaults():
    fortran = f90nml.reads(kernel.echo("&run /"))   # one empty group: every default
    python = gd.Config().to_dict()
    for group, values in python.items():
        for name, value in values.items():
            got = fortran[group][name]
            if isinstance(value, str):
                got = got.strip()
            assert got == value, f"{group}.{name}: kernel {got!r}, Python {value!r}"
        assert set(fortran[group]) == set(values), group


def test_namelist_round_trip_is_exact(tmp_path):
    cfg = gd.default_config(total_mass=3.3)
    cfg.primary.damping = 1 / 3
    cfg.contact.friction_law = "sgn"
    cfg.contact.no_tension = False
    cfg.output.file = "some where.h5"
    back = gd.Config.from_namelist(cfg.to_namelist(tmp_path / "c.nml"))
    assert back == cfg
    # and the kernel reads the very same numbers
    echoed = gd.Config.from_namelist_text(kernel.echo(cfg.to_namelist_text()))
    assert echoed == cfg


def test_partial_namelist_keeps_defaults_and_number_overrides_total_mass(tmp_path):
    p = tmp_path / "c.nml"
    p.write_text("! a comment\n&granules\n  number = 10  ! ten granules\n/\n&run cycles = 4 /\n")
    cfg = gd.Config.from_namelist(p)
    assert cfg.run.cycles == 4 and cfg.granules.number == 10
    assert cfg.primary == gd.Config().primary
    info = cfg.validate()
    assert info["number"] == 10
    assert info["total_mass"] == pytest.approx(10 * 7850 * 3.141592653589793 * 0.005**2 * 0.05)


def test_total_mass_sets_the_number_of_granules():
    for m in (1.0, 5.0, 7.0):
        info = gd.default_config(total_mass=m).validate()
        m_p = info["particle_mass"]
        assert info["number"] == round(m / m_p)
        assert abs(info["total_mass"] - m) <= m_p / 2


def test_every_field_is_documented_with_a_unit():
    rows = gd.field_reference()
    assert len(rows) == sum(len(v) for v in gd.Config().to_dict().values())
    for group, name, default, unit, doc in rows:
        assert unit and doc, f"{group}.{name}"
