# hmd::core: what every layer shares (the error type, checked assertions, the hash, counter-based
# random numbers, the progress reporter); the standard library only.
add_library(hmd_core
  src/check.cpp
  src/error.cpp
  src/progress.cpp)
add_library(hmd::core ALIAS hmd_core)
target_include_directories(hmd_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hmd_core PRIVATE hmd_warnings)
