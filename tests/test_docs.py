"""The documentation works as written: its Python snippets run, its generated reference
covers every field, and every citation of the model page names a section it has."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

import granudamp as gd
from granudamp import kernel
from granudamp.config import field_reference, reference_markdown

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"

#: pages whose snippets run longer than a few seconds (a whole run each)
SLOW_PAGES = {"README.md", "docs/getting-started.md", "docs/guide/runs.md",
              "docs/guide/beds.md", "docs/guide/viewers.md"}
PAGES = ["README.md", "docs/getting-started.md",
         *sorted(str(p.relative_to(ROOT)) for p in (DOCS / "guide").glob("*.md"))]


def python_blocks(text: str) -> list[str]:
    """The ```python fenced blocks of a Markdown page, in order."""
    return re.findall(r"^```python\n(.*?)^```", text, re.S | re.M)


@pytest.mark.parametrize("page", [pytest.param(p, marks=pytest.mark.slow) if p in SLOW_PAGES
                                  else p for p in PAGES])
def test_the_python_snippets_of_a_page_run_as_written(page, tmp_path, monkeypatch):
    """Each page's snippets, in order and in one namespace, in an empty folder: as a
    reader who copies them would run them."""
    blocks = python_blocks((ROOT / page).read_text())
    if page in ("README.md", "docs/getting-started.md"):
        assert blocks, f"{page} lost its example"
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace: dict = {"__name__": "__main__"}
    for k, code in enumerate(blocks):
        exec(compile(code, f"{page} (python block {k + 1})", "exec"), namespace)


def test_the_readme_is_short_and_keeps_the_two_commands():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 150
    assert ("./scripts/setup.sh && .venv/bin/granudamp sweep --out granudamp_sweep.h5 "
            "--figures figures") in readme
    # the tests' command, as the README writes it, is the one CI runs
    tests = re.findall(r"`(\./scripts/setup\.sh && \.venv/bin/python -m pytest [^`]*tests)`",
                       readme)
    assert len(tests) == 1, tests
    assert tests[0] in (ROOT / ".ci" / "run").read_text()
    assert " -n auto " in tests[0]          # on every core (pytest-xdist, a test extra)


def test_the_generated_reference_holds_every_field_and_unit(tmp_path):
    sys.path.insert(0, str(DOCS / "_ext"))
    try:
        from granudamp_docs import write_generated
    finally:
        sys.path.remove(str(DOCS / "_ext"))
    (tmp_path / "reference").mkdir()
    pages = {p.name: p.read_text() for p in write_generated(tmp_path)}
    assert pages["namelist_fields.md"] == reference_markdown()
    for group, name, default, unit, doc in field_reference():
        assert f"**&{group}**" in pages["namelist_fields.md"]
        assert f"| `{name}` |" in pages["namelist_fields.md"], f"{group}.{name}"
    for which in ("series", "energy", "granules", "info"):
        for name, unit in kernel.units(which).items():
            assert f"| `{name}` | {unit} |" in pages["result_units.md"], f"{which}.{name}"
    namelist_page = (DOCS / "reference" / "namelist.md").read_text()
    assert "_generated/namelist_fields.md" in namelist_page


def _model_sections() -> dict[int, str]:
    text = (DOCS / "model.md").read_text()
    return {int(n): title for n, title in re.findall(r"^## (\d+)\. (.+)$", text, re.M)}


def test_every_citation_of_the_model_page_names_a_section_it_has():
    sections = _model_sections()
    assert sorted(sections) == list(range(1, len(sections) + 1))
    cited = 0
    for path in [*ROOT.glob("fortran/**/*.f90"), *ROOT.glob("python/granudamp/*.py"),
                 *ROOT.glob("tests/*.py")]:
        text = " ".join(path.read_text().replace("!!", " ").replace("#", " ").split())
        outside = set(re.findall(r"\b([A-Z][A-Z_]*\.md)\b", text)) - {"README.md", "CHANGELOG.md"}
        assert not outside, f"{path.name} cites {outside}, which the repository does not hold"
        for refs in re.findall(r"docs/model\.md, Sects?\. ([\d, and-]+)", text):
            for a, b in re.findall(r"(\d+)(?:-(\d+))?", refs):
                for n in range(int(a), int(b or a) + 1):
                    assert n in sections, f"{path.name} cites docs/model.md, Sect. {n}"
                    cited += 1
    assert cited >= 20


def test_the_model_page_states_the_corrected_physics():
    """The two statements a reader is most likely to get wrong: a rolling cylinder carries
    a third of its mass, and a vertical drive's force has the weight subtracted."""
    text = (DOCS / "model.md").read_text()
    assert "carries $m_p/3$, not $m_p$" in text
    assert r"F = F_{cg} - m g" in text


def test_the_version_is_one_number_everywhere():
    import importlib.metadata

    version = gd.__version__
    assert importlib.metadata.version("granudamp") == version
    assert re.search(rf"^version: {re.escape(version)}$", (ROOT / "CITATION.cff").read_text(),
                     re.M)
    assert f"## {version} - " in (ROOT / "CHANGELOG.md").read_text()
    meson = (ROOT / "meson.build").read_text()
    assert re.search(rf"version: '{re.escape(version)}'", meson)


#: Fields whose range holds only beside another setting: that setting, for the probes.
PROBE_CONTEXT = {"container.shape": {"granules.shape": "sphere"},
                 "container.bore_contact": {"granules.shape": "sphere", "container.shape": "bore"},
                 "granules.radius_spread": {"granules.radius_distribution": "uniform",
                                            "granules.columns": 5}}


def _refused(key: str, value) -> str | None:
    """The kernel's message when `key` = `value` is refused on the default case (with its
    PROBE_CONTEXT), else None."""
    cfg = gd.default_config(total_mass=1.0)
    try:
        for other, setting in PROBE_CONTEXT.get(key, {}).items():
            cfg.set(other, setting)
        cfg.set(key, value)
        cfg.plan()
    except gd.ConfigError as err:
        return str(err)
    return None


def _probes(rng: str) -> tuple[list, list]:
    """(values the range refuses, values it accepts) at its bounds (a positive field's
    smallest accepted value depends on others: its default stands for it)."""
    if rng == "> 0":
        return [0.0, -1.0, float("nan")], []
    if rng == ">= 0":
        return [-1e-3, float("nan")], [0.0]
    if rng == "finite":
        return [float("nan"), float("inf")], []
    if rng == "[0, 0.5)":
        return [-1e-3, 0.5], [0.0, 0.499]
    if rng == "[0, 1)":
        return [-1e-3, 1.0], [0.0, 0.999]
    if rng == "(0, 1]":
        return [0.0, 1.001], [1.0]
    if rng == "integer >= 1":
        return [0], [1]
    if rng == "integer >= 0":
        return [-1], [0]
    if rng.startswith("'"):
        return ["no-such-choice"], [c.strip(" '") for c in rng.split(",")]
    assert rng in ("integer", "logical", "path"), rng
    return [], []


def test_the_allowed_values_in_the_reference_are_those_the_kernel_checks():
    """Every field states its allowed values, and the kernel refuses each value outside
    them (naming the field) and accepts the bounds: the reference cannot drift."""
    from granudamp.config import ALLOWED

    keys = [f"{g}.{n}" for g, n, *_ in field_reference()]
    missing = [k for k in keys if k not in ALLOWED]
    assert not missing, f"no allowed values stated in granudamp.config.ALLOWED for {missing}"
    assert not set(ALLOWED) - set(keys)
    for key in keys:
        refused, accepted = _probes(ALLOWED[key][0])
        for value in refused:
            message = _refused(key, value)
            assert message is not None, f"{key} = {value!r} was accepted"
            assert key.split(".")[1] in message, f"{key} = {value!r}: {message}"
        for value in accepted:
            assert _refused(key, value) is None, f"{key} = {value!r}: {_refused(key, value)}"
