# Firmware pieces that build on the host (the portable app and the virtual hand).
foreach(part app host)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
