# The libFuzzer targets (docs/reliability.md): one executable a reader of untrusted files, built by
# scripts/fuzz.sh with clang, ASan and UBSan; seed corpora in fuzz/corpus/<target>/.
add_library(hmd_fuzz_support STATIC fuzz_support.cpp)
target_link_libraries(hmd_fuzz_support PUBLIC hmd::core)
target_compile_definitions(hmd_fuzz_support PUBLIC HMDSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

set(HMD_FUZZ_TARGETS scene set system dataset tolerances capture gltf point_cloud image gaze_lut glint_lut labels
                     pupil_table display_correction user)
foreach(name IN LISTS HMD_FUZZ_TARGETS)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE hmd_fuzz_support hmd::sim hmd::calib hmd::tracking hmd::gaze_lut
                                             hmd::core_image)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
endforeach()
list(TRANSFORM HMD_FUZZ_TARGETS PREPEND fuzz_ OUTPUT_VARIABLE HMD_FUZZ_EXECUTABLES)
add_custom_target(fuzz_targets DEPENDS ${HMD_FUZZ_EXECUTABLES})
