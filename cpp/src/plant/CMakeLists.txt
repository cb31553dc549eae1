# The simulated plant (host only): motors, driver, sensors and finger mechanics; HandSim runs
# the firmware application (firmware/app) on it, FingerDrive on a world simulator's mechanism.
add_library(qdd_plant STATIC direct_host.cpp finger_plant.cpp hand_sim.cpp)
add_library(qdd::plant ALIAS qdd_plant)
target_include_directories(qdd_plant PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(qdd_plant PUBLIC qdd::core qdd_firmware_app qdd_record)
target_compile_options(qdd_plant PRIVATE ${QDD_WARNINGS})
