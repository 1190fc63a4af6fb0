find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(hmd_tests
  surface_test.cpp
  medium_test.cpp
  interaction_test.cpp
  camera_test.cpp
  paraxial_test.cpp
  specular_path_test.cpp
  system_file_test.cpp)
target_link_libraries(hmd_tests PRIVATE hmd::optics hmd::sim GTest::gtest_main hmd_warnings)
target_compile_definitions(hmd_tests PRIVATE HMDSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(hmd_tests DISCOVERY_TIMEOUT 60)

# The CLI as a user drives it: exit codes, --json documents, one-line errors.
add_test(NAME cli.ior_json COMMAND hmdsim optics ior pmma --wavelength-nm 830 --json)
set_tests_properties(cli.ior_json PROPERTIES PASS_REGULAR_EXPRESSION "\"n\": 1\\.4837[89]")
add_test(NAME cli.paraxial_gle COMMAND hmdsim optics paraxial ${PROJECT_SOURCE_DIR}/scenes/eyes/gullstrand-legrand.json --json)
set_tests_properties(cli.paraxial_gle PROPERTIES PASS_REGULAR_EXPRESSION "\"power_D\": 59\\.9")
add_test(NAME cli.trace_dk1 COMMAND hmdsim optics trace ${PROJECT_SOURCE_DIR}/scenes/lenses/dk1.json
         --origin-mm 0,5,-12 --dir 0,0,1 --json)
set_tests_properties(cli.trace_dk1 PROPERTIES PASS_REGULAR_EXPRESSION "\"status\": \"ok\"")
add_test(NAME cli.unknown_material COMMAND hmdsim optics ior unobtainium --wavelength-nm 830)
set_tests_properties(cli.unknown_material PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli.bad_vector COMMAND hmdsim optics trace ${PROJECT_SOURCE_DIR}/scenes/lenses/dk1.json --dir 0,0)
set_tests_properties(cli.bad_vector PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli.missing_file COMMAND hmdsim optics paraxial /nonexistent/system.json)
set_tests_properties(cli.missing_file PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli.bad_flag COMMAND hmdsim optics paraxial --no-such-flag)
set_tests_properties(cli.bad_flag PROPERTIES WILL_FAIL TRUE)
