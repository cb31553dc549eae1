# The simulated plant's tests (cpp/src/plant): physics alone, qdd_plant.
qdd_add_layer_tests(LAYERS plant)
