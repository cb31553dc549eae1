"""The user guide builds from the repository (mkdocs.yml, docs/) with warnings as errors, has its
pages, renders the notebooks without running them, documents every public name of qddhand, and
cites nothing users do not have. One build (about 6 s here) serves every check."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import qddhand

ROOT = Path(__file__).resolve().parents[3]
PAGES = ["index", "getting-started", "virtual-and-hardware", "tuning", "hil", "plots",
         "recordings", "state", "hand", "protocol", "hardware", "api", "notebooks"]
# A notebook made here: had the build executed it, its code would fail the build; its saved
# output must appear as saved.
SAVED_OUTPUT = "saved output, not recomputed: 42"


def _tiny_notebook(folder: Path) -> Path:
    import nbformat  # installed with mkdocs-jupyter (the docs and test extras)
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_markdown_cell("# Guide test notebook\n\nA cell of prose."),
                nbformat.v4.new_code_cell("raise SystemExit('the guide must not run notebooks')",
                                          outputs=[nbformat.v4.new_output("stream", text=SAVED_OUTPUT)])]
    folder.mkdir(parents=True)
    path = folder / "guide_test_notebook.ipynb"
    nbformat.write(nb, str(path))
    return path


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("guide")
    _tiny_notebook(tmp / "extra" / "notebooks")
    env = dict(os.environ, QDDHAND_DOCS_NOTEBOOKS=str(tmp / "extra" / "notebooks"),
               NO_MKDOCS_2_WARNING="1")
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f",
                           str(ROOT / "mkdocs.yml"), "-d", str(tmp / "site")],
                          capture_output=True, text=True, env=env, timeout=300,
                          cwd=tmp)  # mkdocs-jupyter caches in ./.cache: keep it out of the tree
    assert proc.returncode == 0, ("mkdocs build --strict failed (pip install '.[docs]'):\n"
                                  + proc.stdout[-3000:] + proc.stderr[-5000:])
    return tmp / "site"


def _page(site: Path, name: str) -> str:
    path = site / ("index.html" if name == "index" else f"{name}/index.html")
    assert path.is_file(), f"no page {name}"
    return path.read_text()


def test_every_page_is_built(site):
    for name in PAGES:
        assert "<h1" in _page(site, name), name


def test_every_repository_notebook_is_rendered_unexecuted(site):
    names = [p.stem for p in sorted((ROOT / "examples" / "notebooks").glob("*.ipynb"))]
    names.append("guide_test_notebook")
    index = _page(site, "notebooks")
    for stem in names:
        assert f'href="{stem}/"' in index, stem  # listed on the section's index page
        assert (site / "notebooks" / stem / "index.html").is_file(), stem
    page = (site / "notebooks" / "guide_test_notebook" / "index.html").read_text()
    assert "Guide test notebook" in page and SAVED_OUTPUT in page


def test_api_reference_lists_the_public_names(site):
    page = _page(site, "api")
    ids = set(re.findall(r'id="(qddhand[\w.]*)"', page))
    for name in qddhand.__all__:
        want = "qddhand._core" if name == "core" else f"qddhand.{name}"
        assert want in ids, f"{want} is not in the API reference"
    for member in ("Hand.simulated", "Hand.connect", "Hand.record", "Finger.cartesian_impedance",
                   "Recording.save", "Recording.to_pandas", "plot.draw_hand", "plot.timeseries",
                   "plot.animate", "plot.animate_world", "_core.HandFrame"):
        assert f"qddhand.{member}" in ids, member
    # Sphinx roles in docstrings become code (docs/hooks/sphinx_roles.py), not raw text.
    assert not re.search(r":(class|func|meth|mod):`", page)


def test_schema_page_has_every_column_and_fault(site):
    page = _page(site, "state")
    for col in qddhand.schema.SCHEMA:
        assert f"<code>{col['name']}</code>" in page, col["name"]
    for name in qddhand.schema.FAULTS:
        assert f"<code>{name}</code>" in page, name


def test_hardware_notes_are_the_firmware_readme_included(site):
    page = _page(site, "hardware")
    first = (ROOT / "firmware" / "esp32" / "README.md").read_text().splitlines()[0].lstrip("# ")
    assert first.split(" (")[0] in page and "--8&lt;--" not in page and "--8<--" not in page


def test_guide_cites_nothing_users_do_not_have(site):
    shared = re.compile(r"\.\./shared|/work/shared|\bSP" + r"EC\b")
    sources = [ROOT / "mkdocs.yml", *(ROOT / "docs").rglob("*.md"), *(ROOT / "docs").rglob("*.py")]
    hits = [str(p) for p in sources if shared.search(p.read_text())]
    hits += [str(p) for p in site.rglob("*.html") if shared.search(p.read_text())]
    assert not hits, hits


def _python_blocks(page: str) -> list:
    return re.findall(r"```python\n(.*?)```", (ROOT / "docs" / page).read_text(), re.S)


def test_guide_examples_run_on_the_simulated_hand(tmp_path):
    """Every Python example of the guide's pages for the simulated hand runs as printed (the
    HIL page's example is a test function: defining it is what it does here)."""
    pages = {page: _python_blocks(page) for page in ("getting-started.md", "tuning.md",
                                                     "plots.md", "hil.md")}
    n = sum(len(b) for b in pages.values())
    assert n >= 8
    # The blocks of one page run in order in one namespace, as a reader would type them.
    code = ("import matplotlib\nmatplotlib.use('svg')\n"  # a user's choice; the package keeps it
            "pages = " + repr(pages) + "\nfor page, blocks in pages.items():\n    ns = {}\n"
            "    for b in blocks:\n        exec(compile(b, page, 'exec'), ns)\n"
            "assert matplotlib.get_backend() == 'svg'\nprint('ran', " + str(n) + ")\n")
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert f"ran {n}" in proc.stdout
    for written in ("hand.png", "steps.png", "run.gif", "step.png", "series.png"):
        assert (tmp_path / written).stat().st_size > 1000, written
