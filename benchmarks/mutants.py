"""Mutation run: does the suite catch one-token bugs in the kernel and the analysis?

Each mutant below changes one token (a sign, a variable, a condition; at most one
statement) of one file: of the Fortran kernel (``fortran/...``: the sphere contacts
between granules and with the walls, the tangential spring's 3-D procedures and its
rotation into a turned tangent plane, the walls' geometry) or of the Python analysis
(``python/granudamp/...``).  Nothing in the checkout changes: everything happens in a
scratch directory.

* A Python mutant is applied to a copy of the package's source, with the built
  extension beside it (the installed one for the unmutated kernel).
* A Fortran mutant is applied to a copy of the sources that a meson build directory of
  its own builds (``meson setup`` once, then ``ninja`` rebuilds the extension
  incrementally for each mutant, a few seconds; by default without link-time
  optimisation, ``--lto`` to build as the package is built); the copy of the package
  loads that build's extension.

The tests named for each mutant then run against the copy (``PYTHONPATH``), stopping at
the first failure.  A mutant is killed when a test fails, and survives when every test
passes.  The unmutated copy runs all the tests first and must pass.  The tests named are
closed-form ones (``tests/test_contact_closed_forms_3d.py``, ``tests/test_spheres.py``
without its beds, ``tests/test_signs.py``, ...): a mutant that only a bed's tolerance
would catch counts as a survivor.  Tests that start ``granudamp-solve`` must not be
named (the copy has no solver of its own).

    nice -n 10 python benchmarks/mutants.py [--only WORD ...] [--list] [--keep DIR] [--lto]

prints one line per mutant (killed/survived, the first failing test, the seconds of its
build and the CPU seconds of its tests) and the totals; exit status 1 if any mutant
survived that is not marked equivalent, 2 if none did but some were stale (their text no
longer occurs once in their file: the code moved on, the entry must follow it).

Adding a mutant: one `Mutant` entry in `MUTANTS` (its file relative to the checkout, a
text that occurs exactly once in that file, or once after the text `after`, the same
text with one token changed, and the tests that should kill it, fastest first).  The
contact laws off by default (Hooke's spring, Mindlin's spring, rolling and twisting
resistance, the bore's concave contact) have a few entries each (the sign of a force or
torque, a factor, an exponent, a cap), named for their closed-form tests; a new law adds
its own the same way.  A mutant that cannot change any result (e.g. a guard that the code
before it already ensures) is marked ``equivalent`` with the reason; it is still run,
and reported, but does not fail the run.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "python" / "granudamp"

SIGNS = "tests/test_signs.py"
DRIVE = (SIGNS, "tests/test_drive.py")
PAPER = (SIGNS, "tests/test_analysis.py")

#: the closed-form tests of spheres: contacts, walls, rolling and sliding (no beds)
CLOSED_3D = ("tests/test_contact_closed_forms_3d.py",)
SPHERES = ("tests/test_spheres.py", "-k", "not bed and not polydisperse and not layout "
           "and not seed and not radii")
SPHERE_TESTS = (*CLOSED_3D, *SPHERES)


@dataclass(frozen=True)
class Mutant:
    name: str
    file: str          #: path under the checkout: fortran/... or python/granudamp/...
    original: str      #: text that occurs exactly once in it (after `after`, if given)
    mutated: str       #: the same with one token changed
    tests: tuple       #: pytest arguments (files, node ids, -k), fastest first
    after: str = ""    #: a text before `original` that makes it unique
    equivalent: str = ""   #: why the mutant cannot change a result (it then may survive)

    @property
    def fortran(self) -> bool:
        return self.file.startswith("fortran/")

    def apply(self, text: str) -> str:
        start = text.index(self.after) + len(self.after) if self.after else 0
        head, tail = text[:start], text[start:]
        return head + tail.replace(self.original, self.mutated, 1)

    def count(self, text: str) -> int:
        if self.after:
            if text.count(self.after) != 1:
                return -1
            text = text[text.index(self.after) + len(self.after):]
            return min(text.count(self.original), 1) if self.original in text else 0
        return text.count(self.original)


PY = "python/granudamp/"
WALLS = "fortran/system/gd_wall_contacts.f90"
PAIRS = "fortran/system/gd_pair_contacts.f90"
CUNDALL = "fortran/contact/tangential/gd_cundall.f90"
CONTACT = "fortran/contact/gd_contact.f90"
GEOMETRY = "fortran/walls/gd_walls.f90"
HOOKE = "fortran/contact/normal/gd_hooke.f90"
MINDLIN = "fortran/contact/tangential/gd_mindlin.f90"
MATERIALS = "fortran/contact/gd_materials.f90"
HOOKE_TESTS = ("tests/test_hooke.py", "-k", "not shaken and not default_case and not solver")
MINDLIN_TESTS = ("tests/test_mindlin.py", "-k", "not shaken and not default_case and not solver")
CONCAVE_TESTS = ("tests/test_concave_bore.py", "-k", "not solver")
ROLLING = "fortran/contact/rolling/gd_rolling.f90"
TWISTING = "fortran/contact/twisting/gd_twisting.f90"
ROLLING_TESTS = ("tests/test_rolling.py", "-k", "not shaken and not solver")
TWISTING_TESTS = ("tests/test_twisting.py",)
BLOCKS = "fortran/core/gd_blocks.f90"
BLOCKS_TESTS = ("tests/test_threads.py", "-k", "keep_every_contact")
#: in gd_walls.f90, the 3-D box (its lid line is the bore's too)
BOX_3D = "pure function box_walls_3d"

MUTANTS = [
    # ---- the analysis (Python): the three the suite once let through
    Mutant("sign of c_eff", PY + "apparent_mass.py",
           "c_eff = -omega * M.imag", "c_eff = omega * M.imag", DRIVE),
    Mutant("sign of the weight in a vertical drive", PY + "apparent_mass.py",
           'return -np.asarray(series["F_gy"]) - total_mass',
           'return -np.asarray(series["F_gy"]) + total_mass', DRIVE),
    Mutant("ke_t for ke_r in the rotational share", PY + "analysis.py",
           "float(ke_r / (ke_t + ke_r))", "float(ke_t / (ke_t + ke_r))", PAPER),
    # more one-token mutants of the drive analysis
    Mutant("sign of E_d_force", PY + "apparent_mass.py",
           '"E_d_force": float(-np.pi * q[_C]', '"E_d_force": float(np.pi * q[_C]', DRIVE),
    Mutant("sign in Im F~ conj(a~)", PY + "apparent_mass.py",
           "fc * as_ - fs * ac", "fc * as_ + fs * ac", DRIVE),
    Mutant("sign in Re F~ conj(a~)", PY + "apparent_mass.py",
           "fc * ac + fs * as_", "fc * ac - fs * as_", DRIVE),
    Mutant("X_c = A_c/w for A_c/w^2", PY + "apparent_mass.py",
           'X_c=est["A_c"] / omega**2', 'X_c=est["A_c"] / omega', DRIVE),
    Mutant("sign of a horizontal drive's force", PY + "apparent_mass.py",
           'return -np.asarray(series["F_gx"])', 'return np.asarray(series["F_gx"])', DRIVE),
    Mutant("sign of the cosine impulse", PY + "apparent_mass.py",
           'return -np.asarray(series["impulse_cos"])', 'return np.asarray(series["impulse_cos"])',
           DRIVE),
    Mutant("kinetic_rotation for kinetic_translation", PY + "analysis.py",
           'ke_t = np.mean(e["kinetic_translation"][sel])',
           'ke_t = np.mean(e["kinetic_rotation"][sel])', PAPER),
    Mutant("the drive's weight from x for y", PY + "apparent_mass.py",
           'if config.primary.direction == "vertical":', 'if config.primary.direction != "vertical":',
           DRIVE),
    # and of the paper's analysis
    Mutant("sign of M + m_eq", PY + "analysis.py",
           "Mt = -stiffness * V / Q", "Mt = stiffness * V / Q", PAPER),
    Mutant("sign of the loop area", PY + "analysis.py",
           "W_f = -Mt * L", "W_f = Mt * L", PAPER),
    Mutant("xi without its factor 2", PY + "analysis.py",
           "xi = C_eq / (2 * np.sqrt(Mt * stiffness))", "xi = C_eq / (1 * np.sqrt(Mt * stiffness))",
           PAPER),

    # ---- spheres at the walls (fortran/system/gd_wall_contacts.f90)
    Mutant("3-D wall: lever arm r for r - delta", WALLS,
           "arm = gap                          ! centre to the wall surface",
           "arm = r                            ! centre to the wall surface", SPHERE_TESTS),
    Mutant("3-D wall: sign of the torque", WALLS,
           "tq(i, 1:3) = tq(i, 1:3) - arm*cross(nrm, ft)",
           "tq(i, 1:3) = tq(i, 1:3) + arm*cross(nrm, ft)", SPHERE_TESTS),
    Mutant("3-D wall: sign of the spin in the slip", WALLS,
           "vt = dv - arm*cross(w(i, 1:3), nrm) + ddelta*nrm",
           "vt = dv + arm*cross(w(i, 1:3), nrm) + ddelta*nrm", SPHERE_TESTS),
    Mutant("3-D wall: the slip keeps its normal part", WALLS,
           "vt = dv - arm*cross(w(i, 1:3), nrm) + ddelta*nrm",
           "vt = dv - arm*cross(w(i, 1:3), nrm)", SPHERE_TESTS),
    Mutant("3-D wall: sign of the approach rate", WALLS,
           "ddelta = -(dv(1)*nrm(1) + dv(2)*nrm(2) + dv(3)*nrm(3))",
           "ddelta = (dv(1)*nrm(1) + dv(2)*nrm(2) + dv(3)*nrm(3))", SPHERE_TESTS),
    Mutant("3-D wall: the wall's velocity left out of the slip", WALLS,
           "dv = v(i, 1:3) - cv", "dv = v(i, 1:3)", SPHERE_TESTS),
    Mutant("3-D wall: the container takes the force with its sign", WALLS,
           "fg = fg - fk", "fg = fg + fk", SPHERE_TESTS),
    Mutant("3-D wall: an opened contact keeps its spring", WALLS,
           "if (project .and. (xi(1, slot, i) /= 0.0_wp",
           "if (.false. .and. (xi(1, slot, i) /= 0.0_wp", SPHERE_TESTS),
    Mutant("3-D wall (Verlet): the arm's sign in the power at the step's end", WALLS,
           "sa = da - f_keep(8, slot, i)*cross(al(i, 1:3), nrm) + dn*nrm",
           "sa = da + f_keep(8, slot, i)*cross(al(i, 1:3), nrm) + dn*nrm", SPHERE_TESTS),

    Mutant("3-D wall (Verlet): sign of the damping power at the step's end", WALLS,
           "pn = pn + f_keep(4, slot, i)*dn*hh",
           "pn = pn - f_keep(4, slot, i)*dn*hh", SPHERE_TESTS),

    # ---- sphere pairs (fortran/system/gd_pair_contacts.f90)
    Mutant("3-D pair: lever arms swapped", PAIRS,
           "arm_i = 0.5_wp*(dist + (ri - rj))", "arm_i = 0.5_wp*(dist - (ri - rj))",
           SPHERE_TESTS),
    Mutant("3-D pair: sign of i's torque", PAIRS,
           "tq(i, 1:3) = tq(i, 1:3) - arm_i*nxf", "tq(i, 1:3) = tq(i, 1:3) + arm_i*nxf",
           SPHERE_TESTS),
    Mutant("3-D pair: sign of the spins in the slip", PAIRS,
           "vt = dv - cross(rot, n) + ddelta*n", "vt = dv + cross(rot, n) + ddelta*n",
           SPHERE_TESTS),
    Mutant("3-D pair: the slip keeps its normal part", PAIRS,
           "vt = dv - cross(rot, n) + ddelta*n", "vt = dv - cross(rot, n)", SPHERE_TESTS),
    Mutant("3-D pair: j takes the force with i's sign", PAIRS,
           "f(j, 1:3) = f(j, 1:3) - fk", "f(j, 1:3) = f(j, 1:3) + fk", SPHERE_TESTS),
    Mutant("3-D pair: an opened contact keeps its spring", PAIRS,
           "if (project .and. any(xi(1:3, k) /= 0.0_wp)) then",
           "if (.false. .and. any(xi(1:3, k) /= 0.0_wp)) then", SPHERE_TESTS),
    Mutant("3-D pair (Verlet): the spins' sign in the power at the step's end", PAIRS,
           "sa = da - cross(f_keep(8, k)*al(i, 1:3)", "sa = da + cross(f_keep(8, k)*al(i, 1:3)",
           SPHERE_TESTS),
    Mutant("3-D pair (Verlet): sign of the damping power at the step's end", PAIRS,
           "pn = pn + f_keep(4, k)*dn*hh", "pn = pn - f_keep(4, k)*dn*hh",
           SPHERE_TESTS),
    Mutant("3-D pair (Verlet): a_j kept for a_i", PAIRS,
           "[ft, fn - fel, n, arm_i, arm_j]", "[ft, fn - fel, n, arm_j, arm_j]", SPHERE_TESTS),

    Mutant("3-D pair: exactly touching counts as closed", PAIRS,
           "if (d2 >= (ri + rj)**2) then", "if (d2 > (ri + rj)**2) then", SPHERE_TESTS,
           equivalent="only a pair whose squared distance equals (r_i + r_j)^2 to the last bit "
           "differs, at zero overlap: no spring force, and a dashpot force for that one "
           "evaluation only with the linear law"),

    # ---- the tangential spring in 3-D (gd_cundall.f90, and its call in gd_contact.f90)
    Mutant("3-D spring: the history left unrotated (rotate_history returns at once)", CUNDALL,
           "if (before == 0.0_wp) return\n    xn =", "if (before >= 0.0_wp) return\n    xn =",
           SPHERE_TESTS),
    Mutant("3-D spring: rotate_history without its early return", CUNDALL,
           "if (before == 0.0_wp) return\n    xn =", "if (before < 0.0_wp) return\n    xn =",
           SPHERE_TESTS, equivalent="the return only saves work: a zero spring stays xi = 0 - "
           "0 n = 0 and is not rescaled (after = 0)"),
    Mutant("3-D spring: an open contact's zero spring released again", CUNDALL,
           "if (before == 0.0_wp) return\n      x_new = 0.0_wp",
           "if (before < 0.0_wp) return\n      x_new = 0.0_wp", SPHERE_TESTS,
           equivalent="releasing a zero spring sets it to zero and sheds k_t (0 - 0)/2 = 0"),
    Mutant("3-D spring: rotate_history never called", CONTACT,
           "if (project) call rotate_history(n, xi)",
           "if (.false.) call rotate_history(n, xi)", SPHERE_TESTS),
    Mutant("3-D spring: rotation adds the normal part", CUNDALL,
           "xi = xi - xn*n\n    after", "xi = xi + xn*n\n    after", SPHERE_TESTS),
    Mutant("3-D spring: rotation does not keep the length", CUNDALL,
           "if (after > 0.0_wp) xi = xi*sqrt(before/after)",
           "if (after < 0.0_wp) xi = xi*sqrt(before/after)", SPHERE_TESTS),
    Mutant("3-D spring: integrated against the slip (RK4)", CUNDALL,
           "dxi = vt\n  end subroutine spring_force_3d", "dxi = -vt\n  end subroutine spring_force_3d",
           SPHERE_TESTS),
    Mutant("3-D spring (Verlet): advanced against the slip", CONTACT,
           "xi = xi + vt*h", "xi = xi - vt*h", SPHERE_TESTS),
    Mutant("3-D spring (Verlet): the advanced spring's energy not taken off", CONTACT,
           "shed = shed + released - spring_3d(law,", "shed = shed + released + 0*spring_3d(law,",
           SPHERE_TESTS),
    Mutant("3-D spring: its normal part left in the friction force", CUNDALL,
           "ft = -kt*(xi - xn*n) - ct*vt", "ft = -kt*(xi) - ct*vt", SPHERE_TESTS),
    Mutant("3-D spring: the force's cap never applied", CUNDALL,
           "if (mag2 > cap*cap) ft = ft*(cap/sqrt(mag2))",
           "if (mag2 < cap*cap) ft = ft*(cap/sqrt(mag2))",
           SPHERE_TESTS),
    Mutant("3-D spring: sign of its power", CUNDALL,
           "kt*(xi(1)*vt(1) + xi(2)*vt(2) + xi(3)*vt(3))\n",
           "(-kt)*(xi(1)*vt(1) + xi(2)*vt(2) + xi(3)*vt(3))\n", SPHERE_TESTS),
    Mutant("3-D spring: 'history' capped to |xi| = cap/k_t^2", CUNDALL,
           "x_new = xi*(cap/(kt*sqrt(before)))", "x_new = xi*(cap/(kt*kt*sqrt(before)))",
           SPHERE_TESTS),
    Mutant("3-D spring: 'linear_history' reset without its dashpot's sign", CUNDALL,
           "xi = -(ft + ct*vt)/kt", "xi = -(ft - ct*vt)/kt",
           SPHERE_TESTS),
    Mutant("3-D spring: sign of the energy the cap sheds", CUNDALL,
           "shed = 0.5_wp*kt*(before - (x_new(1)**2",
           "shed = 0.5_wp*kt*(-before - (x_new(1)**2", SPHERE_TESTS),

    # ---- the walls as geometry (fortran/walls/gd_walls.f90)
    Mutant("3-D box: no back wall", GEOMETRY,
           "call add_plane(b, 3, -1.0_wp, depth, WALL_BACK)", "continue", SPHERE_TESTS),
    Mutant("3-D box: no front wall", GEOMETRY,
           "call add_plane(b, 3, 1.0_wp, 0.0_wp, WALL_FRONT)", "continue", SPHERE_TESTS),
    Mutant("3-D box: no right wall", GEOMETRY,
           "call add_plane(b, 1, -1.0_wp, width, WALL_RIGHT)\n    call add_plane(b, 3",
           "continue\n    call add_plane(b, 3", SPHERE_TESTS, after=BOX_3D),
    Mutant("3-D box: no lid", GEOMETRY,
           "if (has_lid) call add_plane", "if (.false.) call add_plane", SPHERE_TESTS,
           after=BOX_3D),
    Mutant("3-D box: the back wall in the front wall's slot", GEOMETRY,
           "depth, WALL_BACK)", "depth, WALL_FRONT)", SPHERE_TESTS),
    Mutant("3-D box: the right wall in the left wall's slot", GEOMETRY,
           "width, WALL_RIGHT)\n    call add_plane(b, 3", "width, WALL_LEFT)\n    call add_plane(b, 3",
           SPHERE_TESTS, after=BOX_3D),
    Mutant("bore: its wall in the lid's slot", GEOMETRY,
           "b%w(b%count)%slot = WALL_BORE", "b%w(b%count)%slot = WALL_LID", SPHERE_TESTS),
    Mutant("wall_gap: the plane's sense left out", GEOMETRY,
           "gap = w%sense*(p(w%axis) - (c(w%axis) + w%offset))\n      normal = 0.0_wp",
           "gap = (p(w%axis) - (c(w%axis) + w%offset))\n      normal = 0.0_wp", SPHERE_TESTS),
    Mutant("wall_gap: the container's offset left out", GEOMETRY,
           "gap = w%sense*(p(w%axis) - (c(w%axis) + w%offset))\n      normal = 0.0_wp",
           "gap = w%sense*(p(w%axis) - (w%offset))\n      normal = 0.0_wp", SPHERE_TESTS),
    Mutant("wall_gap: the plane's normal reversed", GEOMETRY,
           "normal(w%axis) = w%sense", "normal(w%axis) = -w%sense", SPHERE_TESTS),
    Mutant("wall_gap: the bore's normal reversed in x", GEOMETRY,
           "normal = [-dx/rho, 0.0_wp, -dz/rho]", "normal = [dx/rho, 0.0_wp, -dz/rho]",
           SPHERE_TESTS),
    Mutant("wall_gap: the bore's normal on its axis", GEOMETRY,
           "if (rho > 0.0_wp) then", "if (rho >= 0.0_wp) then", SPHERE_TESTS,
           equivalent="a sphere on the bore's axis is R_b - r > 0 from the wall (a sphere "
           "narrower than the bore, as the case's checks require), so that contact is open "
           "and its normal (0/0 with the mutant) is never used"),
    Mutant("wall_gap: the bore's axis at the container's corner", GEOMETRY,
           "dx = p(1) - (c(1) + w%centre(1))", "dx = p(1) - (c(1))", SPHERE_TESTS),
    Mutant("wall_gap: a bore's gap from its diameter", GEOMETRY,
           "gap = w%radius - rho", "gap = 2*w%radius - rho", SPHERE_TESTS),
    # ---- the laws off by default: Hooke's spring, Mindlin's spring, the concave bore
    Mutant("Hooke: the force twice the spring's", HOOKE,
           "fel = k*delta", "fel = 2*k*delta", HOOKE_TESTS),
    Mutant("Hooke: the stored energy k delta^2, not half of it", HOOKE,
           "u = 0.5_wp*fel*delta", "u = fel*delta", HOOKE_TESTS),
    Mutant("Hooke: the default spring the Hertz tangent, not its secant", HOOKE,
           "k = k_hertz*sqrt(hertz_peak_overlap(k_hertz, m_eff, v_ref))",
           "k = 1.5_wp*k_hertz*sqrt(hertz_peak_overlap(k_hertz, m_eff, v_ref))", HOOKE_TESTS),
    Mutant("Mindlin: 4 G* a for 8 G* a", MINDLIN,
           "k = 8.0_wp*g_eff*sqrt(r_eff)", "k = 4.0_wp*g_eff*sqrt(r_eff)", MINDLIN_TESTS),
    Mutant("Mindlin: the spring's stiffness not growing with the overlap", MINDLIN,
           "kt = k*sqrt(max(delta, 0.0_wp))", "kt = k*sqrt(max(delta, 0.0_wp))**0",
           MINDLIN_TESTS),
    Mutant("Mindlin: the stiffening's energy rate doubled", MINDLIN,
           "rate = 0.25_wp*k*ddelta/sqrt(delta)", "rate = 0.5_wp*k*ddelta/sqrt(delta)",
           MINDLIN_TESTS),
    Mutant("Mindlin: G* with (1 + nu) for (2 - nu)", MATERIALS,
           "g_eff = 1.0_wp/(2.0_wp*(2.0_wp - nu1)", "g_eff = 1.0_wp/(2.0_wp*(1.0_wp + nu1)",
           MINDLIN_TESTS),
    Mutant("concave bore: the curvatures added, not subtracted", GEOMETRY,
           "r_c = r*sqrt(w%radius/(w%radius - r))", "r_c = r*sqrt(w%radius/(w%radius + r))",
           CONCAVE_TESTS),
    Mutant("rolling: a disc's torque against its force", ROLLING,
           "tq = r_eff*fr ", "tq = -r_eff*fr ", ROLLING_TESTS),
    Mutant("rolling: a sphere's torque against its force", ROLLING,
           "tq = r_eff*[n(2)*fr(3)", "tq = -r_eff*[n(2)*fr(3)", ROLLING_TESTS),
    Mutant("rolling: a sphere's rolling velocity on the radius twice", ROLLING,
           "vr = r_eff*[w_rel(2)*n(3)", "vr = 2*r_eff*[w_rel(2)*n(3)", ROLLING_TESTS),
    Mutant("twisting: marshall's cap without its 2/3", TWISTING,
           "mu = 2.0_wp/3.0_wp*tp%mu*sqrt(a2)", "mu = tp%mu*sqrt(a2)", TWISTING_TESTS),
    Mutant("concave bore: the equivalent radius without its square root", GEOMETRY,
           "r_c = r*sqrt(w%radius/(w%radius - r))", "r_c = r*(w%radius/(w%radius - r))",
           CONCAVE_TESTS),
    # the pair blocks' loads, kept from one force evaluation to the next (gd_blocks)
    Mutant("blocks: a kept load not zeroed before its block adds into it", BLOCKS,
           "    load%f = 0.0_wp\n  end subroutine open_load", "  end subroutine open_load",
           BLOCKS_TESTS),
]


def _meson() -> list[str]:
    """The meson command of this interpreter's environment."""
    for candidate in (Path(sys.executable).parent / "meson", shutil.which("meson")):
        if candidate and Path(candidate).exists():
            return [str(candidate)]
    sys.exit("mutants: the Fortran mutants need meson (python -m pip install meson) and ninja")


