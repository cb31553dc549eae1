# The serial client's tests (cpp/src/serial): qdd_serial, and the firmware app as the device at
# the pseudo-terminal's other end.
qdd_add_layer_tests(LAYERS serial app)
