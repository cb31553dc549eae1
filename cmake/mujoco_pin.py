"""The wheel's runtime dependencies, with MuJoCo pinned to the release it is built against.

A scikit-build-core dynamic-metadata provider (pyproject.toml, ``[[tool.dynamic-metadata]]``):
the MuJoCo world's step (cpp/bindings/bind_world.cpp) is compiled against the headers of the
mujoco package in the build environment and reads MuJoCo's structs by their layout, so the
wheel requires exactly that release (``mujoco==<its __version__>``) and a fresh install always
gets the library it was built for. The other dependencies are the entry's ``requires``.
"""

from __future__ import annotations

from typing import Any, Dict, List, Mapping

__all__ = ["dynamic_metadata", "dynamic_wheel"]


def _pinned_mujoco() -> str:
    import mujoco  # a build requirement (pyproject.toml [build-system] requires)

    return f"mujoco=={mujoco.__version__}"


def dynamic_metadata(settings: Mapping[str, Any], project: Mapping[str, Any]) -> Dict[str, Any]:
    """``{"dependencies": requires + [mujoco==<the build environment's release>]}``."""
    del project  # unused: everything comes from the entry and the build environment
    requires = settings.get("requires", [])
    if not isinstance(requires, list) or not all(isinstance(r, str) for r in requires):
        raise TypeError("[[tool.dynamic-metadata]] mujoco_pin: requires must be a list of strings")
    if any(r.split(";")[0].strip().lower().startswith("mujoco") for r in requires):
        raise ValueError("[[tool.dynamic-metadata]] mujoco_pin: requires must not name mujoco "
                         "(this provider adds it, pinned to the build's release)")
    deps: List[str] = list(requires) + [_pinned_mujoco()]
    return {"dependencies": deps}


def dynamic_wheel(settings: Mapping[str, Any]) -> Dict[str, bool]:
    """The pin may differ between the sdist and a wheel built from it later (another mujoco in
    that build environment): the sdist marks its dependencies Dynamic (METADATA 2.2)."""
    del settings
    return {"dependencies": True}