def _run(cmd, cwd=None, what="") -> None:
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"mutants: {what or cmd[0]} failed:\n{proc.stdout[-3000:]}{proc.stderr[-3000:]}")


class Scratch:
    """The scratch copies: the package's Python source under `where`/pkg, and (for the
    Fortran mutants) the kernel's sources under `where`/src with a meson build of them in
    `where`/build, whose extension the package copy loads."""

    def __init__(self, where: Path, fortran: bool, lto: bool):
        import importlib.util

        self.where = where
        self.pkg = where / "pkg" / "granudamp"
        spec = importlib.util.find_spec("granudamp")
        if spec is None or spec.origin is None:
            sys.exit("mutants: granudamp is not installed in this interpreter (./scripts/setup.sh)")
        installed = Path(spec.origin).parent
        if self.pkg.exists():
            shutil.rmtree(self.pkg)
        shutil.copytree(SOURCE, self.pkg, ignore=shutil.ignore_patterns("__pycache__", "*.in"))
        shutil.copy2(installed / "_version.py", self.pkg / "_version.py")
        self.src = where / "src"
        self.build = where / "build"
        if not fortran:
            built = sorted(installed.glob("_kernel*.so"))
            if not built:
                sys.exit(f"mutants: no built extension beside {spec.origin}; install granudamp")
            shutil.copy2(built[0], self.pkg / built[0].name)
            return
        self.src.mkdir(parents=True, exist_ok=True)
        for part in ("fortran", "python"):
            if (self.src / part).exists():
                shutil.rmtree(self.src / part)
            shutil.copytree(ROOT / part, self.src / part,
                            ignore=shutil.ignore_patterns("__pycache__"))
        for part in ("meson.build", "pyproject.toml"):
            shutil.copy2(ROOT / part, self.src / part)
        if not (self.build / "build.ninja").exists():
            _run([*_meson(), "setup", str(self.build), str(self.src), "-Dbuildtype=release",
                  f"-Db_lto={'true' if lto else 'false'}"], what="meson setup")
        self.target = None
        self.rebuild()

    def rebuild(self) -> float:
        """Build the extension from the sources as they are now; seconds taken."""
        t0 = time.perf_counter()
        if self.target is None:
            out = subprocess.run(["ninja", "-C", str(self.build), "-t", "targets", "all"],
                                 capture_output=True, text=True).stdout
            found = re.findall(r"^(_kernel\.[^:/]*\.so):", out, flags=re.M)
            if not found:
                sys.exit("mutants: the meson build has no _kernel extension target")
            self.target = found[0]
        _run(["ninja", "-C", str(self.build), self.target], what="ninja (the mutant's build)")
        link = self.pkg / self.target
        if not link.exists():
            link.symlink_to(self.build / self.target)
        return time.perf_counter() - t0


