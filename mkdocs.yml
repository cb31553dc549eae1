# The user guide and API reference: `pip install '.[docs]'` then `mkdocs build --strict`
# (into build/site; `mkdocs serve` to browse). tests/python/package/test_guide.py builds it.
site_name: qddhand
site_description: Open software stack for impedance-controlled quasi-direct-drive robot hands
docs_dir: docs
site_dir: build/site
exclude_docs: |
  hooks/
theme:
  name: material
nav:
  - Home: index.md
  - User guide:
      - Getting started on the simulated hand: getting-started.md
      - The virtual hand and real fingers: virtual-and-hardware.md
      - Tuning: tuning.md
      - Writing a hardware-in-the-loop test: hil.md
      - Pictures and animations: plots.md
      - Recordings on disk: recordings.md
      - Sweeps, tuning and the reports S1-S3: sweeps.md
      - Calibration and the hidden truth: calibration.md
      - System identification from recordings: identification.md
  - Reference:
      - State and recording schema: state.md
      - The hand (frames, units, parameters, results): hand.md
      - The serial protocol: protocol.md
      - The interface table: interface.md
      - Hardware notes (ESP32 firmware): hardware.md
      - Python API: api.md
  # "Notebooks" is appended by docs/hooks/notebooks.py from examples/notebooks/*.ipynb.
hooks:
  - docs/hooks/notebooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [python]
          options:
            extensions:
              - docs/hooks/sphinx_roles.py:SphinxRoles
            docstring_style: null   # the docstrings are prose (units, docs/ references)
            show_source: false
            show_root_heading: true
            show_if_no_docstring: false
            members_order: source
            heading_level: 2
  - mkdocs-jupyter:
      execute: false            # tests/python executes the notebooks; the guide renders them
      include: ["*.ipynb"]      # notebooks only (not jupytext .py/.md pages)
      include_source: true
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: [!relative $config_dir]   # the repository, wherever mkdocs is run from
      check_paths: true
