# The private compiled module qddhand._core: one bind_<area>.cpp per area, exceptions only here.
find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 CONFIG REQUIRED)
file(GLOB QDD_BIND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
pybind11_add_module(_core ${QDD_BIND_SOURCES})
target_link_libraries(_core PRIVATE qdd::core)
foreach(lib qdd_record qdd_plant qdd_drive qdd_serial qdd_firmware_app qdd_virtual_hand)
  if(TARGET ${lib})
    target_link_libraries(_core PRIVATE ${lib})
  endif()
endforeach()
target_compile_options(_core PRIVATE -Wall -Wextra)
target_compile_definitions(_core PRIVATE QDD_VERSION="${SKBUILD_PROJECT_VERSION}")
install(TARGETS _core LIBRARY DESTINATION qddhand)
# The MuJoCo world's C++ step (bind_world.cpp) needs MuJoCo's struct layouts: the headers the
# mujoco Python package ships (no linking: its functions come from the loaded library).
execute_process(COMMAND ${Python_EXECUTABLE} -c
                "import mujoco, os; print(os.path.join(os.path.dirname(mujoco.__file__), 'include'))"
                OUTPUT_VARIABLE QDD_MUJOCO_INCLUDE OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(QDD_MUJOCO_INCLUDE AND EXISTS "${QDD_MUJOCO_INCLUDE}/mujoco/mujoco.h")
  target_include_directories(_core SYSTEM PRIVATE ${QDD_MUJOCO_INCLUDE})
  target_compile_definitions(_core PRIVATE QDD_WITH_MUJOCO)
  message(STATUS "qddhand: MuJoCo world step in C++ (headers ${QDD_MUJOCO_INCLUDE})")
endif()
