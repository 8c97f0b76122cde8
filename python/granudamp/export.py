"""Results for viewers: XDMF (ParaView, VisIt) and LAMMPS text dumps (OVITO, VMD).

* :func:`export_xdmf` writes ``RESULT.xdmf`` beside ``RESULT.h5``: a temporal
  collection with, at every granule snapshot, the granules as points (their
  ``z_h``, ``z_v`` read from the HDF5 file through hyperslabs: nothing is
  copied) with point data ``radius`` [m], ``velocity`` [m/s] (a vector joined
  from ``v_h``, ``v_v`` and 0) and ``omega`` [rad/s], and the container's outline
  (bottom and side walls, and the lid if any) where the container is at that
  moment.
* :func:`export_lammps_dump` writes a LAMMPS text dump (``ITEM: TIMESTEP`` ...
  ``ITEM: ATOMS id type x y z vx vy vz radius omegaz``), one frame a snapshot,
  the box the container's inner bounds.

Both need granule snapshots in the result (``output.granule_every`` > 0).
SI units throughout.  The output is written aside and renamed over (a kill at any
moment leaves the old file or the new one, whole); an existing output is replaced
only with ``overwrite``, and never the result it is made from.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

__all__ = ["export_xdmf", "export_lammps_dump", "container_outline"]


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


def container_outline(cfg, x_m: float, height: float) -> np.ndarray:
    """The container's inner outline as a polyline (k, 2) [m] with the container at x_m
    along its axis: up the left wall, along the bottom, up the right wall (and across
    the lid if there is one).  Open containers are drawn `height` high."""
    w = cfg.container.width
    lid = cfg.container.lid_height
    top = lid if lid > 0 else height
    cx, cy = (0.0, x_m) if cfg.primary.direction == "vertical" else (x_m, 0.0)
    if cfg.excitation.drive == "container" and cfg.excitation.signal_file:
        cx = cy = 0.0          # a measured drive is simulated in the container's frame
    pts = [(0, top), (0, 0), (w, 0), (w, top)] + ([(0, top)] if lid > 0 else [])
    return np.array([(cx + a, cy + b) for a, b in pts])


def _output(path: Path, out, suffix: str, overwrite: bool) -> Path:
    from .safefile import guard_output

    out = Path(out) if out is not None else path.with_suffix(suffix)
    return guard_output(out, inputs=(path,), overwrite=overwrite)


def export_xdmf(path: str | Path, out: str | Path | None = None, *,
                overwrite: bool = False) -> Path:
    """Write the XDMF file for the result `path` (default: beside it, ``.xdmf``).

    Every granule array is a reference into the HDF5 file (a hyperslab of its
    ``/granules`` datasets, declared once and referenced by XPath) and the radii are
    written once; only the container's outline, which the file does not hold, is
    written at each snapshot: about 2 kB a snapshot whatever the number of granules."""
    from .safefile import replacing

    path = Path(path)
    out = _output(path, out, ".xdmf", overwrite)
    res, nsnap, n, times, xs = _snapshots(path)
    cfg = res.config
    r = cfg.granules.radius
    h5 = quoteattr(str(path.resolve() if out.parent != path.parent else path.name))[1:-1]
    height = float(np.max(res.z_v)) + 2 * r if res.z_v.size else 2 * r
    names = ("z_h", "z_v", "v_h", "v_v", "omega")

    def slab(name, k):
        return (f'<DataItem ItemType="HyperSlab" Dimensions="{n}">'
                f'<DataItem Dimensions="3 2" Format="XML">{k} 0 1 1 1 {n}</DataItem>'
                f'<DataItem Reference="XML">/Xdmf/Domain/DataItem[@Name="{name}"]</DataItem>'
                '</DataItem>')

    lines = ['<?xml version="1.0" ?>', '<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>',
             '<Xdmf Version="2.0">', ' <Domain>']
    lines += [f'  <DataItem Name="{name}" Dimensions="{nsnap} {n}" NumberType="Float" '
              f'Precision="8" Format="HDF">{h5}:/granules/{name}</DataItem>' for name in names]
    lines += [f'  <DataItem Name="radius" Dimensions="{n}" NumberType="Float" Precision="8" '
              f'Format="XML">{" ".join([f"{r:.17g}"] * n)}</DataItem>']
    lines += ['  <Grid Name="granules" GridType="Collection" CollectionType="Temporal">']
    for k in range(nsnap):
        lines += [f'   <Grid Name="granules_{k}" GridType="Uniform">',
                  f'    <Time Value="{times[k]:.17g}"/>',
                  f'    <Topology TopologyType="Polyvertex" NumberOfElements="{n}"/>',
                  '    <Geometry GeometryType="XYZ">',
                  f'     <DataItem ItemType="Function" Function="JOIN($0, $1, 0 * $0)" '
                  f'Dimensions="{n} 3">{slab("z_h", k)}{slab("z_v", k)}</DataItem>',
                  '    </Geometry>',
                  '    <Attribute Name="radius" AttributeType="Scalar" Center="Node">',
                  '     <DataItem Reference="XML">/Xdmf/Domain/DataItem[@Name="radius"]'
                  '</DataItem>',
                  '    </Attribute>',
                  '    <Attribute Name="velocity" AttributeType="Vector" Center="Node">',
                  f'     <DataItem ItemType="Function" Function="JOIN($0, $1, 0 * $0)" '
                  f'Dimensions="{n} 3">{slab("v_h", k)}{slab("v_v", k)}</DataItem>',
                  '    </Attribute>',
                  '    <Attribute Name="omega" AttributeType="Scalar" Center="Node">',
                  f'     {slab("omega", k)}', '    </Attribute>',
                  '   </Grid>']
    lines += ['  </Grid>',
              '  <Grid Name="container" GridType="Collection" CollectionType="Temporal">']
    for k in range(nsnap):
        pts = container_outline(cfg, float(xs[k]), height)
        coords = " ".join(f"{a:.17g} {b:.17g} 0" for a, b in pts)
        lines += [f'   <Grid Name="container_{k}" GridType="Uniform">',
                  f'    <Time Value="{times[k]:.17g}"/>',
                  f'    <Topology TopologyType="Polyline" NodesPerElement="{len(pts)}" '
                  'NumberOfElements="1"/>',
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
    (default: beside it, ``.dump``); timesteps are the kernel's step numbers."""
    from .safefile import replacing

    path = Path(path)
    out = _output(path, out, ".dump", overwrite)
    res, nsnap, n, times, xs = _snapshots(path)
    cfg = res.config
    r = cfg.granules.radius
    dt = res.info["dt"]
    height = float(np.max(res.z_v)) + 2 * r if res.z_v.size else 2 * r
    ids = np.arange(1, n + 1)
    with replacing(out) as tmp, open(tmp, "w") as fh:
        for k in range(nsnap):
            box = container_outline(cfg, float(xs[k]), height)
            lo, hi = box.min(axis=0), box.max(axis=0)
            fh.write(f"ITEM: TIMESTEP\n{int(round(times[k] / dt))}\n")
            fh.write(f"ITEM: NUMBER OF ATOMS\n{n}\n")
            fh.write("ITEM: BOX BOUNDS ff ff pp\n"
                     f"{lo[0]:.10g} {hi[0]:.10g}\n{min(lo[1], float(np.min(res.z_v[k])) - r):.10g} "
                     f"{max(hi[1], float(np.max(res.z_v[k])) + r):.10g}\n{-r:.10g} {r:.10g}\n")
            fh.write("ITEM: ATOMS id type x y z vx vy vz radius omegaz\n")
            block = np.column_stack([ids, np.ones(n), res.z_h[k], res.z_v[k], np.zeros(n),
                                     res.v_h[k], res.v_v[k], np.zeros(n), np.full(n, r),
                                     res.omega[k]])
            np.savetxt(fh, block, fmt=["%d", "%d"] + ["%.10g"] * 8)
    return out
