# The portable core's tests (cpp/include/qdd, cpp/lib): linked to qdd::core alone.
qdd_add_layer_tests(LAYERS core)
