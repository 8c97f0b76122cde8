"""Results for viewers: XDMF (ParaView, VisIt) and LAMMPS text dumps (OVITO, VMD).

* :func:`export_xdmf` writes ``RESULT.xdmf`` beside ``RESULT.h5``: a temporal
  collection with, at every granule snapshot, the granules as points (their
  ``z_h``, ``z_v`` and, for spheres, ``z_d`` read from the HDF5 file through
  hyperslabs: nothing is copied) with point data ``radius`` [m] (each granule's
  own, from ``/particles/radius``: ParaView's point Gaussian or glyph filter scaled
  by it draws every granule at its true size), ``velocity`` [m/s] (a vector joined
  from ``v_h``, ``v_v`` and ``v_d``, 0 for discs) and ``omega`` [rad/s] (for discs
  the spin about z, a scalar; for spheres the angular velocity, a vector joined from
  ``omega_h``, ``omega_v``, ``omega``), and the container where it is at that
  moment: for discs its outline in the x-y plane (bottom and side walls, and the lid
  if any), for spheres its edges in 3-D (a box's twelve, or a bore's rims and four
  generators).
* :func:`export_lammps_dump` writes a LAMMPS text dump, one frame a snapshot, the
  box the container's inner bounds: for discs ``ITEM: ATOMS id type x y z vx vy vz
  radius omegaz`` (z = 0, a periodic z of one diameter), for spheres ``ITEM: ATOMS
  id type x y z vx vy vz radius omegax omegay omegaz`` (walls on all six sides);
  OVITO reads ``radius`` as each particle's radius.

Both need granule snapshots in the result (``output.granule_every`` > 0).
SI units throughout.  The output is written aside and renamed over (a kill at any
moment leaves the old file or the new one, whole); an existing output is replaced
only with ``overwrite``, and never the result it is made from.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

__all__ = ["export_xdmf", "export_lammps_dump", "container_outline", "container_edges",
           "container_depth"]

#: segments of a bore's rim in :func:`container_edges`
BORE_SEGMENTS = 48


def _snapshots(path: Path):
    """The result, its snapshot count, granules, snapshot times [s] and container
    positions [m] at those snapshots."""
    from .result import load

    res = load(path)
    if not res.granules or res.z_h.ndim != 2 or res.z_h.shape[0] == 0:
        raise ValueError(f"{path} holds no granule snapshots (output.granule_every = 0): "
                         "nothing to export")
    nsnap, n = res.z_h.shape
    return res, nsnap, n, res.granule_t, res.x_m[res.granule_index]


def _offset(cfg, x_m: float) -> tuple[float, float]:
    """Where the container's frame is, (x, y) [m], with the container at x_m on its axis."""
    cx, cy = (0.0, x_m) if cfg.primary.direction == "vertical" else (x_m, 0.0)
    if cfg.excitation.drive == "container" and cfg.excitation.signal_file:
        cx = cy = 0.0          # a measured drive is simulated in the container's frame
    return cx, cy


def container_outline(cfg, x_m: float, height: float) -> np.ndarray:
    """The container's inner outline as a polyline (k, 2) [m] with the container at x_m
    along its axis: up the left wall, along the bottom, up the right wall (and across
    the lid if there is one).  Open containers are drawn `height` high.  For spheres
    it is the container seen along z (a box's or a bore's x-y projection)."""
    w = cfg.container.width
    lid = cfg.container.lid_height
    top = lid if lid > 0 else height
    cx, cy = _offset(cfg, x_m)
    pts = [(0, top), (0, 0), (w, 0), (w, top)] + ([(0, top)] if lid > 0 else [])
    return np.array([(cx + a, cy + b) for a, b in pts])


def container_depth(cfg) -> float:
    """The container's extent along z for spheres [m]: ``container.depth`` of a box (0:
    its width), the diameter ``container.width`` of a bore."""
    if cfg.container.shape == "bore" or not cfg.container.depth > 0:
        return float(cfg.container.width)
    return float(cfg.container.depth)


