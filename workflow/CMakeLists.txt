# hmd::workflow: the jobs the CLI and the Python module run, as typed calls (COLMAP's controllers
# are the model): the capture sets, each calibration step with its result file's writer and reader,
# calibrate-all, the gaze LUT jobs and the pipeline with its report. Steps print nothing: they
# return their documents and summary lines, and long jobs pass lines to a Log as they happen.
add_library(hmd_workflow
  src/calibrate_all.cpp
  src/distortion_jobs.cpp
  src/camera_step.cpp
  src/capture.cpp
  src/eye_step.cpp
  src/frames.cpp
  src/gaze_job.cpp
  src/headset_step.cpp
  src/lens_holder_step.cpp
  src/lens_ior_step.cpp
  src/lens_profile_step.cpp
  src/lut_jobs.cpp
  src/optics_jobs.cpp
  src/pipeline.cpp
  src/pipeline_report.cpp
  src/pose_steps.cpp
  src/render_step.cpp
  src/report_plots.cpp
  src/report.cpp
  src/track_job.cpp
  src/user_step.cpp)
add_library(hmd::workflow ALIAS hmd_workflow)
target_include_directories(hmd_workflow PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hmd_workflow PUBLIC hmd::calib hmd::tracking hmd::sim hmd::gaze_lut hmd::core hmd::core_image
                                   PRIVATE hmd_warnings)
