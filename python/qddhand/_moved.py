"""The package's former module paths, one table: each old dotted name imports the module that
now holds its code, the same module object (so ``qddhand.sim.SimBackend``, ``from qddhand.hand
import Recording`` and the private names tests use keep working), and ``python -m
qddhand.<old>`` runs the new module as ``__main__``.

:class:`MovedFinder` sits first on ``sys.meta_path`` (``qddhand/__init__.py`` installs it,
before any old path can be imported) and answers only for the names of :data:`MOVED` and the
submodules of the moved packages. A loaded alias is the new module itself: ``sys.modules`` holds
it under both names, and its ``__name__`` and ``__spec__`` stay the new ones.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
import types
from typing import Optional, Sequence

__all__ = ["MOVED", "MovedFinder", "install", "new_name"]

#: old dotted name -> new dotted name (the layers: qddhand/__init__.py).
MOVED = {
    "qddhand.config": "qddhand.api.config",
    "qddhand.schema": "qddhand.api.schema",
    "qddhand.paths": "qddhand.api.paths",
    "qddhand.hand": "qddhand.api.hand",
    "qddhand.sim": "qddhand.backends.sim",
    "qddhand.remote": "qddhand.backends.serial",
    "qddhand.virtual": "qddhand.backends.virtual",
    "qddhand.faultline": "qddhand.backends.faultline",
    "qddhand.world.backend": "qddhand.backends.mujoco",
    "qddhand.recfile": "qddhand.recording.recfile",
    "qddhand.grasps": "qddhand.library.grasps",
    "qddhand.plot": "qddhand.library.plot",
    "qddhand.live": "qddhand.library.live",
    "qddhand.sweep": "qddhand.studies.sweep",
    "qddhand.trials": "qddhand.studies.trials",
    "qddhand.tune": "qddhand.studies.tune",
    "qddhand.ident": "qddhand.studies.ident",  # and its submodules: qddhand.ident.fit, ...
    "qddhand.ident.report": "qddhand.thesis.ident_report",
    "qddhand.experiments": "qddhand.thesis.experiments",
    "qddhand.world.experiments": "qddhand.thesis.world_experiments",
    "qddhand.world.palm_experiments": "qddhand.thesis.palm_experiments",
    "qddhand.results": "qddhand.thesis.results",
    "qddhand.results_table": "qddhand.thesis.results_table",
    "qddhand.sweep_reports": "qddhand.thesis.sweep_reports",
    "qddhand.stability": "qddhand.thesis.stability",
    "qddhand.link_bench": "qddhand.bench.link_bench",
    "qddhand.sweep_bench": "qddhand.bench.sweep_bench",
    "qddhand.world.bench": "qddhand.bench.world_bench",
    "qddhand.cli": "qddhand.tools.cli",
    "qddhand.monitor": "qddhand.tools.monitor",
    "qddhand.demo": "qddhand.tools.demo",
    "qddhand.notebook": "qddhand.tools.notebook",
    "qddhand.pytest_plugin": "qddhand.tools.pytest_plugin",
    "qddhand.protocol_doc": "qddhand.tools.protocol_doc",
}


#: A former submodule that left its moved package (qddhand.ident.report), also under the
#: package's new name: ``from qddhand.ident import report`` imports ``<ident's new name>.report``.
_BESIDE = {f"{MOVED[parent]}.{child}": new for old, new in MOVED.items()
           for parent, _, child in [old.rpartition(".")] if parent in MOVED}


def new_name(old: str) -> Optional[str]:
    """The new dotted name of a former one (a moved module or a submodule of a moved
    package), or None when ``old`` did not move."""
    if old in MOVED:
        return MOVED[old]
    if old in _BESIDE:
        return _BESIDE[old]
    parent, _, child = old.rpartition(".")
    moved_parent = new_name(parent) if parent else None
    return f"{moved_parent}.{child}" if moved_parent else None


class _AliasLoader(importlib.abc.Loader):
    """Loads an old name as the new module (imported first), the same object."""

    def __init__(self, new: str):
        self.new = new

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        module = importlib.import_module(self.new)
        self._spec = module.__spec__  # the import system sets __spec__ to the alias's: restored
        return module

    def exec_module(self, module: types.ModuleType) -> None:
        module.__spec__ = self._spec  # the module ran already, under its new name

    def get_code(self, fullname: str) -> types.CodeType:
        """What ``python -m <old>`` (runpy) runs: the new module as ``__main__``, under its own
        name and package (so its relative imports resolve)."""
        source = f"import runpy\nrunpy.run_module({self.new!r}, run_name='__main__', alter_sys=True)\n"
        return compile(source, f"<{fullname}, moved to {self.new}>", "exec")

    def is_package(self, fullname: str) -> bool:
        return False  # runpy: run get_code, not <old>.__main__


class MovedFinder(importlib.abc.MetaPathFinder):
    """Finds the old names of :data:`MOVED` (see the module docstring)."""

    def find_spec(self, fullname: str, path: Optional[Sequence[str]] = None,
                  target: Optional[types.ModuleType] = None) -> Optional[importlib.machinery.ModuleSpec]:
        if not fullname.startswith("qddhand."):
            return None
        new = new_name(fullname)
        if new is None:
            return None
        return importlib.util.spec_from_loader(fullname, _AliasLoader(new))


def install() -> None:
    """Puts one :class:`MovedFinder` first on ``sys.meta_path`` (before the path finder, which
    would otherwise load a moved package's submodule a second time under its old name)."""
    if not any(isinstance(f, MovedFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, MovedFinder())
