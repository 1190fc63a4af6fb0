# hmd::calib: image features (pupil, glints, lens mask, ellipse fits), the pupil trackers and their
# evaluation, the calibration steps (Ceres, NLopt) and the LUT builders (the reader is hmd::gaze_lut).
# OpenCV supplies filters, morphology, inpainting, contours and hulls; the algorithms' logic is ours.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc calib3d)
find_package(Ceres 2 REQUIRED)
find_package(NLopt REQUIRED CONFIG)
if(TARGET NLopt::nlopt_cxx)
  set(HMD_NLOPT NLopt::nlopt_cxx)
else()
  set(HMD_NLOPT NLopt::nlopt)
endif()

add_library(hmd_calib
  src/blobs.cpp
  src/camera_calibration.cpp
  src/ellipse_fit.cpp
  src/eye_image.cpp
  src/eye_position.cpp
  src/frame_perturbation.cpp
  src/gaze_eval.cpp
  src/gaze_lut_build.cpp
  src/glints.cpp
  src/headset_pose.cpp
  src/hybrid_candidates.cpp
  src/hybrid_confidence.cpp
  src/hybrid_edges.cpp
  src/hybrid_fit.cpp
  src/hybrid_tracker.cpp
  src/lens_holder.cpp
  src/lens_ior.cpp
  src/lens_profile.cpp
  src/pupil.cpp
  src/pupil_eval.cpp
  src/pupil_shape.cpp
  src/starburst.cpp
  src/stengel_tracker.cpp
  src/threshold_tracker.cpp)
add_library(hmd::calib ALIAS hmd_calib)
target_include_directories(hmd_calib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(hmd_calib SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(hmd_calib PUBLIC hmd::sim hmd::gaze_lut opencv_core opencv_imgproc
                                PRIVATE opencv_calib3d Ceres::ceres ${HMD_NLOPT} TBB::tbb hmd_warnings)
