# The simulated plant (host only): motors, driver, sensors and finger mechanics -- physics
# alone, no firmware application (the drivers that run the app on it are cpp/src/drive).
add_library(qdd_plant STATIC finger_plant.cpp)
add_library(qdd::plant ALIAS qdd_plant)
target_include_directories(qdd_plant PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(qdd_plant PUBLIC qdd::core)
target_compile_options(qdd_plant PRIVATE ${QDD_WARNINGS})
