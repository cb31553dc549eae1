"""The API layer, the lowest (the layers: :mod:`qddhand`): the Hand and its fingers
(:mod:`.hand`), the hand description (:mod:`.config`), the state and recording schema
(:mod:`.schema`), path segments (:mod:`.paths`), the exception classes (:mod:`.errors`), the
protocol every backend serves (:mod:`.backend`) and the C++ core's maths and types as the
layers above use them (:mod:`.core`). It imports nothing of the package above it.
"""
