"""pytest plugin shipped with qddhand (registered through the ``pytest11`` entry point).

``pytest --qddhand=sim`` | ``--qddhand=virtual`` | ``--qddhand=/dev/ttyUSB0,/dev/ttyUSB1`` selects
the backend that the ``hand`` fixture opens. Filled in by the HIL work (issue 4).
"""
