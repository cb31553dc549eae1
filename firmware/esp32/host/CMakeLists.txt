# The ESP32 layer on the host (run by run.sh): firmware/esp32/src compiled against SimpleFOC's
# and ArduinoEigen's real sources (QDD_THIRD_PARTY) with the project's stub Arduino/SPI/Wire
# headers (stubs/), linked with the host board model and the project's simulated plant.
cmake_minimum_required(VERSION 3.18)
project(qdd_esp32_host LANGUAGES CXX)

set(QDD_THIRD_PARTY "" CACHE PATH "Folder holding Arduino-FOC-2.4.0/ and ArduinoEigen-0.3.2/")
set(FOC_DIR ${QDD_THIRD_PARTY}/Arduino-FOC-2.4.0/src)
set(ARDUINO_EIGEN_DIR ${QDD_THIRD_PARTY}/ArduinoEigen-0.3.2)
if(NOT EXISTS ${FOC_DIR}/SimpleFOC.h OR NOT EXISTS ${ARDUINO_EIGEN_DIR}/ArduinoEigenDense.h)
  message(FATAL_ERROR "QDD_THIRD_PARTY=${QDD_THIRD_PARTY} holds no SimpleFOC 2.4.0 / ArduinoEigen 0.3.2")
endif()

set(ESP32_DIR ${CMAKE_CURRENT_SOURCE_DIR}/..)
set(REPO_DIR ${ESP32_DIR}/../..)

# The project's own host libraries (core, firmware app, plant), from its own CMake.
set(QDD_BUILD_TESTS OFF CACHE BOOL "" FORCE)
set(QDD_STRICT_CORE OFF CACHE BOOL "" FORCE)
add_subdirectory(${REPO_DIR} qdd EXCLUDE_FROM_ALL)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_EXTENSIONS ON)  # gnu++17, as platformio.ini builds

# The include order of a PlatformIO build: the Eigen shim, the project, the libraries, the core.
set(ARDUINO_INCLUDES ${CMAKE_CURRENT_SOURCE_DIR}/stubs)
set(ARDUINO_SYSTEM_INCLUDES ${FOC_DIR} ${ARDUINO_EIGEN_DIR})
set(PROJECT_INCLUDES ${ESP32_DIR}/eigen_arduino ${ESP32_DIR}/src ${REPO_DIR}/firmware/app
                     ${REPO_DIR}/cpp/include)

# SimpleFOC, every source file, unmodified; its warnings are not ours.
file(GLOB_RECURSE FOC_SOURCES CONFIGURE_DEPENDS ${FOC_DIR}/*.cpp)
add_library(simplefoc STATIC ${FOC_SOURCES})
target_include_directories(simplefoc PUBLIC ${ARDUINO_INCLUDES})
target_include_directories(simplefoc SYSTEM PUBLIC ${FOC_DIR})
target_compile_options(simplefoc PRIVATE -w)

set(FIRMWARE_WARNINGS -Wall -Wextra -Wdouble-promotion -Werror)

# The ESP32 layer (platform_esp32.cpp compiles to nothing off the chip).
file(GLOB ESP32_SOURCES CONFIGURE_DEPENDS ${ESP32_DIR}/src/*.cpp)
list(REMOVE_ITEM ESP32_SOURCES ${ESP32_DIR}/src/main.cpp)
add_library(esp32_layer OBJECT ${ESP32_SOURCES})
target_include_directories(esp32_layer BEFORE PRIVATE ${PROJECT_INCLUDES} ${ARDUINO_INCLUDES})
target_include_directories(esp32_layer SYSTEM PRIVATE ${ARDUINO_SYSTEM_INCLUDES})
target_compile_definitions(esp32_layer PRIVATE EIGEN_NO_MALLOC EIGEN_NO_IO)
target_compile_options(esp32_layer PRIVATE ${FIRMWARE_WARNINGS})
# main.cpp once per finger (QDD_FINGER_ID, as the two PlatformIO environments build it).
foreach(finger 0 1)
  add_library(esp32_main_${finger} OBJECT ${ESP32_DIR}/src/main.cpp)
  target_include_directories(esp32_main_${finger} BEFORE PRIVATE ${PROJECT_INCLUDES} ${ARDUINO_INCLUDES})
  target_include_directories(esp32_main_${finger} SYSTEM PRIVATE ${ARDUINO_SYSTEM_INCLUDES})
  target_compile_definitions(esp32_main_${finger} PRIVATE EIGEN_NO_MALLOC EIGEN_NO_IO QDD_FINGER_ID=${finger})
  target_compile_options(esp32_main_${finger} PRIVATE ${FIRMWARE_WARNINGS})
endforeach()

# The portable sources PlatformIO also compiles (build_src_filter), under the Arduino headers:
# compiled to show they build there; the executable links the same code from qdd's libraries.
file(GLOB PORTABLE_SOURCES CONFIGURE_DEPENDS ${REPO_DIR}/firmware/app/*.cpp ${REPO_DIR}/cpp/lib/*.cpp)
add_library(portable_under_arduino OBJECT ${PORTABLE_SOURCES})
target_include_directories(portable_under_arduino BEFORE PRIVATE ${PROJECT_INCLUDES} ${ARDUINO_INCLUDES})
target_include_directories(portable_under_arduino SYSTEM PRIVATE ${ARDUINO_SYSTEM_INCLUDES})
target_compile_definitions(portable_under_arduino PRIVATE EIGEN_NO_MALLOC EIGEN_NO_IO)
# Compiled only, never linked: -O0 spares the optimiser (the warnings are the point).
target_compile_options(portable_under_arduino PRIVATE -O0 -Wall -Wextra -Wdouble-promotion -Werror
                                                      -include Arduino.h)

add_executable(esp32_host_check host_main.cpp board_model.cpp $<TARGET_OBJECTS:esp32_layer>
                                $<TARGET_OBJECTS:esp32_main_0>)
add_dependencies(esp32_host_check portable_under_arduino)
target_include_directories(esp32_host_check BEFORE PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_INCLUDES})
target_link_libraries(esp32_host_check PRIVATE simplefoc qdd_firmware_app qdd::plant)
target_include_directories(esp32_host_check SYSTEM PRIVATE ${ARDUINO_SYSTEM_INCLUDES})
target_compile_options(esp32_host_check PRIVATE -Wall -Wextra -Werror)

# The ESP32 layer behind a pseudo-terminal in real time, one executable per finger (for
# Hand.connect and the HIL suite; not part of the test step).
foreach(side left right)
  if(side STREQUAL "left")
    set(finger 0)
  else()
    set(finger 1)
  endif()
  add_executable(esp32-virtual-finger-${side} virtual_esp32.cpp board_model.cpp
                 $<TARGET_OBJECTS:esp32_layer> $<TARGET_OBJECTS:esp32_main_${finger}>)
  target_include_directories(esp32-virtual-finger-${side} BEFORE PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_INCLUDES})
  target_include_directories(esp32-virtual-finger-${side} SYSTEM PRIVATE ${ARDUINO_SYSTEM_INCLUDES})
  target_link_libraries(esp32-virtual-finger-${side} PRIVATE simplefoc qdd_firmware_app qdd::plant)
  target_compile_options(esp32-virtual-finger-${side} PRIVATE -Wall -Wextra -Werror)
endforeach()
