# The firmware application's tests (firmware/app) over scripted HALs: qdd_firmware_app alone.
qdd_add_layer_tests(LAYERS app)
