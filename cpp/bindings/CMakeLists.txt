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
# The MuJoCo world's step (bind_world.cpp, its only one) needs MuJoCo's struct layouts: the
# headers the mujoco Python package ships (no linking: its functions come from the loaded
# library), and that package's release, which the wheel then requires exactly
# (cmake/mujoco_pin.py, pyproject.toml).
execute_process(COMMAND ${Python_EXECUTABLE} -c
                "import mujoco, os; print(os.path.join(os.path.dirname(mujoco.__file__), 'include')); print(mujoco.__version__)"
                OUTPUT_VARIABLE QDD_MUJOCO_PROBE OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
string(REPLACE "\n" ";" QDD_MUJOCO_PROBE "${QDD_MUJOCO_PROBE}")
list(LENGTH QDD_MUJOCO_PROBE QDD_MUJOCO_PROBE_N)
if(NOT QDD_MUJOCO_PROBE_N EQUAL 2)
  message(FATAL_ERROR "qddhand: the mujoco Python package is not importable by ${Python_EXECUTABLE}; "
                      "the MuJoCo world's step is compiled against its headers (pip install mujoco)")
endif()
list(GET QDD_MUJOCO_PROBE 0 QDD_MUJOCO_INCLUDE)
list(GET QDD_MUJOCO_PROBE 1 QDD_MUJOCO_RELEASE)
if(NOT EXISTS "${QDD_MUJOCO_INCLUDE}/mujoco/mujoco.h")
  message(FATAL_ERROR "qddhand: mujoco ${QDD_MUJOCO_RELEASE} ships no headers in ${QDD_MUJOCO_INCLUDE}")
endif()
target_include_directories(_core SYSTEM PRIVATE ${QDD_MUJOCO_INCLUDE})
target_compile_definitions(_core PRIVATE QDD_MUJOCO_RELEASE="${QDD_MUJOCO_RELEASE}")
message(STATUS "qddhand: MuJoCo world step against mujoco ${QDD_MUJOCO_RELEASE} (headers ${QDD_MUJOCO_INCLUDE})")
