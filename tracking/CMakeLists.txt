# hmd::tracking: what a real eye tracker links: frames and lens masks read as images, glints, ellipse
# fits, the pupil trackers (hybrid, the paper's, Starburst, threshold) and sequence tracking, their
# overlays. OpenCV (filters, morphology, inpainting, contours, hulls), hmd::core and hmd::optics'
# Eigen-only ellipse type; no Ceres, NLopt, Embree or scene.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc)
add_library(hmd_tracking
  src/blobs.cpp
  src/ellipse_fit.cpp
  src/eye_image.cpp
  src/glints.cpp
  src/hybrid_candidates.cpp
  src/hybrid_confidence.cpp
  src/hybrid_edges.cpp
  src/hybrid_fit.cpp
  src/hybrid_tracker.cpp
  src/overlay.cpp
  src/pupil.cpp
  src/pupil_shape.cpp
  src/starburst.cpp
  src/stengel_tracker.cpp
  src/threshold_tracker.cpp)
add_library(hmd::tracking ALIAS hmd_tracking)
target_include_directories(hmd_tracking PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(hmd_tracking SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(hmd_tracking PUBLIC hmd::core hmd::optics opencv_core opencv_imgproc
                                   PRIVATE hmd::core_image hmd_warnings)
