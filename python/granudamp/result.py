"""Simulation results: named arrays, the energy ledger, HDF5 round trip.

The HDF5 layout is :mod:`granudamp.resultfile`'s, the one ``granudamp-solve``
writes through the HDF5 Fortran API (``fortran/gd_hdf5.f90``); :func:`load` reads
both writers' files, granule arrays when they are used.
"""

from __future__ import annotations

import errno
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .progress import counted
from . import kernel
from .closure import CLOSURE_LIMIT, closure_warning
from .units import estimate_units
from .config import Config
from .resultfile import (FORMAT, FileArray, ResultWriter, append_run, case_particles, damaged,
                         granule_columns, open_result, read_particles, read_state)

__all__ = ["State", "Result", "load", "FORMAT", "write_replicas", "load_replicas",
           "mark_replica", "replica_of", "CLOSURE_LIMIT", "closure_warning"]

@dataclass
class State:
    """An editable state of the system (SI units).

    ``x_m`` [m], ``v_m`` [m/s]: container; per granule ``z_h z_v`` [m],
    ``theta`` [rad], ``v_h v_v`` [m/s], ``omega`` [rad/s] (counter-clockwise
    positive); for spheres (3-D) also ``z_d`` [m], ``v_d`` [m/s] and the angular
    velocity about x and y, ``omega_h``, ``omega_v`` [rad/s] (``omega``: about z), and
    no ``theta`` (None: spheres keep no orientation); ``ledger`` [J]: the energy
    accumulators (input, primary_damper,
    normal_wall, normal_granule, friction_wall, friction_granule); ``step``:
    excitation steps already taken (t = step*dt).  Contact history of
    ``friction_law = 'history'``: ``xi_wall`` [m] (granule x [bottom, lid, left,
    right]; spheres granule x [bottom, lid, left or the bore, right, front, back] x
    3) and ``xi_pair`` [m] for the granule pairs ``pairs`` (0-based, i < j; spheres:
    pair x 3);
    ``impulse`` [N s]: int F cos(w t) dt and int F sin(w t) dt of the granules' force on
    the container along its axis, since the start of the excitation;
    ``pairs = None`` lets the kernel make the list (lattice: the grid neighbours);
    ``pair_reference`` [m] (granule x [z_h, z_v], spheres [z_h, z_v, z_d]): the
    positions at the list's last
    build, which the kernel's displacement test measures from (``None``: rebuild the
    list before the first step); ``kick``: under ``run.integrator = 'verlet'``, the
    rates of the last force evaluation that the next step's first half kick uses
    (``None``: evaluated before the first step; set it to None after editing the
    positions or velocities of a state that has one).  Rolling and twisting resistance
    (``contact.rolling_law``, ``contact.twisting_law``) keep springs of their own at
    every contact, beside the slip spring: ``xi_roll_wall``, ``xi_roll_pair`` [m] and
    ``xi_twist_wall``, ``xi_twist_pair`` [rad] (None when the case has no such law).

    Attributes
    ----------
    x_m : float
        Container displacement along the primary's axis [m].
    v_m : float
        Container velocity [m/s].
    z_h, z_v : numpy.ndarray
        Horizontal and vertical position of each granule's centre [m].
    theta : numpy.ndarray or None
        Rotation of each granule, counter-clockwise positive [rad]; None for spheres.
    v_h, v_v : numpy.ndarray
        Horizontal and vertical velocity of each granule [m/s].
    omega : numpy.ndarray
        Angular velocity of each granule about z, counter-clockwise positive [rad/s].
    ledger : numpy.ndarray
        Energy accumulators: input, primary_damper, normal_wall, normal_granule,
        friction_wall, friction_granule [J].
    impulse : numpy.ndarray
        ``int F cos(w t) dt`` and ``int F sin(w t) dt`` of the granules' force on the
        container along its axis since the start of the excitation [N s].
    step : int
        Excitation steps already taken (``t = step * dt``) [-].
    xi_wall : numpy.ndarray or None
        Slip displacement of each granule's contact with [bottom, lid, left, right] [m]
        (spheres: shape (n, slots, 3), a vector at each wall slot: six in a box, three
        in a bore, [bottom, lid, the curved wall]).
    pairs : numpy.ndarray or None
        The pair list, 0-based ``(i, j)`` with ``i < j``; None: the kernel makes it.
    xi_pair : numpy.ndarray or None
        Slip displacement of each pair on the list [m] (spheres: shape (pairs, 3)).
    pair_reference : numpy.ndarray or None
        Positions ``[z_h, z_v]`` (spheres ``[z_h, z_v, z_d]``) of each granule at the
        list's last build [m].
    kick : numpy.ndarray or None
        Velocity Verlet only: d v_m/dt [m/s^2], then the rates of v_h, v_v [m/s^2],
        omega [rad/s^2] (spheres: of v_h, v_v, v_d, omega_h, omega_v, omega), the
        ledger [W] and the integrals [N] at the last force evaluation; None (or NaN):
        evaluated before the next step.
    z_d, v_d : numpy.ndarray or None
        Spheres: depth position [m] and velocity [m/s] of each granule; None for discs.
    omega_h, omega_v : numpy.ndarray or None
        Spheres: angular velocity about x and y [rad/s]; None for discs.
    xi_roll_wall, xi_roll_pair : numpy.ndarray or None
        Rolling resistance (``contact.rolling_law``): the rolling spring of each granule's
        contact at each wall slot and of each pair on the list [m], R_eff times the
        relative angle rolled; shapes as ``xi_wall`` and ``xi_pair`` (discs: one entry a
        contact, about z; spheres: a vector of three in the contact's tangent plane).
        None when the case has no rolling resistance.
    xi_twist_wall, xi_twist_pair : numpy.ndarray or None
        Twisting resistance (``contact.twisting_law``, spheres): the twisting spring of each
        contact [rad], the relative turn about the contact's normal; shapes (n, slots) and
        (pairs,).  None when the case has no twisting resistance.
    """

    x_m: float
    v_m: float
    z_h: np.ndarray
    z_v: np.ndarray
    theta: np.ndarray | None
    v_h: np.ndarray
    v_v: np.ndarray
    omega: np.ndarray
    ledger: np.ndarray = field(default_factory=lambda: np.zeros(kernel.N_LEDGER))
    impulse: np.ndarray = field(default_factory=lambda: np.zeros(kernel.N_IMPULSE))
    step: int = 0
    xi_wall: np.ndarray | None = None
    pairs: np.ndarray | None = None
    xi_pair: np.ndarray | None = None
    pair_reference: np.ndarray | None = None
    kick: np.ndarray | None = None
    z_d: np.ndarray | None = None
    v_d: np.ndarray | None = None
    omega_h: np.ndarray | None = None
    omega_v: np.ndarray | None = None
    xi_roll_wall: np.ndarray | None = None
    xi_roll_pair: np.ndarray | None = None
    xi_twist_wall: np.ndarray | None = None
    xi_twist_pair: np.ndarray | None = None

    @property
    def n(self) -> int:
        return int(np.size(self.z_h))

    @property
    def dimension(self) -> int:
        """2 for discs, 3 for spheres (a state with ``z_d``)."""
        return 2 if self.z_d is None else 3

    def pack(self, info: dict, config: Config | None = None):
        """(y, pairs (2, capacity) 1-based, pairs in use) for the kernel, in the layout of
        the case of derived quantities `info` (granudamp.kernel.state_layout); `config`
        is not needed (the layout is the kernel's) and is accepted for callers that have it."""
        n = self.n
        dim = int(round(float(info.get("dimension", 2))))
        if dim != self.dimension:
            have = "spheres (3-D: it has z_d)" if self.dimension == 3 else "discs (2-D)"
            raise ValueError(f"the state is of {have} but the case's granules move in "
                             f"{dim}-D (granules.shape)")
        if dim == 3 and self.theta is not None:
            raise ValueError("State.theta is set, but spheres keep no orientation: a "
                             "sphere's state has theta = None (its spin is omega_h, omega_v, "
                             "omega)")
        missing = [k for k in ("v_d", "omega_h", "omega_v")
                   if dim == 3 and getattr(self, k) is None]
        if missing:
            raise ValueError(f"State.{missing[0]} is None: a sphere's state needs z_d, v_d, "
                             "omega_h and omega_v (one entry per granule)")
        if n != info["number"]:
            raise ValueError(f"the state has {counted(n, 'granule')} but the case needs {info['number']}")
        at = kernel.state_layout(info)
        cap, hist, slots = at.capacity, at.hist, at.wall_slots
        y = np.zeros(at.size)
        y[at["x_m"]] = float(self.x_m)
        y[at["v_m"]] = float(self.v_m)
        for name in kernel.granule_names(dim):
            p = np.atleast_1d(np.asarray(getattr(self, name), dtype=float)).ravel()
            if p.size != n:
                raise ValueError(f"State.{name} has {counted(p.size, 'entry')}, expected {n} (one per granule)")
            y[at[name]] = p
        for name, size in (("ledger", kernel.N_LEDGER), ("impulse", kernel.N_IMPULSE)):
            v = np.asarray(getattr(self, name), dtype=float).ravel()
            if v.size != size:
                raise ValueError(f"State.{name} has {counted(v.size, 'entry')}, expected {size}")
            y[at[name]] = v
        wall_shape = (n, slots) if dim == 2 else (n, slots, hist)
        xw = (np.zeros(wall_shape) if self.xi_wall is None
              else np.asarray(self.xi_wall, dtype=float))
        if xw.shape != wall_shape:
            raise ValueError(f"State.xi_wall has shape {xw.shape}, expected {wall_shape}")
        y[at["xi_wall"]] = xw.ravel()
        self._check_torque_fields(at)
        ref = (np.full((n, dim), np.nan) if self.pair_reference is None
               else np.asarray(self.pair_reference, dtype=float))
        if ref.shape != (n, dim):
            raise ValueError(f"State.pair_reference has shape {ref.shape}, expected ({n}, {dim})")
        for k, name in enumerate(("ref_h", "ref_v", "ref_d")[:dim]):
            y[at[name]] = ref[:, k]
        pairs = np.zeros((2, cap), dtype=np.int32, order="F")
        xp = np.zeros((cap, hist))
        torque_walls = np.zeros((n, slots, at.n_torque))     # the torque laws' records
        torque_pairs = np.zeros((cap, at.n_torque))
        for part, sl in at.parts.items():
            value = getattr(self, part + "_wall")
            if value is not None:
                shape = _part_shape((n, slots), sl)
                value = np.asarray(value, dtype=float)
                if value.shape != shape:
                    raise ValueError(f"State.{part}_wall has shape {value.shape}, expected {shape}")
                torque_walls[:, :, sl] = value.reshape(n, slots, sl.stop - sl.start)
        npairs = 0
        if self.pairs is not None:
            pr = np.asarray(self.pairs, dtype=np.int64).reshape(-1, 2)
            npairs = len(pr)
            if npairs > cap:
                raise ValueError(f"State.pairs has {counted(npairs, 'pair')}, more than the capacity {cap}")
            if npairs and (pr.min() < 0 or pr.max() >= n or np.any(pr[:, 0] >= pr[:, 1])):
                raise ValueError("State.pairs must hold 0-based granule pairs (i, j) with i < j < n")
            order = np.lexsort((pr[:, 1], pr[:, 0]))
            pairs[:, :npairs] = pr[order].T + 1
            if self.xi_pair is not None:
                xp[:npairs] = np.asarray(self.xi_pair, dtype=float).reshape(-1, hist)[order]
            for part, sl in at.parts.items():
                value = getattr(self, part + "_pair")
                if value is not None:
                    shape = _part_shape((npairs,), sl)
                    value = np.asarray(value, dtype=float)
                    if value.shape != shape:
                        raise ValueError(f"State.{part}_pair has shape {value.shape}, expected "
                                         f"{shape} (one a pair of State.pairs)")
                    torque_pairs[:npairs, sl] = value.reshape(npairs, sl.stop - sl.start)[order]
        y[at["xi_pair"]] = xp.ravel()
        if at.n_torque:
            y[at["torque_wall"]] = torque_walls.ravel()
            y[at["torque_pair"]] = torque_pairs.ravel()
        k_size = at["kick"].stop - at["kick"].start
        if k_size:                                                   # velocity Verlet
            kick = (np.full(k_size, np.nan) if self.kick is None
                    else np.asarray(self.kick, dtype=float).ravel())
            if kick.size != k_size:
                raise ValueError(f"State.kick has {counted(kick.size, 'entry')}, expected {k_size}")
            y[at["kick"]] = kick
        if y.size != info["state_size"]:
            raise ValueError(f"the state has {counted(y.size, 'entry')} but the case needs "
                             f"{info['state_size']}")
        return y, pairs, np.array(npairs, dtype=np.int32)

    @classmethod
    def unpack(cls, y: np.ndarray, pairs: np.ndarray, npairs: int, info: dict,
               step: int = 0) -> "State":
        """The state of a kernel state vector y of the case of derived quantities `info`
        (its layout: granudamp.kernel.state_layout), with the pair list `pairs` (2,
        capacity), 1-based, of which `npairs` are in use, after `step` excitation steps."""
        y = np.asarray(y, dtype=float)
        npairs = int(npairs)
        at = kernel.state_layout(info)
        if y.size != at.size:
            raise ValueError(f"the state vector has {counted(y.size, 'entry')} but the case's layout "
                             f"{at.size}")
        n, cap, hist, slots, dim = at.n, at.capacity, at.hist, at.wall_slots, at.dimension
        kick = y[at["kick"]].copy() if at["kick"].stop > at["kick"].start else None
        refs = ("ref_h", "ref_v", "ref_d")[:dim]
        xi_pair = y[at["xi_pair"]].reshape(cap, hist)[:npairs].copy()
        granule = {k: y[at[k]].copy() for k in kernel.granule_names(dim)}
        if dim == 3:
            granule["theta"] = None
        if at.n_torque:        # the torque laws' records, part by part (kernel.Layout.parts)
            walls = y[at["torque_wall"]].reshape(n, slots, at.n_torque)
            records = y[at["torque_pair"]].reshape(cap, at.n_torque)[:npairs]
            for part, sl in at.parts.items():
                one = sl.stop - sl.start == 1
                granule[part + "_wall"] = (walls[:, :, sl.start] if one else walls[:, :, sl]).copy()
                granule[part + "_pair"] = (records[:, sl.start] if one else records[:, sl]).copy()
        return cls(x_m=float(y[at["x_m"]][0]), v_m=float(y[at["v_m"]][0]),
                   ledger=y[at["ledger"]].copy(), impulse=y[at["impulse"]].copy(),
                   step=int(step),
                   xi_wall=y[at["xi_wall"]].reshape((n, slots) if dim == 2 else
                                                    (n, slots, hist)).copy(),
                   pairs=(np.asarray(pairs)[:, :npairs].T - 1).astype(np.int64),
                   xi_pair=xi_pair.ravel() if dim == 2 else xi_pair,
                   pair_reference=np.column_stack([y[at[k]] for k in refs]),
                   kick=kick, **granule)

    def _check_torque_fields(self, at) -> None:
        """A torque law's spring set on a state whose case has no such law is refused."""
        for part, law in (("xi_roll", "rolling_law"), ("xi_twist", "twisting_law")):
            for where in ("_wall", "_pair"):
                value = getattr(self, part + where)
                if part not in at.parts and value is not None and np.any(np.asarray(value) != 0):
                    raise ValueError(f"State.{part}{where} is set but the case has no "
                                     f"contact.{law}: set it to None")

    def copy(self) -> "State":
        import copy as _copy

        return _copy.deepcopy(self)


