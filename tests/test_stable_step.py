"""The slip springs' stable step (docs/model.md, Sect. 5, item 4).

A bed of granules on slip springs is a linear network about its rest: stiffness K and
dashpots C from its contacts, masses and moments of inertia M.  An integrator is
stable while its step matrix on that network has no eigenvalue above 1 in size.

- A column of four steel spheres resting on the floor: its K and C written out contact
  by contact (Hertz normal springs linearised at the static overlaps, slip springs,
  both dashpots, each contact's rotation lever r), its critical step found from the step
  matrix of each integrator (velocity Verlet with its forces at the half-step
  velocities, RK4), and the kernel run at 2 % below and above it from rest with a
  small random spin: below, the spin stays where it was; above, it grows by more
  than 1e5 within 600 steps.  This is what the stable step rests on: the kernel's
  contacts are that network, and each integrator's limit is its interval on it.
- The stiffest network equal granules form is their densest packing (12 neighbours a
  sphere in the face-centred cubic lattice, 6 a disc in the hexagonal one), whose
  fastest mode turns every granule the same way.  Its frequency over one contact's,
  found here from the eigenvalues of periodic lattices, with the dashpots' damping of
  that mode and each integrator's interval there, gives the kernel's stable step less
  its margin of 1.25: the kernel's number is checked against it.
"""

import functools
import itertools
import re
import warnings

import numpy as np
import pytest

import granudamp as gd
from test_spheres import sphere_case

COLUMN = 4
SLIP_MARGIN = 1.25


def skew(n):
    """[n]x: skew(n) @ w = n x w."""
    return np.array([[0.0, -n[2], n[1]], [n[2], 0.0, -n[0]], [-n[1], n[0], 0.0]])


# ------------------------------------------------------------- the step matrices

def verlet_radius(A, B, h):
    """Largest |eigenvalue| of one velocity Verlet step of x'' = -A x - B x' (A = M^-1 K,
    B = M^-1 C), on the state (x, v, a): half kick, drift, forces at the new positions
    and the half-step velocities, half kick."""
    n = len(A)
    S = np.zeros((3 * n, 3 * n))
    for k in range(3 * n):
        e = np.zeros(3 * n)
        e[k] = 1.0
        x, v, a = e[:n], e[n:2 * n], e[2 * n:]
        vh = v + h / 2 * a
        x1 = x + h * vh
        a1 = -A @ x1 - B @ vh
        S[:, k] = np.r_[x1, vh + h / 2 * a1, a1]
    return np.abs(np.linalg.eigvals(S)).max()


def rk4_radius(A, B, h):
    """Largest |eigenvalue| of one classical RK4 step of the same system."""
    n = len(A)
    L = h * np.block([[np.zeros((n, n)), np.eye(n)], [-A, -B]])
    P = np.eye(2 * n) + L @ (np.eye(2 * n) + L @ (np.eye(2 * n) / 2 + L @ (
        np.eye(2 * n) / 6 + L / 24)))
    return np.abs(np.linalg.eigvals(P)).max()


RADIUS = {"verlet": verlet_radius, "rk4": rk4_radius}


def critical_step(radius, A, B, lo=1e-9, hi=1e-2):
    """The largest step at which `radius` stays at 1 (a zero-frequency mode is a Jordan
    block whose computed eigenvalues miss 1 by ~1e-8, hence the 1e-6)."""
    for _ in range(80):
        mid = np.sqrt(lo * hi)
        lo, hi = (lo, mid) if radius(A, B, mid) > 1 + 1e-6 else (mid, hi)
    return lo


def oscillator_interval(integrator, zeta):
    """omega dt at which the integrator stops holding x'' + 2 zeta x' + x = 0 [-]."""
    one = np.ones((1, 1))
    return critical_step(RADIUS[integrator], one, 2 * zeta * one, 1e-3, 10.0)


# ------------------------------------------------------------- a column of spheres

def column_case(integrator):
    """Four 5 mm steel spheres to be stacked on the floor of a wide box (the laws of the
    built-in sphere damper: Hertz, a linear dashpot, 'history' friction, e = 0.6, mu =
    0.3), no drive."""
    return sphere_case(**{"granules.number": COLUMN, "run.topology": "general",
                          "run.integrator": integrator, "contact.friction_law": "history",
                          "contact.damping_law": "linear", "contact.restitution_wall": 0.6,
                          "contact.restitution_granule": 0.6, "contact.mu_wall": 0.3,
                          "contact.mu_granule": 0.3, "output.granule_every": 0})


