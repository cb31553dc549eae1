# Eigen 3.4, from one of two places:
#   pypi    the cmeel-eigen build requirement (<some sys.path entry>/cmeel.prefix/share/eigen3).
#           pip builds the package in an isolated environment whose requirements sit in an
#           overlay folder on sys.path that sysconfig does not name, so every sys.path entry of
#           the build's interpreter is searched.
#   system  find_package's usual search (Debian's libeigen3-dev: /usr/share/eigen3/cmake).
# QDD_EIGEN=auto (default) tries pypi first when scikit-build-core builds the Python package
# (SKBUILD is set) and system first otherwise (the C++ test builds); QDD_EIGEN=pypi or system
# allows only that one.
set(QDD_EIGEN "auto" CACHE STRING "Where Eigen 3.4 comes from: auto, pypi or system")
set_property(CACHE QDD_EIGEN PROPERTY STRINGS auto pypi system)

function(qdd_eigen_from_pypi)
  if(Python_EXECUTABLE)
    set(python "${Python_EXECUTABLE}")
  elseif(Python3_EXECUTABLE)
    set(python "${Python3_EXECUTABLE}")
  else()
    find_package(Python COMPONENTS Interpreter QUIET)
    set(python "${Python_EXECUTABLE}")
  endif()
  if(NOT python)
    return()
  endif()
  # One prefix per line, in sys.path order, only those that hold an Eigen CMake package.
  execute_process(
    COMMAND "${python}" -c [=[
import os, sys
seen = []
for entry in sys.path:
    prefix = os.path.join(os.path.abspath(entry or "."), "cmeel.prefix")
    if prefix not in seen and os.path.isfile(os.path.join(prefix, "share", "eigen3", "cmake", "Eigen3Config.cmake")):
        seen.append(prefix)
print("\n".join(seen))
]=]
    OUTPUT_VARIABLE prefixes OUTPUT_STRIP_TRAILING_WHITESPACE
    RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0 OR prefixes STREQUAL "")
    return()
  endif()
  string(REPLACE "\n" ";" prefixes "${prefixes}")
  find_package(Eigen3 3.4 CONFIG QUIET PATHS ${prefixes} NO_DEFAULT_PATH)
  if(Eigen3_FOUND)
    set(Eigen3_FOUND TRUE PARENT_SCOPE)
    set(Eigen3_DIR "${Eigen3_DIR}" PARENT_SCOPE)
    set(Eigen3_VERSION "${Eigen3_VERSION}" PARENT_SCOPE)
    set(QDD_EIGEN_FROM "the PyPI build requirement cmeel-eigen" PARENT_SCOPE)
  endif()
endfunction()

macro(qdd_eigen_from_system)
  find_package(Eigen3 3.4 CONFIG QUIET)
  if(Eigen3_FOUND)
    set(QDD_EIGEN_FROM "the system")
  endif()
endmacro()

if(QDD_EIGEN STREQUAL "pypi")
  qdd_eigen_from_pypi()
elseif(QDD_EIGEN STREQUAL "system")
  qdd_eigen_from_system()
elseif(QDD_EIGEN STREQUAL "auto")
  if(SKBUILD)
    qdd_eigen_from_pypi()
    if(NOT Eigen3_FOUND)
      qdd_eigen_from_system()
    endif()
  else()
    qdd_eigen_from_system()
    if(NOT Eigen3_FOUND)
      qdd_eigen_from_pypi()
    endif()
  endif()
else()
  message(FATAL_ERROR "QDD_EIGEN must be auto, pypi or system (got '${QDD_EIGEN}')")
endif()

if(NOT Eigen3_FOUND OR NOT TARGET Eigen3::Eigen)
  message(FATAL_ERROR
    "Eigen 3.4 not found (QDD_EIGEN=${QDD_EIGEN}). 'pip install .' brings it as the cmeel-eigen "
    "build requirement; for a plain CMake build install libeigen3-dev, or pip install cmeel-eigen "
    "into the Python that CMake finds.")
endif()
message(STATUS "Eigen ${Eigen3_VERSION} from ${QDD_EIGEN_FROM} (${Eigen3_DIR})")