def run_tests(pkg_parent: Path, tests) -> tuple[bool, str, float]:
    """(all passed, the first failing test, CPU seconds of pytest) on the copy."""
    env = dict(os.environ, PYTHONPATH=str(pkg_parent), PYTHONDONTWRITEBYTECODE="1")
    t0 = os.times()
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider",
                           "-W", "ignore::RuntimeWarning", *tests], cwd=ROOT, env=env,
                          capture_output=True, text=True)
    t1 = os.times()
    seconds = (t1.children_user - t0.children_user) + (t1.children_system - t0.children_system)
    failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", proc.stdout, flags=re.M)
    if proc.returncode not in (0, 1):
        failed = failed or [f"pytest exit {proc.returncode}: {proc.stdout[-500:]}"]
    return proc.returncode == 0, failed[0] if failed else "", seconds


def _union(groups) -> list:
    """The test arguments of several mutants as one pytest call (files deduplicated; a
    '-k' expression kept with the files it follows)."""
    out, seen = [], set()
    for tests in groups:
        key = tuple(tests)
        if key not in seen:
            seen.add(key)
            out.append(list(tests))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--only", nargs="+", metavar="WORD", help="run the mutants whose name "
                   "contains one of these words")
    p.add_argument("--list", action="store_true", help="list the mutants and exit")
    p.add_argument("--keep", metavar="DIR", help="scratch directory to use and keep (its meson "
                   "build is reused by the next run); default: a temporary one, removed")
    p.add_argument("--lto", action="store_true", help="build the Fortran mutants with link-time "
                   "optimisation, as the package is built (slower rebuilds)")
    args = p.parse_args(argv)
    todo = [m for m in MUTANTS if not args.only or any(w in m.name for w in args.only)]
    if args.list:
        for m in todo:
            print(f"{m.name:58s} {m.file}: {m.original!r} -> {m.mutated!r}")
        return 0
    pristine = {f: (ROOT / f).read_text() for f in {m.file for m in todo if (ROOT / m.file).exists()}}
    stale = []
    for m in todo:
        count = m.count(pristine[m.file]) if m.file in pristine else 0
        if count != 1:       # the code moved on: say so, run the others
            stale.append(m)
            print(f"   STALE  {m.name}: {m.original!r} occurs {count} times in {m.file}"
                  f"{' after ' + repr(m.after) if m.after else ''} (it must occur once)")
    todo = [m for m in todo if m not in stale]
    if not todo:
        sys.exit("mutants: no mutant to run")
    t_start = time.perf_counter()
    keep = Path(args.keep).resolve() if args.keep else None
    with tempfile.TemporaryDirectory(prefix="granudamp-mutants-") as tmp:
        where = keep or Path(tmp)
        where.mkdir(parents=True, exist_ok=True)
        scratch = Scratch(where, fortran=any(m.fortran for m in todo), lto=args.lto)
        pkg_parent = scratch.pkg.parent
        found = subprocess.run([sys.executable, "-c", "import granudamp; print(granudamp.__file__)"],
                               env=dict(os.environ, PYTHONPATH=str(pkg_parent)),
                               capture_output=True, text=True).stdout.strip()
        if Path(found).parent != scratch.pkg:
            sys.exit(f"mutants: the tests would import {found}, not the scratch copy")
        for tests in _union(m.tests for m in todo):
            ok, failed, sec = run_tests(pkg_parent, tests)
            if not ok:
                sys.exit(f"mutants: the unmutated source fails {failed}; fix the suite first")
            print(f"unmutated: {' '.join(tests)[:70]} pass ({sec:.0f} s CPU)", flush=True)
        survived, excused = 0, 0
        for m in todo:
            target = (scratch.src / m.file if m.fortran
                      else pkg_parent / m.file[len("python/"):])
            target.write_text(m.apply(pristine[m.file]))
            try:
                build = scratch.rebuild() if m.fortran else 0.0
                ok, failed, sec = run_tests(pkg_parent, m.tests)
            finally:
                target.write_text(pristine[m.file])
            if ok and m.equivalent:
                excused += 1
                verdict = "equiv."
                failed = m.equivalent
            elif ok:
                survived += 1
                verdict = "SURVIVED"
            else:
                verdict = "killed"
            print(f"{verdict:>8s}  {m.name:58s} build {build:4.0f} s, tests {sec:5.0f} s CPU  "
                  f"{failed}", flush=True)
        if any(m.fortran for m in todo):
            scratch.rebuild()                 # leave a kept build unmutated
        print(f"{len(todo) - survived - excused} killed, {survived} survived, {excused} "
              f"equivalent, of {len(todo)} mutants ({time.perf_counter() - t_start:.0f} s)"
              + (f"; {len(stale)} stale, not run" if stale else ""))
    return 1 if survived else (2 if stale else 0)


if __name__ == "__main__":
    sys.exit(main())
