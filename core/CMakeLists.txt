# hmd::core: what every layer shares (the error type, checked assertions, the hash, counter-based
# random numbers, the progress reporter, strict JSON reading, atomic output); the standard library
# and nlohmann/json (header-only) only.
add_library(hmd_core
  src/check.cpp
  src/error.cpp
  src/json_reader.cpp
  src/output.cpp
  src/progress.cpp)
add_library(hmd::core ALIAS hmd_core)
target_include_directories(hmd_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hmd_core PUBLIC nlohmann_json::nlohmann_json PRIVATE hmd_warnings)
