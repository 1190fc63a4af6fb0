# hmd::calib: the calibration steps (Ceres, NLopt), the LUT builders (the reader is hmd::gaze_lut),
# the trackers' evaluation on rendered and real sets and the shape prior's trace (the trackers are
# hmd::tracking). OpenCV supplies the target detection's corner refinement.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc calib3d)
find_package(Ceres 2 REQUIRED)
find_package(NLopt REQUIRED CONFIG)
if(TARGET NLopt::nlopt_cxx)
  set(HMD_NLOPT NLopt::nlopt_cxx)
else()
  set(HMD_NLOPT NLopt::nlopt)
endif()

add_library(hmd_calib
  src/camera_calibration.cpp
  src/display_distortion.cpp
  src/eye_registration.cpp
  src/frame_perturbation.cpp
  src/gaze_eval.cpp
  src/gaze_lut_build.cpp
  src/glint_features.cpp
  src/glint_lut.cpp
  src/headset_pose.cpp
  src/label_overlay.cpp
  src/lens_holder.cpp
  src/lens_ior.cpp
  src/lens_profile.cpp
  src/model_gaze.cpp
  src/pupil_eye_model.cpp
  src/user_calibration.cpp
  src/pupil_eval.cpp
  src/pupil_shape_trace.cpp)
add_library(hmd::calib ALIAS hmd_calib)
target_include_directories(hmd_calib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(hmd_calib SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(hmd_calib PUBLIC hmd::sim hmd::gaze_lut hmd::tracking hmd::core_image opencv_core opencv_imgproc
                                PRIVATE opencv_calib3d Ceres::ceres ${HMD_NLOPT} TBB::tbb hmd_warnings)
