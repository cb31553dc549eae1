# The state schema and recorder's tests (cpp/src/record): qdd_record.
qdd_add_layer_tests(LAYERS record)
