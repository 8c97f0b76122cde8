"""The coupled system's response predicted from a damper map, by harmonic balance.

A map is a prescribed-drive sweep (``excitation.drive = 'container'``) of one
granular mass over container accelerations A x frequencies f: the apparent
mass ``M~(A, f) = m_eff - i c_eff / w`` of the damper on its own
(:mod:`granudamp.apparent_mass`).  Mounted on the primary (M, K, C) under a
base acceleration a_b sin(w t), with x = x_m - x_b and complex fundamentals,

    (M + M~) a~_m + (K + i w C) X~ = 0,   a~_m = -w^2 X~ + a_b,

so  X~ = -(M + M~) a_b / (K - (M + M~) w^2 + i w C).  M~ must be the one the
damper has at the container's own acceleration amplitude, A = |a~_m|: at each
frequency the prediction solves g(A) = |a~_m(A)| - A = 0 over the map's range
of A (m_eff and c_eff interpolated linearly in A and f between the map's
points), and reports every root, so a response that jumps (several amplitudes
at one frequency) shows all of them.

Errors.  Two parts, each propagated by Monte Carlo (the roots found again for
``MONTE_CARLO`` perturbed maps) and reported apart and together:

* the map's own: m_eff and c_eff of each map point drawn within their standard
  errors (``X_error_map``);
* its interpolation: between two points, linear interpolation misses the
  curvature of m_eff and c_eff.  Newton's remainder estimates what it misses:
  ``q[x_i, x_i+1, x_i+2] (x - x_i)(x_i+1 - x)``, the difference between the
  linear interpolant and the parabola through the interval and a neighbour,
  with the larger second divided difference of the two neighbours, along A
  and along f.  Each interval's miss is drawn as that bump times a standard
  normal number (``X_error_interpolation``).  Zero at the map's points and
  largest between them, it is an estimate from the points the map has: a
  feature narrower than the map's spacing (a damper that lets go abruptly
  between two points) is missed by it as by the interpolation, and only a
  denser map shows it.  With fewer than three points along an axis it cannot
  be estimated, and the result says so (``result.interpolation_unknown``).

``X_error`` is their root-sum-square; ``m_eq_error``, ``xi_error``,
``m_eff_error`` and ``c_eff_error`` likewise.  ``m_eff`` and ``c_eff`` are the
interpolated M~ at the solution; ``m_eq`` and ``xi`` are what the paper's
analysis, as :func:`granudamp.frf` applies it to a step, finds for the predicted
harmonic motion (:func:`paper_analysis`), so that the two files compare column
by column.  The damper's
harmonics and its dependence on the history of the motion are outside this
description: the comparison with a direct stepped sine (granudamp frf, whose
steps record m_eff and c_eff at their own A_m) says how much that matters.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Iterable, Sequence

import h5py
import numpy as np
from scipy.optimize import brentq

from .progress import counted
from .config import Config, ConfigError
from .frffile import SUMMARY_UNITS, FrfResult, load_frf
from .sweepfile import load_sweep

__all__ = ["predict", "DamperMap", "harmonic_balance", "PREDICTION_FORMAT", "MONTE_CARLO"]

PREDICTION_FORMAT = "granudamp-prediction"
_SAMPLES = 600          # points of the scan in A for sign changes of g
#: perturbed maps for each part of the errors [-]
MONTE_CARLO = 200
#: the prediction file's columns beyond the frequency-response summary
PREDICTION_UNITS = {"X_error_map": "m", "X_error_interpolation": "m", "solution": "-",
                    "solutions": "-"}


class DamperMap:
    """m_eff and c_eff of one mass on the grid accelerations x frequencies of a sweep file.

    Attributes
    ----------
    A : numpy.ndarray
        The map's container accelerations [m/s^2], increasing.
    f : numpy.ndarray
        Its frequencies [Hz], increasing.
    grids : dict of numpy.ndarray
        ``m_eff`` [kg], ``c_eff`` [N s/m] and their ``*_error``, shape (A.size, f.size).
    total_mass : float
        The granular mass [kg].
    """

    def __init__(self, path: str | Path):
        res = load_sweep(path)
        if res.drive != "container":
            raise ConfigError(f"{path} is not a map of the damper on its own: its cases have "
                              f"drive = '{res.drive}', a map needs excitation.drive = 'container'")
        s = res.summary
        masses = np.unique(np.round(s["total_mass"], 9))
        if masses.size != 1:
            raise ConfigError(f"{path} holds {counted(masses.size, 'granular mass')} "
                              f"({', '.join(f'{m:g}' for m in masses)} kg); a map is of one mass")
        self.total_mass = float(masses[0])
        A = np.unique(np.round(s["A_c"], 9))
        f = np.unique(np.round(s["frequency"], 9))
        if A.size < 2 or f.size < 1:
            raise ConfigError(f"{path}: a map needs at least two accelerations (it has "
                              f"{A.size}) and one frequency")
        grids = {k: np.full((A.size, f.size), np.nan) for k in
                 ("m_eff", "c_eff", "m_eff_error", "c_eff_error")}
        for i in range(len(s["A_c"])):
            ia = int(np.argmin(np.abs(A - s["A_c"][i])))
            jf = int(np.argmin(np.abs(f - s["frequency"][i])))
            for k in grids:
                grids[k][ia, jf] = s[k][i]
        missing = int(np.isnan(grids["m_eff"]).sum())
        if missing:
            raise ConfigError(f"{path}: the map misses {missing} of the {A.size} x {f.size} "
                              "accelerations x frequencies; finish the sweep first")
        self.A, self.f, self.grids = A, f, grids
        with h5py.File(path, "r") as fh:
            text = fh.attrs["base_namelist"]
        self.direction = Config.from_namelist_text(
            text.decode() if isinstance(text, bytes) else str(text)).primary.direction

    @property
    def interpolation_unknown(self) -> list[str]:
        """The axes along which the map has too few points (< 3) to estimate its
        interpolation error (a single frequency is no interpolation: its column is used at
        every frequency, and how the damper changes with frequency is not known)."""
        out = []
        if self.A.size < 3:
            out.append(counted(self.A.size, "acceleration"))
        if self.f.size == 2:
            out.append("2 frequencies")
        if self.f.size == 1:
            out.append("one frequency, used at every frequency")
        return out

    def interval_text(self, A: float, f: float) -> str:
        """The map's interval of accelerations (and of frequencies) that (A [m/s^2],
        f [Hz]) lies in, in words."""
        def span(nodes, v, unit):
            i = int(np.clip(np.searchsorted(nodes, v) - 1, 0, nodes.size - 2))
            return f"{nodes[i]:g}-{nodes[i + 1]:g} {unit}"
        text = "A = " + span(self.A, A, "m/s^2")
        return text + (f", f = {span(self.f, f, 'Hz')}" if self.f.size > 1 else "")

    def column(self, f: float, grid: np.ndarray) -> np.ndarray:
        """`grid` (A.size x f.size) interpolated linearly to frequency f [Hz] (clipped to
        the map's frequencies): one value per acceleration."""
        if self.f.size == 1:
            return grid[:, 0]
        j = int(np.clip(np.searchsorted(self.f, f) - 1, 0, self.f.size - 2))
        w = float(np.clip((f - self.f[j]) / (self.f[j + 1] - self.f[j]), 0.0, 1.0))
        return (1 - w) * grid[:, j] + w * grid[:, j + 1]

    def apparent_mass(self, A, f, m_eff=None, c_eff=None):
        """M~ = m_eff - i c_eff/w [kg] at container acceleration amplitude A [m/s^2]
        (clipped to the map's range) and frequency f [Hz], linear interpolation in A and
        f; m_eff, c_eff: grids to use instead of the map's (A.size x f.size)."""
        m_eff = self.grids["m_eff"] if m_eff is None else m_eff
        c_eff = self.grids["c_eff"] if c_eff is None else c_eff
        A = np.clip(np.asarray(A, dtype=float), self.A[0], self.A[-1])
        m = np.interp(A, self.A, self.column(f, m_eff))
        c = np.interp(A, self.A, self.column(f, c_eff))
        return m - 1j * c / (2 * np.pi * f)

    def interpolation_bumps(self, A, f):
        """What linear interpolation may miss at (A [m/s^2], f [Hz]), per interval:
        ``(cell_A, bump_A, cell_f, bump_f)``, each bump a dict of m_eff [kg] and c_eff
        [N s/m] arrays (Newton's remainder with the larger neighbouring second divided
        difference, see the module's text); cell_* index the interval A (or f) lies in
        (-1 where the axis has too few points for an estimate)."""
        return self.bump_shapes(f)(A)

    def bump_shapes(self, f):
        """The function A -> :meth:`interpolation_bumps` (A, f) at frequency f [Hz], with
        what does not depend on A worked out once."""
        shapes = {}
        for key in ("m_eff", "c_eff"):
            g = self.grids[key]
            kA = _interval_curvature(self.A, self.column(f, g)) if self.A.size >= 3 else None
            kf = fpart = None
            if self.f.size >= 3:
                j = int(np.clip(np.searchsorted(self.f, f) - 1, 0, self.f.size - 2))
                kf = _interval_curvature(self.f, g.T)[j]                  # per A point
                fc = float(np.clip(f, self.f[0], self.f[-1]))
                fpart = (fc - self.f[j]) * (self.f[j + 1] - fc)
            shapes[key] = (kA, kf, fpart)
        cell_f = (int(np.clip(np.searchsorted(self.f, f) - 1, 0, self.f.size - 2))
                  if self.f.size >= 3 else -1)

        def bumps(A):
            A = np.clip(np.asarray(A, dtype=float), self.A[0], self.A[-1])
            cell_A = np.clip(np.searchsorted(self.A, A) - 1, 0, self.A.size - 2)
            bump_A, bump_f = {}, {}
            for key, (kA, kf, fpart) in shapes.items():
                bump_A[key] = (kA[cell_A] * (A - self.A[cell_A]) * (self.A[cell_A + 1] - A)
                               if kA is not None else np.zeros_like(A))
                bump_f[key] = (np.interp(A, self.A, kf) * fpart if kf is not None
                               else np.zeros_like(A))
            if self.A.size < 3:
                cell_A = np.full_like(cell_A, -1)
            return cell_A, bump_A, cell_f, bump_f
        return bumps


def _interval_curvature(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """For each interval [x_i, x_i+1] of the nodes x (n >= 3), the larger |second divided
    difference| y[x_j, x_j+1, x_j+2] of the (one or two) node triples that contain it;
    y has the nodes along its first axis (other axes are kept)."""
    y = np.asarray(y, dtype=float)
    x = np.asarray(x, dtype=float).reshape((-1,) + (1,) * (y.ndim - 1))
    first = np.diff(y, axis=0) / np.diff(x, axis=0)                 # n-1 intervals
    second = np.abs(np.diff(first, axis=0) / (x[2:] - x[:-2]))        # n-2 triples
    left = np.concatenate([second[:1], second], axis=0)               # triple j-1 of interval j
    right = np.concatenate([second, second[-1:]], axis=0)             # triple j
    return np.maximum(left, right)


def harmonic_balance(dmap: DamperMap, M, K, C, a_b, f, m_eff=None, c_eff=None,
                     apparent_mass: Callable | None = None):
    """Every root A of |a~_m(A)| = A within the map's range at frequency f [Hz]:
    a list of (A [m/s^2], X~ [m], M~ [kg]).  `apparent_mass(A)` [kg] replaces the map's
    interpolation (m_eff, c_eff: grids in its place) when given."""
    w = 2 * np.pi * f
    if apparent_mass is None:
        def apparent_mass(A):
            return dmap.apparent_mass(A, f, m_eff, c_eff)

    def response(A):
        Mt = M + apparent_mass(A)
        X = -Mt * a_b / (K - Mt * w**2 + 1j * w * C)
        return X, -w**2 * X + a_b

    def g(A):
        return np.abs(response(A)[1]) - A

    A = np.geomspace(dmap.A[0], dmap.A[-1], _SAMPLES)
    vals = g(A)
    roots = []
    for k in np.flatnonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) <= 0):
        if vals[k] == 0:
            r = A[k]
        else:
            r = brentq(lambda v: float(g(np.array([v]))[0]), A[k], A[k + 1],
                       xtol=1e-12 * A[k + 1])
        if not roots or abs(r - roots[-1]) > 1e-9 * r:
            roots.append(float(r))
    out = []
    for r in roots:
        X, _ = response(np.array([r]))
        out.append((r, complex(X[0]), complex(apparent_mass(np.array([r]))[0])))
    return out


