"""The library layer (the layers: :mod:`qddhand`): what a user builds on any hand --
:mod:`.grasps` (the grasp library, any backend), :mod:`.plot` (pictures, docs/plots.md; the
thesis figures draw with it) and :mod:`.live` (the Jupyter live plot, docs/notebooks.md; the
benchmarks measure it).
"""
