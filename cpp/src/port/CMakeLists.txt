# The finger port (host only, headers): FingerPort and AppPort over the firmware app in process
# (finger_port.hpp), LinkPort over the serial client (link_port.hpp).
add_library(qdd_port INTERFACE)
add_library(qdd::port ALIAS qdd_port)
target_include_directories(qdd_port INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(qdd_port INTERFACE qdd_firmware_app qdd_serial)
