"""mkdocs hook: the guide's "Notebooks" section is whatever examples/notebooks/*.ipynb exist.

The notebooks stay where users run them (examples/notebooks/); this hook adds each one to the
build as ``notebooks/<name>.ipynb`` (mkdocs-jupyter renders it without executing it) plus an
index page, so the guide builds with or without them. ``QDDHAND_DOCS_NOTEBOOKS`` (a folder
named ``notebooks``) adds that folder's notebooks too (the guide's test uses it).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import List

from mkdocs.plugins import event_priority
from mkdocs.structure.files import File, Files

ROOT = Path(__file__).resolve().parents[2]
INDEX = "notebooks/index.md"


def notebooks() -> List[Path]:
    """The notebooks to render, by file name (repository first, then the extra folder)."""
    found = {}
    for folder in (ROOT / "examples" / "notebooks", os.environ.get("QDDHAND_DOCS_NOTEBOOKS")):
        if folder and Path(folder).is_dir():
            if Path(folder).name != "notebooks":  # its files are served as notebooks/<name>
                raise ValueError(f"QDDHAND_DOCS_NOTEBOOKS: expected a folder named notebooks, got {folder}")
            for p in sorted(Path(folder).glob("*.ipynb")):
                found.setdefault(p.name, p)
    return list(found.values())


def _title(path: Path) -> str:
    return path.stem.replace("_", " ").capitalize()


def on_config(config):
    entries = [{"About the notebooks": INDEX}]
    entries += [{_title(p): f"notebooks/{p.name}"} for p in notebooks()]
    config["nav"].append({"Notebooks": entries})
    return config


def _index() -> str:
    lines = ["# Notebooks", "",
             "Jupyter notebooks in `examples/notebooks/` of the repository, shown here as they",
             "were last saved (the guide does not run them; the tests do). Each runs top to",
             "bottom on the simulated hand; one line switches it to the virtual hand or to real",
             "fingers. Run them with `pip install '.[notebook]'` and `jupyter lab examples/notebooks`.",
             ""]
    nbs = notebooks()
    if not nbs:
        lines.append("This checkout has no notebooks yet.")
    lines += [f"- [{_title(p)}]({p.name})" for p in nbs]
    return "\n".join(lines) + "\n"


@event_priority(100)  # before mkdocs-jupyter turns .ipynb files into pages
def on_files(files: Files, config) -> Files:
    for p in notebooks():
        # A plain File (mkdocs-jupyter wraps those): notebooks/<name> under the folder's parent.
        files.append(File(f"notebooks/{p.name}", src_dir=str(p.parent.parent),
                          dest_dir=config["site_dir"], use_directory_urls=config["use_directory_urls"]))
    files.append(File.generated(config, INDEX, content=_index()))
    return files
