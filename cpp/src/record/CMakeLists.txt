# The state and recording schema (host only): one table of columns with names, units, frames
# and the backends that produce them, and the per-finger recorder every backend fills.
add_library(qdd_record STATIC schema.cpp recorder.cpp)
add_library(qdd::record ALIAS qdd_record)
target_include_directories(qdd_record PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(qdd_record PUBLIC qdd::core)
target_compile_options(qdd_record PRIVATE ${QDD_WARNINGS})