def paper_analysis(X: complex, a_m: complex, M: float, K: float, omega: float):
    """(m_eq [kg], xi [-]) that the paper's analysis (docs/model.md, Sect. 7) finds for a
    harmonic response: x with complex amplitude X [m], the container's acceleration a_m
    [m/s^2] (the same convention), primary mass M [kg] and stiffness K [N/m], at omega
    [rad/s].  With var(x) = |X|^2/2, cov(xdd_m, x) = Re(a_m X*)/2 and the loop's
    closed integral of xdd_m dx = pi Im(a_m X*):  M + m_eq = -K |X|^2/Re(a_m X*),
    C_eq = -(M + m_eq) Im(a_m X*)/(omega |X|^2), xi = C_eq/(2 sqrt((M + m_eq) K)).
    A viscous c_eff acts on the container's absolute velocity, so m_eq is not Re M~:
    it exceeds it by about (c_eff/omega)^2/(M + m_eff)."""
    q = a_m * np.conj(X)
    Mt = -K * abs(X) ** 2 / q.real
    C_eq = -Mt * q.imag / (omega * abs(X) ** 2)
    return float(Mt - M), float(C_eq / (2 * np.sqrt(Mt * K)))


def _perturbed(dmap: DamperMap, f: float, rng, part: str) -> Callable:
    """An apparent mass M~(A) [kg] at frequency f [Hz] drawn within the map's errors
    (part 'map') or within its interpolation's (part 'interpolation')."""
    w = 2 * np.pi * f
    if part == "map":
        g = {k: dmap.grids[k] + rng.normal(size=dmap.grids[k].shape)
             * np.nan_to_num(dmap.grids[f"{k}_error"]) for k in ("m_eff", "c_eff")}
        return lambda A: dmap.apparent_mass(A, f, g["m_eff"], g["c_eff"])
    eps = {k: (rng.normal(size=max(dmap.A.size - 1, 1)), rng.normal(size=max(dmap.f.size - 1, 1)))
           for k in ("m_eff", "c_eff")}
    bumps = dmap.bump_shapes(f)
    m0, c0 = (dmap.column(f, dmap.grids[k]) for k in ("m_eff", "c_eff"))

    def drawn(A):
        A = np.clip(np.asarray(A, dtype=float), dmap.A[0], dmap.A[-1])
        cell_A, bump_A, cell_f, bump_f = bumps(A)
        q = {"m_eff": np.interp(A, dmap.A, m0), "c_eff": np.interp(A, dmap.A, c0)}
        for k in q:
            e_A, e_f = eps[k]
            q[k] = q[k] + (np.where(cell_A >= 0, e_A[np.maximum(cell_A, 0)], 0.0) * bump_A[k]
                           + (e_f[cell_f] if cell_f >= 0 else 0.0) * bump_f[k])
        return q["m_eff"] - 1j * q["c_eff"] / w
    return drawn


