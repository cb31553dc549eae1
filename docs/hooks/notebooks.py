"""mkdocs hook: the guide's "Notebooks" section is whatever examples/notebooks/*.ipynb exist.

The notebooks stay where users run them (examples/notebooks/); this hook adds each one to the
build as ``notebooks/<name>.ipynb`` (mkdocs-jupyter renders it without executing it) and lists
them on the section's first page, ``notebooks.md``: the hand-written page of that name in
docs/ where it exists (the list is appended to it), else a page generated under that name, so
the guide (and every link to notebooks.md) builds with or without them.
``QDDHAND_DOCS_NOTEBOOKS`` (a folder named ``notebooks``) adds that folder's notebooks too (the
guide's test uses it).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import List

from mkdocs.plugins import event_priority
from mkdocs.structure.files import File, Files

ROOT = Path(__file__).resolve().parents[2]
INTRO = "notebooks.md"  # written by hand if the repository has it, else generated
ABOUT = ("Jupyter notebooks in `examples/notebooks/` of the repository, shown here as they were "
         "last saved (the guide does not run them; the tests do).")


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


def _intro(config) -> bool:
    return (Path(config["docs_dir"]) / INTRO).is_file()


def _links(prefix: str) -> List[str]:
    nbs = notebooks()
    if not nbs:
        return ["This checkout has no notebooks yet."]
    return [f"- [{_title(p)}]({prefix}{p.name})" for p in nbs]


def on_config(config):
    first = {"About the notebooks": INTRO}
    config["nav"].append({"Notebooks": [first] + [{_title(p): f"notebooks/{p.name}"}
                                                  for p in notebooks()]})
    return config


@event_priority(100)  # before mkdocs-jupyter turns .ipynb files into pages
def on_files(files: Files, config) -> Files:
    for p in notebooks():
        # A plain File (mkdocs-jupyter wraps those): notebooks/<name> under the folder's parent.
        files.append(File(f"notebooks/{p.name}", src_dir=str(p.parent.parent),
                          dest_dir=config["site_dir"], use_directory_urls=config["use_directory_urls"]))
    if not _intro(config):
        text = "\n".join(["# Notebooks", "", ABOUT, "", *_links("notebooks/")]) + "\n"
        files.append(File.generated(config, INTRO, content=text))
    return files


def on_page_markdown(markdown: str, page, config, files) -> str:
    if page.file.src_uri != INTRO or page.file.generated_by:  # a generated one has its list
        return markdown
    return markdown.rstrip() + "\n\n## The notebooks in this guide\n\n" + ABOUT + "\n\n" + \
        "\n".join(_links("notebooks/")) + "\n"