def column_network(info, r, g):
    """Rest heights [m] of the column's spheres, A = M^-1 K and B = M^-1 C on each
    sphere's (u_h, u_v, u_d, theta_h, theta_v, theta_d).  A contact of unit normal n
    (from the lower body to the upper) moves by u_i - u_j + r [n]x (theta_i + theta_j)
    between spheres i above and j below, by u + r [n]x theta against the floor; its
    springs k_n n n' + k_t (1 - n n') and dashpots c_n n n' + c_t (1 - n n') act on that
    motion, k_n = 1.5 k sqrt(delta) the Hertz spring's slope at the overlap that
    carries the spheres above under gravity g [m/s^2]."""
    m, inertia = info["particle_mass"], info["particle_inertia"]
    d_wall = (COLUMN * m * g / info["k_wall"]) ** (2 / 3)
    d_pair = [((COLUMN - 1 - k) * m * g / info["k_granule"]) ** (2 / 3)
              for k in range(COLUMN - 1)]
    heights = [r - d_wall]
    for d in d_pair:
        heights.append(heights[-1] + 2 * r - d)
    up = np.array([0.0, 1.0, 0.0])
    normal, tangent = np.outer(up, up), np.eye(3) - np.outer(up, up)
    K = np.zeros((6 * COLUMN, 6 * COLUMN))
    C = np.zeros_like(K)

    def contact(dofs, B, k_n, c_n, k_t, c_t):
        K[np.ix_(dofs, dofs)] += B.T @ (k_n * normal + k_t * tangent) @ B
        C[np.ix_(dofs, dofs)] += B.T @ (c_n * normal + c_t * tangent) @ B

    contact(np.r_[0:6], np.hstack([np.eye(3), r * skew(up)]),
            1.5 * info["k_wall"] * np.sqrt(d_wall), info["c_wall"], info["kt_wall"],
            info["ct_wall"])
    for j, d in enumerate(d_pair):
        i = j + 1
        contact(np.r_[6 * i:6 * i + 6, 6 * j:6 * j + 6],
                np.hstack([np.eye(3), r * skew(up), -np.eye(3), r * skew(up)]),
                1.5 * info["k_granule"] * np.sqrt(d), info["c_granule"], info["kt_granule"],
                info["ct_granule"])
    m_inv = np.tile([1 / m] * 3 + [1 / inertia] * 3, COLUMN)
    return np.array(heights), m_inv[:, None] * K, m_inv[:, None] * C


def spin_growth(cfg, heights):
    """Largest over the run of the column's kinetic energy over its first [-], the spheres
    stacked at their rest heights and given spins of 1e-6 rad/s (seeded)."""
    st = gd.initial_state(cfg)
    st.z_h = np.full(COLUMN, 0.05)
    st.z_d = np.full(COLUMN, 0.05)
    st.z_v = heights.copy()
    st.pairs = np.array([[k, k + 1] for k in range(COLUMN - 1)])
    st.xi_pair = np.zeros((COLUMN - 1, 3))
    st.pair_reference = np.column_stack([st.z_h, st.z_v, st.z_d])
    rng = np.random.default_rng(7)
    for name in ("omega_h", "omega_v", "omega"):
        setattr(st, name, 1e-6 * rng.standard_normal(COLUMN))
    with warnings.catch_warnings():     # the ledger's warning of a run that blows up
        warnings.simplefilter("ignore", RuntimeWarning)
        res = gd.simulate(cfg, st, progress=False)
    ke = np.asarray(res.energy["kinetic_translation"]) + np.asarray(res.energy["kinetic_rotation"])
    return ke.max() / ke[0]


@pytest.mark.parametrize("integrator", ["verlet", "rk4"])
def test_a_column_of_spheres_holds_below_its_networks_critical_step_and_blows_up_above(integrator):
    cfg = column_case(integrator)
    heights, A, B = column_network(cfg.validate(), cfg.granules.radius, cfg.run.gravity)
    dt_c = critical_step(RADIUS[integrator], A, B)
    w_max = np.sqrt(np.linalg.eigvals(A).real.max())
    assert 1.0 < dt_c * w_max < 3.0          # a damped interval, Verlet's below 2, RK4's 2.8
    growth = {}
    for factor in (0.98, 1.02):
        run = column_case(integrator)
        run.run.dt = factor * dt_c
        run.run.allow_unstable_dt = True
        run.run.duration = 600 * run.run.dt
        run.run.output_every = 1
        growth[factor] = spin_growth(run, heights)
    assert growth[0.98] < 1.5, growth
    assert growth[1.02] > 1e5, growth


# ------------------------------------------------------------- the densest packings

