# The layers of README.md's map of the code as one table, read by the tests' CMake
# (qdd_add_test links a test to its layers' libraries) and by the checks (check_layers.cmake:
# the sources; check_test_includes.cmake: a test's includes, at build time).
#   QDD_LAYER_<layer>_LIB   the layer's library
#   QDD_LAYER_<layer>_DIRS  its sources (relative to the repository)
#   QDD_LAYER_<layer>_USES  the layers its sources and tests may include: itself and every layer
#                           its library links, directly or not (the list is the closure)
# A layer's headers are included as "<area>/name.hpp" (the core's as "qdd/..."), except the
# firmware app's, which are included by their bare name ("finger_app.hpp").
set(QDD_LAYERS core app record plant serial drive port)
set(QDD_LAYER_core_LIB qdd::core)
set(QDD_LAYER_core_DIRS cpp/include cpp/lib)
set(QDD_LAYER_core_USES core)
set(QDD_LAYER_app_LIB qdd_firmware_app)
set(QDD_LAYER_app_DIRS firmware/app)
set(QDD_LAYER_app_USES app core)
set(QDD_LAYER_record_LIB qdd_record)
set(QDD_LAYER_record_DIRS cpp/src/record)
set(QDD_LAYER_record_USES record core)
set(QDD_LAYER_plant_LIB qdd_plant)
set(QDD_LAYER_plant_DIRS cpp/src/plant)
set(QDD_LAYER_plant_USES plant core)
set(QDD_LAYER_serial_LIB qdd_serial)
set(QDD_LAYER_serial_DIRS cpp/src/serial)
set(QDD_LAYER_serial_USES serial record core)
set(QDD_LAYER_drive_LIB qdd_drive)
set(QDD_LAYER_drive_DIRS cpp/src/drive)
set(QDD_LAYER_drive_USES drive plant app record core)
set(QDD_LAYER_port_LIB qdd_port)
set(QDD_LAYER_port_DIRS cpp/src/port)
set(QDD_LAYER_port_USES port app serial record core)

# qdd_include_layer(ROOT HEADER OUT): the layer whose header HEADER (as written between the
# quotes or brackets of an #include) is, or "" (the standard library, Eigen, GoogleTest, POSIX,
# a test's own helpers).
function(qdd_include_layer root header out)
  set(layer "")
  if(header MATCHES "^(qdd|plant|record|serial|drive|port)/")
    set(layer ${CMAKE_MATCH_1})
    if(layer STREQUAL "qdd")
      set(layer core)
    endif()
  elseif(NOT header MATCHES "/" AND EXISTS ${root}/firmware/app/${header})
    set(layer app)
  endif()
  set(${out} "${layer}" PARENT_SCOPE)
endfunction()

# qdd_includes(FILE OUT): the headers FILE includes, as written, one per #include line.
function(qdd_includes file out)
  file(STRINGS ${file} lines REGEX "^[ \t]*#[ \t]*include")
  set(headers "")
  foreach(line ${lines})
    if(line MATCHES "#[ \t]*include[ \t]*[<\"]([^>\"]+)[>\"]")
      list(APPEND headers ${CMAKE_MATCH_1})
    endif()
  endforeach()
  set(${out} "${headers}" PARENT_SCOPE)
endfunction()
