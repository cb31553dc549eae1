"""The thesis layer (the layers: :mod:`qddhand`): the reproductions behind ``qddhand
reproduce`` and their registry (:mod:`.results`; docs/hand.md section 6) --
:mod:`.experiments` (R1-R6, R16 on the internal plant), :mod:`.world_experiments` (R7-R13)
and :mod:`.palm_experiments` (R14-R15) in the MuJoCo world, :mod:`.sweep_reports` (S1, S2),
:mod:`.stability` (S3), :mod:`.ident_report` (I1) and :mod:`.results_table` (README's table).
Each registers a result, so the reports over many trials sit here, above the studies they run.
"""