def predict(map_path: str | Path, *, frequencies: Sequence[float],
            case: str | Path | Config | None = None,
            overrides: Iterable[str] | dict = (), out: str | Path = "granudamp_prediction.h5",
            figures: str | Path | None = None, seed: int = 0,
            overwrite: bool = False) -> FrfResult:
    """Predict the stepped-sine response of the primary of `case` (default: the built-in
    case) carrying the damper of `map_path` at `frequencies` [Hz]; write `out` with the
    summary layout of :mod:`granudamp.frffile` (one entry per root, with ``X_error_map``
    and ``X_error_interpolation``) and return it.
    Frequencies where no root lies within the map's accelerations (the container would
    move harder or softer than the map was made for) are listed in
    ``result.unresolved`` [Hz]; ``result.interpolation_unknown`` names the axes along
    which the map is too sparse to estimate its interpolation error.  An existing `out`
    is replaced only with `overwrite` (never the map or the case), through a temporary
    file and a rename."""
    from .safefile import FileLock, guard_output, hdf5_replacing

    out = Path(out)
    with FileLock(out):
        guard_output(out, inputs=(map_path, case if isinstance(case, (str, Path)) else None),
                     overwrite=overwrite)
        dmap = DamperMap(map_path)
        rows, unresolved, base = _solve(dmap, frequencies, case, overrides, seed)
        with hdf5_replacing(out) as fh:
            _write_prediction(fh, base, map_path, rows, unresolved, dmap.interpolation_unknown)
    if figures is not None and rows:
        from .plotting import frf_figure

        frf_figure(out, figures)
    return load_frf(out)


