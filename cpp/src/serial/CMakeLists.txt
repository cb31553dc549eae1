# The host's serial client of the finger firmware (termios, reader thread, request/reply).
find_package(Threads REQUIRED)
add_library(qdd_serial STATIC port.cpp requests.cpp telemetry.cpp feeder.cpp)
add_library(qdd::serial ALIAS qdd_serial)
target_include_directories(qdd_serial PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(qdd_serial PUBLIC qdd::core qdd::record Threads::Threads)
target_compile_options(qdd_serial PRIVATE ${QDD_WARNINGS})
