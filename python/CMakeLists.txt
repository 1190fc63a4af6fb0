# `import hmdsim` (docs/python.md): a pybind11 module over hmd::workflow, built into build/python/.
# Debian's /usr/bin/python3 (which sees python3-numpy and python3-torch), not a pyenv on PATH.
if(EXISTS /usr/bin/python3 AND NOT DEFINED Python_EXECUTABLE)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 CONFIG REQUIRED)
pybind11_add_module(hmdsim_python hmdsim_module.cpp)
set_target_properties(hmdsim_python PROPERTIES OUTPUT_NAME hmdsim LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
target_link_libraries(hmdsim_python PRIVATE hmd::workflow hmd_warnings)
set(HMDSIM_PYTHON_EXECUTABLE ${Python_EXECUTABLE} PARENT_SCOPE)
