# Fails when a source of layer LAYER includes a header of a layer it does not use (layers.cmake:
# QDD_LAYER_<layer>_USES). The rules the ctests name:
#   plant (layers.plant_is_physics): cpp/src/plant includes neither the firmware application
#     (firmware/app/*.hpp), a driver (drive/...), the serial client (serial/...), the recorder
#     nor a port: the plant is physics alone, and the drivers that run the app on it live in
#     cpp/src/drive;
#   core (layers.core_is_portable): no header or source of the core (cpp/include, cpp/lib)
#     includes anything from cpp/src or firmware/: the core compiles for the MCU alone;
#   app (layers.app_is_portable): firmware/app includes only the core and itself;
#   record, serial, drive, port (layers.host_libraries_use_what_they_link): each includes
#     only the layers its library links.
# Usage: cmake -DROOT=<repository> -DLAYER=<layer>[,<layer>...] -P tests/cpp/check_layers.cmake
include(${CMAKE_CURRENT_LIST_DIR}/layers.cmake)
if(NOT EXISTS ${ROOT}/firmware/app/finger_app.hpp)
  message(FATAL_ERROR "no firmware/app/finger_app.hpp in ${ROOT}: wrong ROOT?")
endif()
if(NOT DEFINED LAYER)
  set(LAYER plant)
endif()
string(REPLACE "," ";" checked "${LAYER}")
foreach(layer ${checked})
  if(NOT layer IN_LIST QDD_LAYERS)
    message(FATAL_ERROR "unknown layer '${layer}' (layers.cmake: ${QDD_LAYERS})")
  endif()
  set(files "")
  foreach(dir ${QDD_LAYER_${layer}_DIRS})
    file(GLOB_RECURSE found ${ROOT}/${dir}/*.hpp ${ROOT}/${dir}/*.cpp ${ROOT}/${dir}/*.h)
    list(APPEND files ${found})
  endforeach()
  if(NOT files)
    message(FATAL_ERROR "layer ${layer}: no sources in ${QDD_LAYER_${layer}_DIRS}")
  endif()
  set(bad "")
  foreach(f ${files})
    qdd_includes(${f} headers)
    foreach(h ${headers})
      qdd_include_layer(${ROOT} "${h}" used)
      if(used AND NOT used IN_LIST QDD_LAYER_${layer}_USES)
        file(RELATIVE_PATH rel ${ROOT} ${f})
        list(APPEND bad "${rel}: includes \"${h}\" (layer ${used})")
      endif()
    endforeach()
  endforeach()
  if(bad)
    list(JOIN bad "\n  " text)
    if(layer STREQUAL "plant")
      message(FATAL_ERROR "cpp/src/plant must not include the firmware app, a driver or the "
                          "serial client (move the code to cpp/src/drive):\n  ${text}")
    endif()
    list(JOIN QDD_LAYER_${layer}_USES ", " uses)
    list(JOIN QDD_LAYER_${layer}_DIRS ", " dirs)
    message(FATAL_ERROR "layer ${layer} (${dirs}) may include only ${uses}:\n  ${text}")
  endif()
  list(LENGTH files n)
  list(JOIN QDD_LAYER_${layer}_USES ", " uses)
  message(STATUS "layer ${layer}: ${n} files, each includes only ${uses}")
endforeach()