def _solve(dmap: "DamperMap", frequencies, case, overrides, seed):
    """(rows of the summary, unresolved frequencies [Hz], the case) of a prediction."""
    from .sweep import _base_config

    base = _base_config(case, overrides)
    base.granules.total_mass, base.granules.number = dmap.total_mass, -1
    base.validate()      # the kernel's checks, as for a run: a negative M, K, C or a_b is refused
    p, a_b = base.primary, base.excitation.acceleration
    if not a_b > 0:
        raise ConfigError(f"excitation.acceleration = {a_b:g} is not allowed in a prediction: "
                          "it must be > 0 [m/s^2] (a base at rest has no response to predict)")
    if p.direction != dmap.direction:
        raise ConfigError(f"the map was made with primary.direction = '{dmap.direction}', "
                          f"the case has '{p.direction}': the damper must be driven along "
                          "the axis the primary moves on")
    rows, unresolved = [], []
    for f in sorted(float(v) for v in frequencies):
        # each frequency's draws from (seed, f): the same whichever frequencies are asked
        rng = np.random.default_rng([int(seed), int(round(f * 1e6))])
        if not (dmap.f[0] - 1e-9 <= f <= dmap.f[-1] + 1e-9) and dmap.f.size > 1:
            raise ConfigError(f"frequency {f:g} Hz is outside the map's {dmap.f[0]:g}-"
                              f"{dmap.f[-1]:g} Hz")
        sols = harmonic_balance(dmap, p.mass, p.stiffness, p.damping, a_b, f)
        if not sols:
            unresolved.append(f)
        w = 2 * np.pi * f

        def quantities(X, Mt):   # X, m_eq, xi, m_eff and c_eff of a solution
            return (abs(X), *paper_analysis(X, -w**2 * X + a_b, p.mass, p.stiffness, w),
                    Mt.real, -w * Mt.imag)

        spread = {part: [[] for _ in sols] for part in ("map", "interpolation")}
        for part in spread:
            if part == "interpolation" and dmap.A.size < 3 and dmap.f.size < 3:
                continue
            for _ in range(MONTE_CARLO if sols else 0):
                trial = harmonic_balance(dmap, p.mass, p.stiffness, p.damping, a_b, f,
                                         apparent_mass=_perturbed(dmap, f, rng, part))
                for k, (A, X, _) in enumerate(sols):
                    if trial:
                        near = min(trial, key=lambda s: abs(s[0] - A))
                        spread[part][k].append(quantities(near[1], near[2]))
        for k, (A, X, Mt) in enumerate(sols):
            X_abs, m_eq, xi, m_eff, c_eff = quantities(X, Mt)
            sd = {part: (np.std(np.array(v[k]), axis=0) if len(v[k]) > 1 else np.zeros(5))
                  for part, v in spread.items()}
            tot = np.hypot(sd["map"], sd["interpolation"])
            rows.append({"frequency": f, "total_mass": dmap.total_mass, "X": X_abs,
                         "X_error": float(tot[0]), "X_error_map": float(sd["map"][0]),
                         "X_error_interpolation": float(sd["interpolation"][0]),
                         "X_transient": np.nan, "A_m": A, "m_eq": m_eq,
                         "m_eq_error": float(tot[1]), "xi": xi, "xi_error": float(tot[2]),
                         "m_eff": m_eff, "m_eff_error": float(tot[3]), "c_eff": c_eff,
                         "c_eff_error": float(tot[4]),
                         "steady": True, "precision_reached": True,
                         "cycles_used": 0.0, "cycles_run": 0.0, "wall_time": 0.0,
                         "solution": k + 1, "solutions": len(sols)})
    return rows, unresolved, base


def _write_prediction(fh: h5py.File, base, map_path, rows, unresolved,
                      interpolation_unknown=()) -> None:
    fh.attrs["format"] = PREDICTION_FORMAT
    fh.attrs["base_namelist"] = base.to_namelist_text()
    fh.attrs["map"] = str(map_path)
    fh.attrs["unresolved_frequencies"] = np.asarray(unresolved, dtype=float)
    fh.attrs["interpolation_unknown"] = "; ".join(interpolation_unknown)
    s = fh.create_group("summary")
    for key, unit in SUMMARY_UNITS.items():
        dtype = bool if key in ("steady", "precision_reached") else float
        s.create_dataset(key, data=np.asarray([r[key] for r in rows], dtype=dtype)
                         ).attrs["units"] = unit
    for key, unit in PREDICTION_UNITS.items():
        s.create_dataset(key, data=np.asarray([r[key] for r in rows], dtype=float)
                         ).attrs["units"] = unit
    s.create_dataset("direction", data=np.array(["predicted"] * len(rows),
                                                dtype=h5py.string_dtype())
                     ).attrs["units"] = "-"
