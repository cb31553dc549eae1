# Host-only C++: each area is its own library in its own folder.
foreach(area record plant serial drive port)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
