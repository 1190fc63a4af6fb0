find_package(GTest REQUIRED)
find_package(Ceres 2 REQUIRED)  # the calibration tests check Ceres cost functions directly
include(GoogleTest)

add_executable(hmd_tests
  core_test.cpp
  surface_test.cpp
  medium_test.cpp
  interaction_test.cpp
  camera_test.cpp
  ellipse_test.cpp
  paraxial_test.cpp
  specular_path_test.cpp
  system_file_test.cpp
  scene_test.cpp
  render_test.cpp
  mesh_test.cpp
  appearance_test.cpp
  spectacles_test.cpp
  tracking_eval_test.cpp
  gaze_lut_build_test.cpp
  display_distortion_test.cpp
  model_gaze_test.cpp
  pupil_eye_model_test.cpp
  user_calibration_test.cpp
  calibration_test.cpp
  eye_position_test.cpp
  pipeline_test.cpp
  dataset_test.cpp
  workflow_test.cpp)
target_link_libraries(hmd_tests PRIVATE hmd::core hmd::core_image hmd::optics hmd::sim hmd::tracking hmd::calib hmd::workflow Ceres::ceres GTest::gtest_main hmd_warnings)
target_compile_definitions(hmd_tests PRIVATE HMDSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" HMDSIM_CLI="$<TARGET_FILE:hmdsim>")
add_dependencies(hmd_tests hmdsim)  # workflow_test runs the CLI
gtest_discover_tests(hmd_tests DISCOVERY_TIMEOUT 60)

# The embeddable gaze-LUT reader linked alone, as a tracker links it (std, Eigen, hmd::core).
add_executable(hmd_gaze_lut_tests gaze_lut_test.cpp display_correction_test.cpp)
target_link_libraries(hmd_gaze_lut_tests PRIVATE hmd::gaze_lut GTest::gtest_main hmd_warnings)
target_compile_definitions(hmd_gaze_lut_tests PRIVATE HMDSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(hmd_gaze_lut_tests)

# The trackers linked alone, as a real eye tracker links them (OpenCV, hmd::core, hmd::optics' ellipse);
# the image files of the tests through hmd::core_image.
add_executable(hmd_tracking_tests tracking_test.cpp hybrid_test.cpp)
target_link_libraries(hmd_tracking_tests PRIVATE hmd::tracking hmd::core_image GTest::gtest_main hmd_warnings)
target_compile_definitions(hmd_tracking_tests PRIVATE HMDSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(hmd_tracking_tests)

# The module layering: no upward include (README "Layout").
add_test(NAME layering COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/layering_test.sh ${PROJECT_SOURCE_DIR})

# The CLI as a user drives it: exit codes, --json documents, one-line errors.
add_test(NAME cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:hmdsim> ${PROJECT_SOURCE_DIR})

# Every command and flag the README's table and the docs' code blocks name, in the CLI's help; --json everywhere.
add_test(NAME documented_commands
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/documented_commands_test.py $<TARGET_FILE:hmdsim> ${PROJECT_SOURCE_DIR})

# Datasets end to end: shards as processes, merge, kill -9 and --resume (docs/dataset.md).
add_test(NAME dataset COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/dataset_test.sh $<TARGET_FILE:hmdsim> ${PROJECT_SOURCE_DIR})
# docs/cluster/dataset-slurm.sh on a real one-node Slurm (about 30 s; root and slurm-wlm + munge, else skipped).
add_test(NAME slurm COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.sh $<TARGET_FILE:hmdsim> ${PROJECT_SOURCE_DIR})
set_tests_properties(slurm PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900)

# The Python module: its renders, tracks, LUT queries and datasets against the CLI's (docs/python.md).
if(HMDSIM_BUILD_PYTHON)
  add_test(NAME python COMMAND ${HMDSIM_PYTHON_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/python_test.py)
  set_tests_properties(python PROPERTIES ENVIRONMENT
    "PYTHONPATH=${CMAKE_BINARY_DIR}/python;HMDSIM_SOURCE_DIR=${PROJECT_SOURCE_DIR};HMDSIM_CLI=$<TARGET_FILE:hmdsim>")
  # The PyTorch example: two DataLoader workers rendering on the fly (python3-torch).
  add_test(NAME python_torch_example
           COMMAND ${HMDSIM_PYTHON_EXECUTABLE} ${PROJECT_SOURCE_DIR}/python/examples/torch_dataset.py
                   ${PROJECT_SOURCE_DIR}/scenes/stengel2015.json)
  set_tests_properties(python_torch_example PROPERTIES ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python"
                                                       PASS_REGULAR_EXPRESSION "batch \\(4, 480, 640\\)")
endif()

# scripts/label-consistency.py's counts on a table known by hand (docs/tracking.md).
add_test(NAME label_consistency COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/label_consistency_test.sh ${PROJECT_SOURCE_DIR})

# The sim-to-real benchmark's interface (bench/sim2real/, docs/rendering.md): about 40 s, label "slow".
add_test(NAME sim2real COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sim2real_test.sh $<TARGET_FILE:hmdsim> ${PROJECT_SOURCE_DIR})
set_tests_properties(sim2real PROPERTIES LABELS slow TIMEOUT 600)

# The main job end to end (docs/pipeline.md): about 3 minutes, label "slow".
add_test(NAME pipeline_end_to_end
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/pipeline_e2e.sh $<TARGET_FILE:hmdsim> ${PROJECT_SOURCE_DIR})
set_tests_properties(pipeline_end_to_end PROPERTIES LABELS slow TIMEOUT 1200)
