# Eigen 3.4: from the system (Debian's libeigen3-dev) or, when pip builds the package in an
# isolated environment, from the cmeel-eigen build requirement (site-packages/cmeel.prefix).
find_package(Eigen3 3.4 CONFIG QUIET)
if(NOT Eigen3_FOUND)
  find_package(Python COMPONENTS Interpreter QUIET)
  if(Python_EXECUTABLE)
    execute_process(
      COMMAND "${Python_EXECUTABLE}" -c
              "import sysconfig, os; print(os.path.join(sysconfig.get_paths()['purelib'], 'cmeel.prefix'))"
      OUTPUT_VARIABLE QDD_CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE)
    find_package(Eigen3 3.4 CONFIG QUIET PATHS "${QDD_CMEEL_PREFIX}" NO_DEFAULT_PATH)
  endif()
endif()
if(NOT Eigen3_FOUND)
  message(FATAL_ERROR "Eigen 3.4 not found: install libeigen3-dev, or pip install cmeel-eigen")
endif()
message(STATUS "Eigen ${Eigen3_VERSION} from ${Eigen3_DIR}")
