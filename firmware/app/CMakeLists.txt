# The portable finger firmware: scheduler, protocol server, watchdog, limits. The same sources
# compile for the ESP32 (firmware/esp32), the bare-metal check (firmware/toolchain) and the host.
add_library(qdd_firmware_app STATIC finger_app.cpp finger_server.cpp finger_calibration.cpp
                                     motor_alignment.cpp)
target_include_directories(qdd_firmware_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qdd_firmware_app PUBLIC qdd::core)
target_compile_options(qdd_firmware_app PRIVATE ${QDD_WARNINGS} -Werror -fno-exceptions -fno-rtti)