def _part_shape(lead: tuple, sl: slice) -> tuple:
    """The shape of a torque record's part `sl` over the contacts `lead`: one entry a
    contact as `lead` itself, a vector as `lead` + (entries,)."""
    size = sl.stop - sl.start
    return lead if size == 1 else (*lead, size)


@dataclass
class Result:
    """One run: 1-D series, 2-D granule arrays ``[sample, granule]``, energy ledger.

    Series (SI): ``t`` [s] (excitation time), ``x_b xd_b xdd_b`` base motion
    (zero for ``drive = 'container'``), ``x_m xd_m xdd_m`` the container along the
    primary's axis (x, or y for ``direction = 'vertical'``; ``xdd_m`` from Eq. 1 at
    each sample, or the prescribed motion), ``F_gx``, ``F_gy`` [N] force of the
    granules on the container.  Granule arrays hold
    the snapshots kept (``output.granule_every``): at the samples
    ``granule_index``, times ``granule_t``.  ``energy`` maps
    names to 1-D arrays [J]: ``input`` (work of the base), ``dissipated``,
    ``stored`` and the breakdown (see ``resultfile.ENERGY_UNITS``);
    ``stored - stored[0] = input - dissipated`` to integration accuracy.

    Attributes
    ----------
    config : Config
        The case as it was run.
    series : dict of numpy.ndarray
        The 1-D series above, one value per sample (SI units as listed).
    granules : dict of numpy.ndarray or FileArray
        The kernel's snapshot columns (:attr:`granule_names`) at each snapshot, shape
        ``[snapshot, granule]``: for discs (2-D) ``z_h z_v`` [m], ``theta`` [rad],
        ``v_h v_v`` [m/s], ``omega`` [rad/s] (counter-clockwise positive); for spheres
        (3-D) ``z_h z_v z_d`` [m], ``v_h v_v v_d`` [m/s] and ``omega_h omega_v omega``
        [rad/s], the angular velocity about x, y and z.
    energy : dict of numpy.ndarray
        The energy ledger at each sample [J].
    info : dict
        Derived quantities of the case (Hertz constants, ``dt`` [s], sizes, estimates;
        units in ``granudamp.kernel.units('info')``).
    final_state : State
        The state at the last sample, to continue from.
    namelist : str
        The namelist text of the run as it was done.
    settle_time_used : float
        Time the bed took to settle before the excitation [s].
    settle_kinetic_ratio : float
        The granules' kinetic energy when settling ended over sum(m_i g r_i), the energy
        of lifting each granule by its radius [-]: above 0.1 the bed was still moving
        (the run said so); 0 for a run that did not settle its own bed (one started from
        a given state, as replicas are: they settle before it, and warn there).
    lattice_violations : int
        Samples at which non-neighbours overlapped under ``topology = 'lattice'`` [-].
    interrupted : bool
        The run was stopped (Ctrl-C, or a kill of the writer) before its end.
    error : str
        Why the run failed, or empty.
    granule_index : numpy.ndarray
        Sample index of each granule snapshot [-].
    precision : float
        Requested ``xi_error / xi`` (nan: a run of fixed length) [-].
    precision_reached : bool or None
        Whether that precision was reached; None when none was requested.
    max_cycles : int or None
        Longest run allowed for the precision [cycles].
    particles : dict of numpy.ndarray
        Each granule's ``radius`` [m], ``mass`` [kg] and ``inertia`` (moment of inertia)
        [kg m^2], shape ``[granule]`` (also as :attr:`radius`, :attr:`mass`,
        :attr:`inertia`).
    """

    config: Config
    series: dict
    granules: dict
    energy: dict
    info: dict
    final_state: State
    namelist: str = ""
    settle_time_used: float = 0.0
    settle_kinetic_ratio: float = 0.0
    lattice_violations: int = 0
    interrupted: bool = False
    error: str = ""
    #: the signal that stopped the run in this process (2: SIGINT, 15: SIGTERM), 0 if
    #: none did; the file records only that the run was interrupted
    stopped_by: int = 0
    granule_index: np.ndarray | None = None   #: sample index of each granule snapshot
    precision: float = float("nan")           #: requested xi_error / xi (nan: fixed length) [-]
    precision_reached: bool | None = None     #: None: no precision was requested
    max_cycles: int | None = None             #: longest run allowed for the precision
    signal_file: str = ""                     #: absolute path of the measured drive read
    signal_sha256: str = ""                   #: SHA-256 (hex) of that file's bytes
    #: a run of ``replicas > 1``: its :class:`~granudamp.replicas.ReplicaSet` (this result
    #: is replica 0); None for a single run
    replicas: object = None
    #: each granule's radius [m], mass [kg], inertia [kg m^2]; None: the case's equal discs
    particles: dict | None = None

    def __post_init__(self):
        if self.particles is None:
            self.particles = case_particles(self.config, self.info)
        if self.granule_index is None:          # snapshots at samples 0, ge, 2 ge, ...
            ge = int(self.info.get("granule_every", 1))
            count = len(next(iter(self.granules.values()))) if self.granules else 0
            self.granule_index = np.arange(count, dtype=np.int64) * max(ge, 1)

    @property
    def granule_t(self) -> np.ndarray:
        """Times of the granule snapshots [s]."""
        return self.series["t"][self.granule_index]

    def __getattr__(self, name):
        # t, x_m, ..., z_h, ... as attributes
        for d in ("series", "granules"):
            store = self.__dict__.get(d)
            if store is not None and name in store:
                return store[name]
        raise AttributeError(name)

    @property
    def n(self) -> int:
        return int(self.info["number"])

    @property
    def dimension(self) -> int:
        """Dimensions the granules move in: 2 (discs) or 3 (spheres) [-]."""
        return int(round(float(self.info.get("dimension", 2))))

    @property
    def granule_names(self) -> list[str]:
        """The snapshot columns of this run, in the kernel's order."""
        return granule_columns(self.info)

    @property
    def radius(self) -> np.ndarray:
        """Each granule's radius [m]."""
        return self.particles["radius"]

    @property
    def mass(self) -> np.ndarray:
        """Each granule's mass [kg]."""
        return self.particles["mass"]

    @property
    def inertia(self) -> np.ndarray:
        """Each granule's moment of inertia [kg m^2] (about its axis for discs; any axis
        through its centre for spheres)."""
        return self.particles["inertia"]

    @property
    def complete(self) -> bool:
        return not self.interrupted and not self.error and len(self.t) == self.info["nsamples"]

    def then(self, rest: "Result") -> "Result":
        """This run followed by `rest`, its continuation from ``self.final_state``."""
        if len(self.t) and len(rest.t) and rest.t[0] != self.t[-1]:
            raise ValueError("the second result does not continue the first "
                             f"(it starts at t = {rest.t[0]:.9g} s, the first ends at {self.t[-1]:.9g} s)")
        skip = 1 if len(self.t) and len(rest.t) else 0
        join = lambda a, b, s: {k: np.concatenate([a[k], b[k][s:]]) for k in a}  # noqa: E731
        # the shared sample's snapshot (if kept) is in both: keep the first one
        gskip = int(skip and len(rest.granule_index) and rest.granule_index[0] == 0
                    and len(self.granule_index) and self.granule_index[-1] == len(self.t) - 1)
        offset = len(self.t) - skip
        return Result(config=rest.config, series=join(self.series, rest.series, skip),
                      granules=join(self.granules, rest.granules, gskip),
                      energy=join(self.energy, rest.energy, skip), info=rest.info,
                      final_state=rest.final_state, namelist=rest.namelist,
                      settle_time_used=self.settle_time_used,
                      settle_kinetic_ratio=self.settle_kinetic_ratio,
                      lattice_violations=self.lattice_violations + rest.lattice_violations,
                      interrupted=rest.interrupted, error=rest.error,
                      granule_index=np.concatenate([self.granule_index,
                                                    rest.granule_index[gskip:] + offset]),
                      precision=rest.precision, precision_reached=rest.precision_reached,
                      max_cycles=rest.max_cycles, signal_file=rest.signal_file,
                      signal_sha256=rest.signal_sha256, particles=rest.particles)

    @property
    def energy_closure(self) -> float:
        """max |E(t) - E(0) - (W_in - D)| over the run, divided by the larger of |W_in| and
        D over the run [-] (nan when neither moved beyond 1e-9 of the stored energy, as in
        an elastic bounce): how far the ledger's dissipation can be from what the motion
        lost (D: a run without input, a bed coming to rest)."""
        e = self.energy
        if not len(e["input"]):
            return float("nan")
        scale = max(abs(float(e[k][-1] - e[k][0])) for k in ("input", "dissipated"))
        # nothing booked beyond rounding (an elastic bounce, a granule at rest): no closure
        if not scale > 1e-9 * float(np.abs(e["stored"]).max()):
            return float("nan")
        return float(np.abs(self.energy_residual()).max() / scale)

    @property
    def closure_ok(self) -> bool:
        """The ledger closes within CLOSURE_LIMIT (True when there is nothing to close)."""
        return not self.energy_closure > CLOSURE_LIMIT

    def energy_residual(self) -> np.ndarray:
        """(E(t) - E(0)) - (W_in - D) [J]: zero to integration accuracy."""
        e = self.energy
        return (e["stored"] - e["stored"][0]) - (e["input"] - e["input"][0]) + (
            e["dissipated"] - e["dissipated"][0])

    # ------------------------------------------------------------ HDF5
    def to_hdf5(self, path: str | Path) -> Path:
        """Write the result (granudamp.resultfile's layout, as granudamp-solve writes it),
        aside (``PATH.<pid>.part``, removed if anything fails) and renamed over `path`,
        which is locked meanwhile; returns the path."""
        from .safefile import FileLock, remove_stale_parts

        path = Path(path)
        with FileLock(path):
            remove_stale_parts(path)
            self.write_over(path)
        return path

    def write_over(self, path: str | Path, complete: bool = False,
                   keep_mark: bool = False) -> None:
        """The body of :meth:`to_hdf5` for a caller that holds the lock of `path`: the
        result written aside (``PATH.<pid>.part``) and renamed over `path`; with
        `complete` a run that holds every sample is marked complete (one whose ending
        alone was cut off), with `keep_mark` the replica mark of `path` is kept."""
        from .safefile import part_path

        path = Path(path)
        tmp = part_path(path)
        try:
            w = ResultWriter(tmp, self.config,
                             self.namelist or self.config.to_namelist_text(), self.info,
                             settle_time_used=self.settle_time_used,
                             settle_kinetic_ratio=self.settle_kinetic_ratio,
                             precision=None if np.isnan(self.precision) else self.precision,
                             max_cycles=self.max_cycles, particles=self.particles,
                             signal=(self.signal_file, self.signal_sha256)
                             if self.signal_sha256 else None)
            try:
                append_run(w, self.series, self.energy, self.granules)
                y, pairs, npairs = self.final_state.pack(self.info, self.config)
                w.checkpoint(y, pairs, int(npairs), self.final_state.step)
            except BaseException:
                w.abandon()
                raise
            w.close(interrupted=self.interrupted and not complete, error=self.error,
                    lattice_violations=self.lattice_violations,
                    precision_reached=self.precision_reached)
            if keep_mark:
                carry_replica_mark(path, tmp)
            tmp.replace(path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise


def _attr_str(v) -> str:
    if isinstance(v, bytes):
        return v.decode("utf-8", "replace").rstrip("\x00 ")
    if isinstance(v, np.ndarray):
        return _attr_str(v.item() if v.size == 1 else v.tobytes())
    return str(v).rstrip("\x00 ")


def load(path: str | Path) -> Result:
    """Read a result file written by :meth:`Result.to_hdf5`, a streamed run or
    ``granudamp-solve`` (also one still being written, or killed while it was).

    Series and energy are read at once; the granule arrays are
    :class:`~granudamp.resultfile.FileArray` s, read from the file when used.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such result file")
    try:
        return _load(path)
    except (OSError, KeyError, RuntimeError) as exc:
        if isinstance(exc, OSError) and str(path) in str(exc):
            raise
        from .safefile import io_reason

        raise OSError(getattr(exc, "errno", None) or errno.EIO,
                      f"{path} cannot be read as a result file: {io_reason(exc)} "
                      "(a damaged or unfinished file?)") from None


def _load(path: Path) -> Result:
    with open_result(path) as f:
        fmt = _attr_str(f.attrs.get("format", b""))
        if fmt != FORMAT:
            from .safefile import hdf5_extent

            size, end, writing = hdf5_extent(path)
            if writing or (end is not None and size < end):   # its writer wrote this first
                raise OSError(errno.EIO, f"{path} is truncated ({counted(size, 'byte')}): its root "
                              "attributes are not in it (a copy cut short?)")
            raise ValueError(f"{path} is not a granudamp result file (format attribute {fmt!r})")
        text = _attr_str(f.attrs["namelist"])
        info = {k: f["info"][k][()] for k in f["info"]}
        for k in kernel.INTEGER_INFO:
            if k in info:
                info[k] = int(round(float(info[k])))
        y, pairs, istep, samples, snapshots = read_state(f)
        if samples is None:             # the older layout: every dataset whole
            samples = len(f["series"]["t"])
            snapshots = len(f["granules"]["z_h"]) if "z_h" in f["granules"] else 0
        config = Config.from_namelist_text(text, warn=False)    # warned of when it ran
        if any(k not in info for k in ("wall_slots", "contact_history", "kick_size",
                                       "rolling_history", "twisting_history")):
            for k, v in kernel.prepare(text).items():    # a file written before them
                info.setdefault(k, v)
        particles = read_particles(f, config, info)
        _check_within(path, f, samples, snapshots)
        # the committed samples (a run still writing, or killed, may hold more)
        series = {k: _read(path, f["series"][k], samples) for k in kernel.SERIES
                  if k in f["series"]}
        energy = {k: _read(path, f["energy"][k], samples) for k in f["energy"]}
        granules = {}
        for k in granule_columns(info):
            if k in f["granules"]:
                d = f["granules"][k]
                granules[k] = FileArray(path, f"granules/{k}", (snapshots, *d.shape[1:]),
                                        d.dtype)
        y = _with_pair_reference(y, info)
        res = Result(
            config=config, particles=particles,
            series=series, granules=granules, energy=energy, info=info,
            final_state=State.unpack(y, pairs.T, len(pairs), info, istep),
            namelist=text,
            settle_time_used=float(f.attrs.get("settle_time_used", 0.0)),
            settle_kinetic_ratio=float(f.attrs.get("settle_kinetic_ratio", 0.0)),
            lattice_violations=int(round(float(f.attrs.get("lattice_violations", 0)))),
            interrupted=bool(float(f.attrs.get("interrupted", 0.0))),
            error=_attr_str(f.attrs.get("error", "")),
            precision=float(f.attrs.get("precision", float("nan"))),
            precision_reached=_reached(f.attrs.get("precision_reached", -1.0)),
            max_cycles=int(f.attrs.get("max_cycles", 0)) or None,
            signal_file=_attr_str(f.attrs.get("signal_file", "")),
            signal_sha256=_attr_str(f.attrs.get("signal_sha256", "")),
        )
    return res


def _read(path: Path, d, samples: int) -> np.ndarray:
    """The first `samples` values of the dataset `d` of `path`; a failed checksum says so."""
    try:
        return d[:samples]
    except OSError as exc:
        raise damaged(path, d.name, exc) from None


def _check_within(path: Path, f, samples: int, snapshots: int) -> None:
    """A file its writer left short (a full disk): every committed row must lie in it."""
    from .safefile import check_within, hdf5_extent

    size, end, _ = hdf5_extent(path)
    if end is None or size >= end:
        return
    for group, rows in (("series", samples), ("energy", samples), ("granules", snapshots)):
        for k in f[group]:
            check_within(path, f[group][k], rows)
    for k in f["state"]:
        check_within(path, f["state"][k], 2)


def _with_pair_reference(y: np.ndarray, info: dict) -> np.ndarray:
    """A state vector of a file written before the pair list's reference positions
    (format_version 1, discs) gets them as NaN: the list is rebuilt at the first step."""
    at = kernel.state_layout(info)
    if at.dimension == 2 and y.size == at["xi_pair"].stop:
        y = np.concatenate([y, np.full(2 * at.n, np.nan)])
    return y


def wall_slots(config: Config) -> int:
    """A granule's wall history slots in the state of the case `config` (the kernel's:
    discs 4; spheres 6 in a box, 3 in a bore)."""
    return int(kernel.prepare(config.to_namelist_text())["wall_slots"])


def _reached(v) -> bool | None:
    v = float(v)
    return None if v < 0 else bool(v)


def write_replicas(path: str | Path, replicas) -> None:
    """Add the replicas of a run and their pooled estimates to its result file `path`
    (replica 0's), as the group ``/replicas``::

        /replicas          attrs: replicas R, method, precision (nan: none),
                           precision_reached (-1: no precision), note
            seed [R]       seed of each replica's throw (granules.seed + r)
            file [R]       each replica's result file, relative to this file's folder
                           (each of r >= 1 records ``replica_of``, this file's name,
                           and ``replica``, r: :func:`mark_replica`)
            values/<name>  [R] each replica's estimate (units attribute)
            errors/<name>  [R] its standard error from within that run
            pooled/<name>  scalar, the pooled estimate; attrs error (within and between
                           runs), within_error, between_sd (the same units)
    """

    import h5py

    from .safefile import open_hdf5_write

    path = Path(path)
    rs = replicas
    for r, p in enumerate(rs.paths[1:], start=1):   # each replica's file names the set's
        mark_replica(p, path, r)
    with open_hdf5_write(path, "a") as f:
        if "replicas" in f:
            del f["replicas"]
        g = f.create_group("replicas")
        g.attrs["replicas"] = rs.replicas
        g.attrs["method"] = ("random effects: DerSimonian-Laird between-run variance, "
                             "modified Knapp-Hartung error; ratios from pooled cycle means")
        g.attrs["precision"] = rs.precision
        g.attrs["precision_reached"] = -1.0 if rs.precision_reached is None else float(
            rs.precision_reached)
        g.attrs["note"] = rs.note
        g.create_dataset("seed", data=np.array(rs.seeds, dtype=np.int64)).attrs["units"] = "-"
        files = [path.name] + [Path(p).name for p in rs.paths[1:]]
        g.create_dataset("file", data=np.array(files, dtype=h5py.string_dtype()))
        per = rs.estimates
        for sub in ("values", "errors", "pooled"):
            g.create_group(sub)
        for name, p in rs.pooled.items():
            unit = estimate_units(name)
            v = g["values"].create_dataset(name, data=[d.get(name, (np.nan, np.nan))[0]
                                                       for d in per])
            e = g["errors"].create_dataset(name, data=[d.get(name, (np.nan, np.nan))[1]
                                                       for d in per])
            d = g["pooled"].create_dataset(name, data=float(p.value))
            for ds in (v, e, d):
                ds.attrs["units"] = unit
            d.attrs["error"] = float(p.error)
            d.attrs["within_error"] = float(p.within_error)
            d.attrs["between_sd"] = float(p.between_sd)


def mark_replica(path: str | Path, main: str | Path, replica: int) -> None:
    """Record in the result file `path` of replica `replica` (>= 1) that it belongs to
    the replica set whose main file (replica 0's, with ``/replicas`` once the set is
    done) is `main`, beside it: root attributes ``replica_of`` (`main`'s name) and
    ``replica``."""
    from .safefile import open_hdf5_write, stop_signals_deferred

    with stop_signals_deferred(), open_hdf5_write(path, "a") as f:   # (a cut leaves it
        f.attrs["replica_of"] = Path(main).name                      # unreadable)
        f.attrs["replica"] = int(replica)


def replica_of(path: str | Path) -> tuple[Path, int] | None:
    """(the set's main file, r) when the result file `path` is replica r >= 1 of a
    replica set (:func:`mark_replica`), else None."""
    with open_result(path) as f:
        if "replica_of" not in f.attrs:
            return None
        return Path(path).parent / _attr_str(f.attrs["replica_of"]), int(f.attrs["replica"])


def carry_replica_mark(old: str | Path, new: str | Path) -> None:
    """The new file `new` that is to replace `old` (a replica continued or resumed beside
    itself) keeps `old`'s mark as a replica, if it has one."""
    try:
        mark = replica_of(old)
        if mark is not None:
            mark_replica(new, *mark)
    except (OSError, ValueError, KeyError):     # unreadable, or a full disk: no mark
        pass


def load_replicas(path: str | Path) -> dict | None:
    """The ``/replicas`` group of a result file as a dict (None for a single run):
    ``replicas``, ``seed``, ``file``, ``precision``, ``precision_reached``, ``note``,
    ``values``/``errors`` (name -> array over replicas) and ``pooled`` (name ->
    dict of value, error, within_error, between_sd).  A file whose run is still being
    written opens as :func:`load` opens it (it is a single run until its end)."""
    with open_result(path) as f:
        if "replicas" not in f:
            return None
        g = f["replicas"]
        return {"replicas": int(g.attrs["replicas"]), "seed": g["seed"][()],
                "file": [_attr_str(x) for x in g["file"][()]],
                "precision": float(g.attrs["precision"]),
                "precision_reached": _reached(g.attrs["precision_reached"]),
                "note": _attr_str(g.attrs["note"]),
                "values": {k: g["values"][k][()] for k in g["values"]},
                "errors": {k: g["errors"][k][()] for k in g["errors"]},
                "pooled": {k: {"value": float(d[()]), **{a: float(d.attrs[a]) for a in
                                                        ("error", "within_error", "between_sd")}}
                           for k, d in g["pooled"].items()}}