def container_edges(cfg, x_m: float, height: float) -> np.ndarray:
    """The edges of a container of spheres in 3-D as segments (k, 2, 3) [m], with the
    container at x_m along its axis: a box's twelve edges, [0, width] x [0, top] x
    [0, depth]; a bore's bottom and top rims (BORE_SEGMENTS segments each, a circle of
    diameter ``width`` about the axis (x, z) = (width/2, width/2)) and four generators.
    top: the lid, or `height` for an open container."""
    w = float(cfg.container.width)
    lid = cfg.container.lid_height
    top = lid if lid > 0 else height
    cx, cy = _offset(cfg, x_m)
    if cfg.container.shape == "bore":
        R = 0.5 * w
        a = np.linspace(0.0, 2 * np.pi, BORE_SEGMENTS + 1)
        ring = np.column_stack([R + R * np.cos(a), R + R * np.sin(a)])     # (x, z)
        segs = []
        for y in (0.0, top):
            segs += [((p[0], y, p[1]), (q[0], y, q[1])) for p, q in zip(ring[:-1], ring[1:])]
        for k in range(0, BORE_SEGMENTS, BORE_SEGMENTS // 4):
            segs.append(((ring[k, 0], 0.0, ring[k, 1]), (ring[k, 0], top, ring[k, 1])))
    else:
        d = container_depth(cfg)
        corners = [(x, y, z) for x in (0.0, w) for y in (0.0, top) for z in (0.0, d)]
        segs = [(p, q) for i, p in enumerate(corners) for q in corners[i + 1:]
                if sum(a != b for a, b in zip(p, q)) == 1]          # one coordinate apart
    out = np.array(segs, dtype=float)
    out[:, :, 0] += cx
    out[:, :, 1] += cy
    return out


def _output(path: Path, out, suffix: str, overwrite: bool) -> Path:
    from .safefile import guard_output

    out = Path(out) if out is not None else path.with_suffix(suffix)
    return guard_output(out, inputs=(path,), overwrite=overwrite)


def export_xdmf(path: str | Path, out: str | Path | None = None, *,
                overwrite: bool = False) -> Path:
    """Write the XDMF file for the result `path` (default: beside it, ``.xdmf``).

    Every granule array is a reference into the HDF5 file (a hyperslab of its
    ``/granules`` datasets, declared once and referenced by XPath), and so are the
    radii (``/particles/radius``; a file without them: the case's radius, written
    once); only the container, which the file does not hold, is written at each
    snapshot: about 2 kB a snapshot whatever the number of granules (a bore's 100
    segments: about 14 kB)."""
    from .resultfile import open_result
    from .safefile import replacing

    path = Path(path)
    out = _output(path, out, ".xdmf", overwrite)
    res, nsnap, n, times, xs = _snapshots(path)
    cfg = res.config
    spheres = res.dimension == 3
    radius = res.radius
    rmax = float(np.max(radius)) if n else float(cfg.granules.radius)
    h5 = quoteattr(str(path.resolve() if out.parent != path.parent else path.name))[1:-1]
    height = float(np.max(res.z_v)) + 2 * rmax if res.z_v.size else 2 * rmax
    with open_result(path) as f:
        radii_in_file = "particles" in f and "radius" in f["particles"]
    position = ("z_h", "z_v", "z_d") if spheres else ("z_h", "z_v")
    velocity = ("v_h", "v_v", "v_d") if spheres else ("v_h", "v_v")
    spin = ("omega_h", "omega_v", "omega") if spheres else ("omega",)
    names = (*position, *velocity, *spin)

    def slab(name, k):
        return (f'<DataItem ItemType="HyperSlab" Dimensions="{n}">'
                f'<DataItem Dimensions="3 2" Format="XML">{k} 0 1 1 1 {n}</DataItem>'
                f'<DataItem Reference="XML">/Xdmf/Domain/DataItem[@Name="{name}"]</DataItem>'
                '</DataItem>')

    def vector(columns, k):
        """A point vector of the columns at snapshot k (discs: z component 0)."""
        fn = "JOIN($0, $1, $2)" if len(columns) == 3 else "JOIN($0, $1, 0 * $0)"
        return (f'<DataItem ItemType="Function" Function="{fn}" Dimensions="{n} 3">'
                + "".join(slab(c, k) for c in columns) + '</DataItem>')

    lines = ['<?xml version="1.0" ?>', '<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>',
             '<Xdmf Version="2.0">', ' <Domain>']
    lines += [f'  <DataItem Name="{name}" Dimensions="{nsnap} {n}" NumberType="Float" '
              f'Precision="8" Format="HDF">{h5}:/granules/{name}</DataItem>' for name in names]
    if radii_in_file:
        lines += [f'  <DataItem Name="radius" Dimensions="{n}" NumberType="Float" '
                  f'Precision="8" Format="HDF">{h5}:/particles/radius</DataItem>']
    else:
        lines += [f'  <DataItem Name="radius" Dimensions="{n}" NumberType="Float" '
                  'Precision="8" Format="XML">'
                  f'{" ".join(f"{r:.17g}" for r in radius)}</DataItem>']
    lines += ['  <Grid Name="granules" GridType="Collection" CollectionType="Temporal">']
    for k in range(nsnap):
        lines += [f'   <Grid Name="granules_{k}" GridType="Uniform">',
                  f'    <Time Value="{times[k]:.17g}"/>',
                  f'    <Topology TopologyType="Polyvertex" NumberOfElements="{n}"/>',
                  '    <Geometry GeometryType="XYZ">',
                  f'     {vector(position, k)}',
                  '    </Geometry>',
                  '    <Attribute Name="radius" AttributeType="Scalar" Center="Node">',
                  '     <DataItem Reference="XML">/Xdmf/Domain/DataItem[@Name="radius"]'
                  '</DataItem>',
                  '    </Attribute>',
                  '    <Attribute Name="velocity" AttributeType="Vector" Center="Node">',
                  f'     {vector(velocity, k)}',
                  '    </Attribute>']
        if spheres:
            lines += ['    <Attribute Name="omega" AttributeType="Vector" Center="Node">',
                      f'     {vector(spin, k)}', '    </Attribute>']
        else:
            lines += ['    <Attribute Name="omega" AttributeType="Scalar" Center="Node">',
                      f'     {slab("omega", k)}', '    </Attribute>']
        lines += ['   </Grid>']
    lines += ['  </Grid>',
              '  <Grid Name="container" GridType="Collection" CollectionType="Temporal">']
    for k in range(nsnap):
        if spheres:                         # the edges, each a polyline of two points
            segs = container_edges(cfg, float(xs[k]), height)
            pts, per, count = segs.reshape(-1, 3), 2, len(segs)
        else:
            pts2 = container_outline(cfg, float(xs[k]), height)
            pts = np.column_stack([pts2, np.zeros(len(pts2))])
            per, count = len(pts2), 1
        coords = " ".join(f"{a:.17g} {b:.17g} {c:.17g}" if spheres else
                          f"{a:.17g} {b:.17g} 0" for a, b, c in pts)
        lines += [f'   <Grid Name="container_{k}" GridType="Uniform">',
                  f'    <Time Value="{times[k]:.17g}"/>',
                  f'    <Topology TopologyType="Polyline" NodesPerElement="{per}" '
                  f'NumberOfElements="{count}"/>',
                  '    <Geometry GeometryType="XYZ">',
                  f'     <DataItem Dimensions="{len(pts)} 3" NumberType="Float" Precision="8" Format="XML">{coords}</DataItem>',
                  '    </Geometry>', '   </Grid>']
    lines += ['  </Grid>', ' </Domain>', '</Xdmf>']
    with replacing(out) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return out


def export_lammps_dump(path: str | Path, out: str | Path | None = None, *,
                       overwrite: bool = False) -> Path:
    """Write a LAMMPS text dump of the granule snapshots of the result `path`
    (default: beside it, ``.dump``); timesteps are the kernel's step numbers, the
    radius column each granule's own (see the module for the columns)."""
    from .safefile import replacing

    path = Path(path)
    out = _output(path, out, ".dump", overwrite)
    res, nsnap, n, times, xs = _snapshots(path)
    cfg = res.config
    spheres = res.dimension == 3
    radius = np.asarray(res.radius, dtype=float)
    rmax = float(np.max(radius)) if n else float(cfg.granules.radius)
    dt = res.info["dt"]
    height = float(np.max(res.z_v)) + 2 * rmax if res.z_v.size else 2 * rmax
    ids = np.arange(1, n + 1)
    if spheres:
        head = "ITEM: ATOMS id type x y z vx vy vz radius omegax omegay omegaz\n"
        depth = container_depth(cfg)
    else:
        head = "ITEM: ATOMS id type x y z vx vy vz radius omegaz\n"
    with replacing(out) as tmp, open(tmp, "w") as fh:
        for k in range(nsnap):
            box = container_outline(cfg, float(xs[k]), height)
            lo, hi = box.min(axis=0), box.max(axis=0)
            z_v = np.asarray(res.z_v[k])
            y_lo = min(lo[1], float(np.min(z_v - radius)) if n else lo[1])
            y_hi = max(hi[1], float(np.max(z_v + radius)) if n else hi[1])
            fh.write(f"ITEM: TIMESTEP\n{int(round(times[k] / dt))}\n")
            fh.write(f"ITEM: NUMBER OF ATOMS\n{n}\n")
            if spheres:
                fh.write("ITEM: BOX BOUNDS ff ff ff\n"
                         f"{lo[0]:.10g} {hi[0]:.10g}\n{y_lo:.10g} {y_hi:.10g}\n"
                         f"0 {depth:.10g}\n")
                block = np.column_stack([ids, np.ones(n), res.z_h[k], z_v, res.z_d[k],
                                         res.v_h[k], res.v_v[k], res.v_d[k], radius,
                                         res.omega_h[k], res.omega_v[k], res.omega[k]])
            else:
                fh.write("ITEM: BOX BOUNDS ff ff pp\n"
                         f"{lo[0]:.10g} {hi[0]:.10g}\n{y_lo:.10g} {y_hi:.10g}\n"
                         f"{-rmax:.10g} {rmax:.10g}\n")
                block = np.column_stack([ids, np.ones(n), res.z_h[k], z_v, np.zeros(n),
                                         res.v_h[k], res.v_v[k], np.zeros(n), radius,
                                         res.omega[k]])
            fh.write(head)
            np.savetxt(fh, block, fmt=["%d", "%d"] + ["%.10g"] * (block.shape[1] - 2))
    return out