def lattice_factor(points, wrap, lever, inertia_ratio):
    """sqrt(largest eigenvalue) of a periodic lattice of unit-mass granules of radius
    `lever` touching at unit distance (wrap: a separation to its nearest image), slip
    springs k_t = 1 only, I = inertia_ratio m r^2, over one pair's sqrt(k_t d/m_eff)
    (m_eff = 1/2, d = 1 + m r^2/I): the densest network's frequency over one contact's."""
    n, dim = points.shape
    dofs = 6 if dim == 3 else 3
    K = np.zeros((n * dofs, n * dofs))
    for i, j in itertools.combinations(range(n), 2):
        d = wrap(points[i] - points[j])
        if np.linalg.norm(d) > 1 + 1e-9:
            continue
        nrm = d / np.linalg.norm(d)
        if dim == 3:      # the slip: the tangential part of u_i - u_j + r [n]x (theta_i + theta_j)
            B = (np.eye(3) - np.outer(nrm, nrm)) @ np.hstack(
                [np.eye(3), lever * skew(nrm), -np.eye(3), lever * skew(nrm)])
        else:             # t . (u_i - u_j) + r (theta_i + theta_j)
            t = np.array([-nrm[1], nrm[0]])
            B = np.r_[t, lever, -t, lever][None, :]
        idx = np.r_[dofs * i:dofs * (i + 1), dofs * j:dofs * (j + 1)]
        K[np.ix_(idx, idx)] += B.T @ B
    inertia = inertia_ratio * lever**2
    m_inv = np.tile([1.0] * dim + [1 / inertia] * (dofs - dim), n)
    lam = np.linalg.eigvalsh(np.sqrt(m_inv)[:, None] * K * np.sqrt(m_inv)[None, :]).max()
    d = 1 + lever**2 / inertia
    return np.sqrt(lam / (d / 0.5))


@functools.cache
def fcc_factor():
    """Spheres (I = 0.4 m r^2) in a periodic face-centred cubic lattice, 2 x 2 x 2 cells."""
    cells, a = 2, np.sqrt(2)
    basis = np.array([[0, 0, 0], [0, .5, .5], [.5, 0, .5], [.5, .5, 0]])
    pts = np.array([np.array(c) + b for c in itertools.product(range(cells), repeat=3)
                    for b in basis]) * a
    side = cells * a
    return lattice_factor(pts, lambda d: d - side * np.round(d / side), 0.5, 0.4)


@functools.cache
def hex_factor():
    """Discs (I = 0.5 m r^2) in a periodic hexagonal lattice, 6 x 6 in a rhombic cell."""
    cells = 6
    frame = np.array([[1.0, 0.5], [0.0, np.sqrt(3) / 2]]) * cells
    pts = np.array([frame @ [i / cells, j / cells] for i in range(cells) for j in range(cells)])

    def wrap(d):
        s = np.linalg.solve(frame, d)
        return frame @ (s - np.round(s))
    return lattice_factor(pts, wrap, 0.5, 0.5)


def test_the_densest_packings_fastest_slip_mode_turns_every_granule_the_same_way():
    """f^2 = z (d - 1) c/d: 12 x 2.5 x (2/3)/3.5 for spheres, 6 x 2 x 1/3 for discs."""
    assert fcc_factor() == pytest.approx(np.sqrt(40 / 7), rel=1e-9)
    assert hex_factor() == pytest.approx(2.0, rel=1e-9)


def slip_cases():
    """Cases whose stable step the slip springs set: the built-in sphere damper, the same
    with walls that restitute 0.2 (their slip spring damped past critical in the densest
    network), and the paper's discs with slip springs ten times stiffer than their
    default."""
    spheres = gd.builtin_case("spheres", 3.0)
    soft_walls = gd.builtin_case("spheres", 3.0)
    soft_walls.contact.restitution_wall = 0.2
    discs = gd.default_config(total_mass=3.0)
    discs.contact.tangential_stiffness_ratio = 10 * discs.contact.tangential_stiffness_ratio
    return {"spheres": (spheres, fcc_factor(), 3.5),
            "walls e = 0.2": (soft_walls, fcc_factor(), 3.5),
            "discs": (discs, hex_factor(), 3.0)}


