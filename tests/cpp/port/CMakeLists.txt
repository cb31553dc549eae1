# The finger port's tests (cpp/src/port: AppPort, LinkPort): qdd_port (the firmware app and the
# serial client); the firmware tests' scripted HAL and the serial tests' pty device as helpers.
qdd_add_layer_tests(LAYERS port HELPERS firmware serial)
