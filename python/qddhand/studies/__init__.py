"""The studies layer (the layers: :mod:`qddhand`): many trials of a hand --
:mod:`.sweep` (local processes or a Dask cluster -> one DataFrame, resumable;
docs/sweeps.md), :mod:`.trials` (ready-made trials: circle, smack-and-snatch), :mod:`.tune`
(Optuna gain tuning under constraints) and :mod:`.ident` (system identification from
recordings, docs/identification.md).
"""
