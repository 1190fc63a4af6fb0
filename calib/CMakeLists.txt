# hmd::calib (features, calibration steps, LUTs) starts with the pupil-tracking issue; until then it
# is an interface target that fixes its place in the layering: calib -> sim -> optics.
add_library(hmd_calib INTERFACE)
add_library(hmd::calib ALIAS hmd_calib)
target_link_libraries(hmd_calib INTERFACE hmd::sim)
