# hmd::core: what every layer shares (the error type, checked assertions, the hash, counter-based
# random numbers, the progress reporter, strict JSON reading, atomic output, self-contained HTML
# pages); the standard library and nlohmann/json (header-only) only.
add_library(hmd_core
  src/check.cpp
  src/error.cpp
  src/html_page.cpp
  src/json_reader.cpp
  src/output.cpp
  src/progress.cpp
  src/text.cpp)
add_library(hmd::core ALIAS hmd_core)
target_include_directories(hmd_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hmd_core PUBLIC nlohmann_json::nlohmann_json PRIVATE hmd_warnings)

# hmd::core_image: image files through OpenImageIO, written atomically. A target of its own so that
# what needs no images (hmd::gaze_lut, an embedded LUT reader) does not link OpenImageIO.
add_library(hmd_core_image src/image_io.cpp)
add_library(hmd::core_image ALIAS hmd_core_image)
target_link_libraries(hmd_core_image PUBLIC hmd::core PRIVATE OpenImageIO::OpenImageIO hmd_warnings)
