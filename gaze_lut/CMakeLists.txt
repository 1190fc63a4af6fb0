# hmd::gaze_lut: the gaze LUT file's reader, index and query (docs/lut-format.md) and the display
# correction file's (docs/distortion.md), for a real tracker or VR runtime to embed: the standard
# library, Eigen, the header-only nlohmann/json and hmd::core only.
add_library(hmd_gaze_lut src/gaze_lut.cpp src/display_correction.cpp)
add_library(hmd::gaze_lut ALIAS hmd_gaze_lut)
target_include_directories(hmd_gaze_lut PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hmd_gaze_lut PUBLIC hmd::core Eigen3::Eigen PRIVATE hmd_warnings)