@pytest.mark.parametrize("integrator", ["verlet", "rk4"])
@pytest.mark.parametrize("bed", ["spheres", "walls e = 0.2", "discs"])
def test_the_kernels_stable_step_is_the_densest_networks_less_its_margin(bed, integrator):
    """Each law's slip spring-mass (k_t, m_t = m_eff/d, c_t; m_eff = m at a wall, m/2
    between equal granules) in the densest network: its mode f times faster and f times
    more damped; the step the integrator allows the slowest-held of them, less 1.25."""
    cfg, f, d = slip_cases()[bed]
    cfg.run.integrator = integrator
    cfg.run.dt = 0.0
    info = cfg.validate()
    m = info["particle_mass"]
    steps = []
    for side, m_eff in (("wall", m), ("granule", m / 2)):
        kt, ct, m_t = info[f"kt_{side}"], info[f"ct_{side}"], m_eff / d
        w, zeta = np.sqrt(kt / m_t), ct / (2 * np.sqrt(kt * m_t))
        steps.append(oscillator_interval(integrator, f * zeta) / (f * w))
    expected = min(steps) / SLIP_MARGIN
    contacts = info["contact_time"] / (3.0 if integrator == "rk4" else 5.0)
    assert expected < contacts                  # the slip springs set it here
    assert info["dt_stable"] == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("integrator", ["verlet", "rk4"])
@pytest.mark.parametrize("xt", [0.0, 1.0])
@pytest.mark.parametrize("v_ref", [0.1, 0.005])
def test_a_mindlin_spring_sets_its_network_at_the_reference_impact_and_one_contact_at_the_fastest(
        integrator, xt, v_ref):
    """Hooke's normal spring, a linear dashpot c and Mindlin's slip spring k_t = 8 G*
    sqrt(R delta), c_t = x_t c: k_t at the peak of the reference impact (info's k_t) in
    the densest network, and alone (f = 1) at the peak of the fastest impact v*, where
    Hooke's overlap is v* sqrt(m_eff/k), so k_t is sqrt(v*/v_ref) times stiffer.  Without
    a dashpot, at the case's v_ref (0.1 m/s) the network binds; at 0.005 m/s, v*/v_ref >
    f^4 and the lone contact at v* does."""
    cfg = gd.builtin_case("spheres", 3.0)
    cfg.contact.reference_velocity = v_ref
    cfg.contact.normal_law = "hooke"
    cfg.contact.friction_law = "mindlin"
    cfg.contact.tangential_damping_factor = xt
    cfg.run.integrator = integrator
    cfg.run.dt = 0.0
    info = cfg.validate()
    f, d, m = fcc_factor(), 3.5, info["particle_mass"]
    stiffer = np.sqrt(info["impact_velocity"] / cfg.contact.reference_velocity)
    steps = {}
    for side, m_eff in (("wall", m), ("granule", m / 2)):
        m_t, c_t = m_eff / d, xt * info[f"c_{side}"]
        for mode, factor, kt in (("network", f, info[f"kt_{side}"]),
                                 ("alone", 1.0, stiffer * info[f"kt_{side}"])):
            w, zeta = np.sqrt(kt / m_t), c_t / (2 * np.sqrt(kt * m_t))
            steps[side, mode] = oscillator_interval(integrator, factor * zeta) / (factor * w)
    expected = min(steps.values()) / SLIP_MARGIN
    if xt == 0.0:                       # (heavy dashpots hold the network back more)
        assert min(steps, key=steps.get)[1] == ("network" if v_ref == 0.1 else "alone")
    assert expected < info["contact_time"] / (3.0 if integrator == "rk4" else 5.0)
    assert info["dt_stable"] == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("case, limit", [("paper", "the contacts' limit"),
                                         ("spheres", "the slip springs' limit")])
def test_a_refused_step_names_the_limit_that_sets_the_stable_step(case, limit):
    """A run.dt above the stable step is refused with the stable step's number and the one
    limit that sets it: the paper's discs by their contacts (t_c/3 under RK4, the number
    the message gives equal to t_c over the divisor it names), the sphere damper by its
    slip springs."""
    cfg = gd.builtin_case(case, total_mass=2.0)
    info = cfg.replace(run__dt=0.0).validate()
    cfg.run.dt = 1.5 * info["dt_stable"]
    with pytest.raises(gd.ConfigError) as caught:
        cfg.validate()
    text = str(caught.value)
    assert f"set by {limit}:" in text, text
    quoted = float(re.search(r"above the stable step (\S+) s,", text).group(1))
    assert quoted == pytest.approx(info["dt_stable"], rel=1e-5)
    assert text.count("limit") == 1 + text.count("limits")      # one limit named, no list
    if limit == "the contacts' limit":
        t_c, divisor = re.search(r"contact time (\S+) s at the impact speed \S+ m/s over (\S+) ",
                                 text).groups()
        assert float(t_c) / float(divisor) == pytest.approx(info["dt_stable"], rel=1e-5)
        assert float(t_c) == pytest.approx(info["contact_time"], rel=1e-5)
