# The portable core: header-mostly, float or double, no heap, no exceptions, no iostream.
# Firmware, plant, bindings and tests only link it.
add_library(qdd_core STATIC lib/core.cpp)
add_library(qdd::core ALIAS qdd_core)
target_include_directories(qdd_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qdd_core PUBLIC Eigen3::Eigen)
# Eigen must not assume a heap or exceptions on the MCU either.
target_compile_definitions(qdd_core PUBLIC EIGEN_NO_MALLOC EIGEN_NO_IO)
target_compile_options(qdd_core PRIVATE ${QDD_WARNINGS})
file(GLOB QDD_CORE_EXTRA_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lib/*.cpp)
target_sources(qdd_core PRIVATE ${QDD_CORE_EXTRA_SOURCES})

if(QDD_STRICT_CORE)
  # The same sources as the firmware sees them: no exceptions, no RTTI, warnings are errors.
  add_library(qdd_core_strict OBJECT ${QDD_CORE_EXTRA_SOURCES})
  target_include_directories(qdd_core_strict PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(qdd_core_strict PRIVATE Eigen3::Eigen)
  target_compile_definitions(qdd_core_strict PRIVATE EIGEN_NO_MALLOC EIGEN_NO_IO)
  # -Wdouble-promotion: the float instantiations must not silently compute in double (the MCU's
  # FPU is single precision); lib/core_functions.cpp instantiates every core template.
  target_compile_options(qdd_core_strict PRIVATE ${QDD_WARNINGS} -Werror -Wdouble-promotion
                                                 -fno-exceptions -fno-rtti)
endif()

if(QDD_BUILD_HOST)
  add_subdirectory(src)
endif()
