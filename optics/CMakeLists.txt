add_library(hmd_optics
  src/camera.cpp
  src/chain.cpp
  src/coating.cpp
  src/ellipse.cpp
  src/frames.cpp
  src/interaction.cpp
  src/medium.cpp
  src/specular_path.cpp
  src/surface.cpp
  src/system.cpp)
add_library(hmd::optics ALIAS hmd_optics)
target_include_directories(hmd_optics PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hmd_optics PUBLIC hmd::core Eigen3::Eigen PRIVATE hmd_warnings)
