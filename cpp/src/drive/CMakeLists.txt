# The drivers (host only): the firmware application (firmware/app) run on the simulated plant.
# HandSim runs it on two FingerPlants, FingerDrive on a world simulator's mechanism (MuJoCo),
# DirectHost does for both what a connected host does (path feeder, heartbeat).
add_library(qdd_drive STATIC direct_host.cpp finger_drive.cpp hand_sim.cpp)
add_library(qdd::drive ALIAS qdd_drive)
target_include_directories(qdd_drive PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(qdd_drive PUBLIC qdd_plant qdd_firmware_app qdd_record)
target_compile_options(qdd_drive PRIVATE ${QDD_WARNINGS})
