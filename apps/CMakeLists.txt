add_executable(hmdsim main.cpp cli_util.cpp optics_commands.cpp render_commands.cpp scene_commands.cpp
                      track_commands.cpp lut_commands.cpp capture_commands.cpp calibrate_commands.cpp target_flags.cpp
                      pipeline_commands.cpp dataset_commands.cpp distortion_commands.cpp)
target_link_libraries(hmdsim PRIVATE hmd::optics hmd::sim hmd::calib hmd::workflow CLI11::CLI11 hmd_warnings)
# The bundled default headset of `hmdsim pipeline` (its scenes in the source tree).
target_compile_definitions(hmdsim PRIVATE HMDSIM_VERSION="${PROJECT_VERSION}"
                                          HMDSIM_SCENES_DIR="${PROJECT_SOURCE_DIR}/scenes")
# The executable sits at the top of the build tree: ./build/hmdsim.
set_target_properties(hmdsim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
