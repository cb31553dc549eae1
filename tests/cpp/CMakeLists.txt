# One GoogleTest executable per test_*.cpp, linked to the core and whatever host libraries exist.
find_package(GTest REQUIRED)
include(GoogleTest)
set(QDD_TEST_LIBS qdd::core)
foreach(lib qdd_plant qdd_drive qdd_serial qdd_firmware_app)
  if(TARGET ${lib})
    list(APPEND QDD_TEST_LIBS ${lib})
  endif()
endforeach()
file(GLOB QDD_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${QDD_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE ${QDD_TEST_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_options(${name} PRIVATE ${QDD_WARNINGS} -Werror)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endforeach()
# The layers (README.md's map of the code): the plant is physics alone, so nothing under
# cpp/src/plant includes the firmware application (a header of firmware/app), a driver
# (cpp/src/drive) or the serial client.
add_test(NAME layers.plant_is_physics
         COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR} -P
                 ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.cmake)
