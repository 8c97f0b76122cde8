"""The code reads like its physics: no import cycles, the state vector named in one place."""

import ast
import re
from pathlib import Path

import numpy as np

import granudamp as gd
from granudamp.result import state_layout

ROOT = Path(__file__).resolve().parent.parent


def test_the_python_package_has_no_import_cycles():
    graph = {}
    for f in (ROOT / "python" / "granudamp").glob("*.py"):
        deps = set()
        for node in ast.walk(ast.parse(f.read_text())):   # lazy imports inside functions too
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                deps |= {node.module.split(".")[0]} if node.module else {a.name for a in node.names}
        graph[f.stem] = deps - {f.stem}

    def reaches(a, b, seen=()):
        return any(d == b or (d not in seen and reaches(d, b, seen + (d,))) for d in graph.get(a, ()))

    cycles = [m for m in graph if reaches(m, m)]
    assert not cycles, {m: graph[m] for m in cycles}


def test_only_the_layout_module_does_arithmetic_on_state_indices():
    # y(2 + n + k), y(3 + 3*n:...), 2 + 6*n: offsets written by hand
    pattern = re.compile(r"\by\(\s*\d+\s*\+|\b\d+\s*\+\s*\d*\s*\*?\s*n\b\s*[:+)]")
    for f in (ROOT / "fortran").rglob("*.f90"):
        if f.name == "gd_state.f90":
            continue
        for k, line in enumerate(f.read_text().splitlines(), 1):
            code = line.split("!")[0]
            assert not pattern.search(code), f"{f.name}:{k}: {line.strip()}"


def test_python_reads_the_state_vector_in_the_kernels_order():
    cfg = gd.default_config(total_mass=0.3)
    info = cfg.validate()
    st = gd.initial_state(cfg)
    y, pairs, npairs = st.pack(info)
    assert y.size == info["state_size"] == state_layout(info["number"], info["pair_capacity"])[
        "ref_v"].stop
    at = state_layout(info["number"], info["pair_capacity"])
    np.testing.assert_array_equal(y[at["z_v"]], st.z_v)
    assert np.all(np.diff(y[at["z_h"]][:5]) > 0)          # the grid, left to right
