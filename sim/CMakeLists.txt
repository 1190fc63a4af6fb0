# hmd::sim: file formats and (from the renderer issue on) the scene, Embree renderer and sensor.
add_library(hmd_sim
  src/built_headset.cpp
  src/calibrated_scene.cpp
  src/capture_set.cpp
  src/dataset.cpp
  src/geometry_json.cpp
  src/ior_bench.cpp
  src/iris_lighting.cpp
  src/iris_texture.cpp
  src/sclera_texture.cpp
  src/optics_dust.cpp
  src/optics_haze.cpp
  src/haze_lighting.cpp
  src/labels.cpp
  src/lens_mask.cpp
  src/mesh.cpp
  src/point_cloud.cpp
  src/render_geometry.cpp
  src/render_job.cpp
  src/renderer.cpp
  src/scene.cpp
  src/scene_file.cpp
  src/sensor.cpp
  src/skin_texture.cpp
  src/spectacle_lighting.cpp
  src/spectacles.cpp
  src/surface_lighting.cpp
  src/system_file.cpp
  src/target_capture.cpp
  src/user_eye.cpp)
add_library(hmd::sim ALIAS hmd_sim)
target_include_directories(hmd_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hmd_sim PUBLIC hmd::optics hmd::core_image nlohmann_json::nlohmann_json
                              PRIVATE embree TBB::tbb TinyGLTF::TinyGLTF hmd_warnings)
