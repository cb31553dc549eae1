# The C++ tests, in folders that mirror the layers (layers.cmake, README.md's map of the code):
# tests/cpp/<layer>/test_*.cpp, one GoogleTest executable each, linked to its folder's layers'
# libraries only, so a test that calls above its layer fails to link and one that includes a
# header from above fails the build (check_test_includes.cmake). A folder whose libraries are
# not built (QDD_BUILD_HOST=OFF: the core alone) is skipped.
find_package(GTest REQUIRED)
include(GoogleTest)
include(${CMAKE_CURRENT_SOURCE_DIR}/layers.cmake)

# qdd_add_test(NAME LAYERS layer... [HELPERS folder...]): the test NAME.cpp of this folder,
# linked to the libraries of LAYERS (each brings what it links itself) and GoogleTest; its
# includes may name those layers (and what they use) and the helpers beside it or in HELPERS
# (folders of tests/cpp, e.g. a port test using the firmware tests' scripted HAL).
function(qdd_add_test name)
  cmake_parse_arguments(T "" "" "LAYERS;HELPERS" ${ARGN})
  set(libs "")
  set(uses "")
  foreach(layer ${T_LAYERS})
    if(NOT layer IN_LIST QDD_LAYERS)
      message(FATAL_ERROR "${name}: unknown layer '${layer}' (layers.cmake: ${QDD_LAYERS})")
    endif()
    list(APPEND libs ${QDD_LAYER_${layer}_LIB})
    list(APPEND uses ${QDD_LAYER_${layer}_USES})
  endforeach()
  list(REMOVE_DUPLICATES uses)
  set(helpers "")
  foreach(h ${T_HELPERS})
    list(APPEND helpers ${QDD_TESTS_DIR}/${h})
  endforeach()
  set(src ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
  set(stamp ${CMAKE_CURRENT_BINARY_DIR}/${name}.layers)
  file(GLOB helper_headers ${CMAKE_CURRENT_SOURCE_DIR}/*.hpp)
  foreach(dir ${helpers})
    file(GLOB found ${dir}/*.hpp)
    list(APPEND helper_headers ${found})
  endforeach()
  list(JOIN uses "," uses_arg)
  list(JOIN helpers "," helpers_arg)
  add_custom_command(
    OUTPUT ${stamp}
    COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -DSOURCE=${src} -DUSES=${uses_arg}
            -DHELPERS=${helpers_arg} -DSTAMP=${stamp}
            -P ${QDD_TESTS_DIR}/check_test_includes.cmake
    DEPENDS ${src} ${helper_headers} ${QDD_TESTS_DIR}/check_test_includes.cmake
            ${QDD_TESTS_DIR}/layers.cmake
    COMMENT "Checking that ${name} includes only ${uses_arg}"
    VERBATIM)
  # The stamp as a source: the check runs before the test compiles, and again when it changes.
  add_executable(${name} ${src} ${stamp})
  target_include_directories(${name} PRIVATE ${helpers})
  target_link_libraries(${name} PRIVATE ${libs} GTest::gtest GTest::gtest_main)
  target_compile_options(${name} PRIVATE ${QDD_WARNINGS} -Werror)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

# qdd_add_layer_tests(LAYERS ... [HELPERS ...]): qdd_add_test for every test_*.cpp of this folder.
function(qdd_add_layer_tests)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
  if(NOT sources)
    message(FATAL_ERROR "no test_*.cpp in ${CMAKE_CURRENT_SOURCE_DIR}")
  endif()
  foreach(src ${sources})
    get_filename_component(name ${src} NAME_WE)
    qdd_add_test(${name} ${ARGN})
  endforeach()
endfunction()

set(QDD_TESTS_DIR ${CMAKE_CURRENT_SOURCE_DIR})
file(GLOB stray CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
if(stray)
  message(FATAL_ERROR "tests/cpp/test_*.cpp is not built: put each test in the folder of its "
                      "layer (tests/cpp/<layer>/): ${stray}")
endif()
# Lowest layer first. Without the host libraries (QDD_BUILD_HOST=OFF) the core's tests alone.
add_subdirectory(core)
if(QDD_BUILD_HOST)
  foreach(folder firmware plant record serial drive port)
    add_subdirectory(${folder})
  endforeach()
endif()

# The layers' rules on the sources (check_layers.cmake).
function(qdd_add_layer_check name layers)
  add_test(NAME ${name}
           COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -DLAYER=${layers} -P
                   ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.cmake)
endfunction()
qdd_add_layer_check(layers.plant_is_physics plant)
qdd_add_layer_check(layers.core_is_portable core)
qdd_add_layer_check(layers.app_is_portable app)
qdd_add_layer_check(layers.host_libraries_use_what_they_link record,serial,drive,port)
