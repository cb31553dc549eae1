# The drivers' tests (cpp/src/drive: HandSim, FingerDrive, DirectHost): qdd_drive, which links
# the plant, the firmware app and the recorder.
qdd_add_layer_tests(LAYERS drive)
