find_package(benchmark REQUIRED)
add_executable(optics_bench optics_bench.cpp)
target_link_libraries(optics_bench PRIVATE hmd::optics hmd::sim benchmark::benchmark hmd_warnings)
target_compile_definitions(optics_bench PRIVATE HMDSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(render_bench render_bench.cpp)
target_link_libraries(render_bench PRIVATE hmd::sim benchmark::benchmark hmd_warnings)
target_compile_definitions(render_bench PRIVATE HMDSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(track_bench track_bench.cpp)
target_link_libraries(track_bench PRIVATE hmd::calib benchmark::benchmark hmd_warnings)
target_compile_definitions(track_bench PRIVATE HMDSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(lut_bench lut_bench.cpp)
target_link_libraries(lut_bench PRIVATE hmd::calib benchmark::benchmark hmd_warnings)
target_compile_definitions(lut_bench PRIVATE HMDSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(dataset_bench dataset_bench.cpp)
target_link_libraries(dataset_bench PRIVATE hmd::sim benchmark::benchmark hmd_warnings)
target_compile_definitions(dataset_bench PRIVATE HMDSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(distortion_bench distortion_bench.cpp)
target_link_libraries(distortion_bench PRIVATE hmd::calib benchmark::benchmark hmd_warnings)
target_compile_definitions(distortion_bench PRIVATE HMDSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(gaze_bench gaze_bench.cpp)
target_link_libraries(gaze_bench PRIVATE hmd::calib benchmark::benchmark hmd_warnings)
target_compile_definitions(gaze_bench PRIVATE HMDSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
