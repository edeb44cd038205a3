# The native hot-path kernels of parallel_ctc: a nanobind module linking the pin wheel's Pinocchio.
# Built by scikit-build-core at install time (pip install ./native); see docs/native-backend.md.
cmake_minimum_required(VERSION 3.18...3.31)
project(pctc_native LANGUAGES CXX)

if(NOT SKBUILD)
  message(WARNING "this project is built by pip (scikit-build-core): run `pip install ./native` from the parallel_ctc checkout")
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# -O2, no -march=native: the module links the wheel's libraries, whose Eigen alignment it must share
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")

find_package(Python 3.10 COMPONENTS Interpreter Development.Module REQUIRED)
find_package(nanobind CONFIG REQUIRED)  # from the build environment's site-packages (scikit-build-core)

# the pin wheel keeps Pinocchio, its dependencies and their CMake configs under its cmeel prefix
execute_process(COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
                OUTPUT_VARIABLE PCTC_CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE PCTC_CMEEL_RC)
if(NOT PCTC_CMEEL_RC EQUAL 0 OR NOT PCTC_CMEEL_PREFIX)
  message(FATAL_ERROR "`${Python_EXECUTABLE} -m cmeel cmake` failed: is pin (the cmeel wheel) installed?")
endif()
list(PREPEND CMAKE_PREFIX_PATH "${PCTC_CMEEL_PREFIX}")
find_package(pinocchio 4.1.0 EXACT CONFIG REQUIRED)

# the kernels: one object library sharing a precompiled header of the Pinocchio headers
add_library(pctc_core OBJECT
  src/model.cpp src/closure.cpp src/analyze.cpp src/models.cpp src/control.cpp src/plant.cpp src/run.cpp)
target_link_libraries(pctc_core PUBLIC pinocchio::pinocchio_default)
target_compile_options(pctc_core PRIVATE -Wno-deprecated-declarations)
set_target_properties(pctc_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_precompile_headers(pctc_core PRIVATE src/pch.hpp)

nanobind_add_module(_pctc_native NB_STATIC src/bindings.cpp)
target_link_libraries(_pctc_native PRIVATE pctc_core pinocchio::pinocchio_default)
# installed as site-packages/parallel_ctc_native/_pctc_native*.so; the pin wheel's libraries are in
# site-packages/cmeel.prefix/lib of the environment it is installed in (no LD_LIBRARY_PATH)
set_target_properties(_pctc_native PROPERTIES INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib")
install(TARGETS _pctc_native LIBRARY DESTINATION parallel_ctc_native)
# the size and sha256 of the module as installed (after stripping), checked by parallel_ctc before it
# loads it: a truncated or altered module is refused with one line instead of crashing the process
install(CODE [[
  file(GLOB _pctc_mod "${CMAKE_INSTALL_PREFIX}/parallel_ctc_native/_pctc_native*")
  list(GET _pctc_mod 0 _pctc_mod)
  get_filename_component(_pctc_name "${_pctc_mod}" NAME)
  file(SIZE "${_pctc_mod}" _pctc_size)
  file(SHA256 "${_pctc_mod}" _pctc_sha)
  file(WRITE "${CMAKE_INSTALL_PREFIX}/parallel_ctc_native/_module_digest.py"
       "\"\"\"The extension module as the build installed it (written by CMakeLists.txt).\"\"\"\n\nMODULE_NAME = \"${_pctc_name}\"\nMODULE_SIZE = ${_pctc_size}\nMODULE_SHA256 = \"${_pctc_sha}\"\n")
]])

# what the module was built from, checked by parallel_ctc when it loads it: the pin version, and a
# hash of the C++ sources (sha256 of the lines "<path>:<sha256 of the file>", paths sorted)
file(GLOB PCTC_SOURCES RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" CONFIGURE_DEPENDS
     "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp" "${CMAKE_CURRENT_SOURCE_DIR}/src/*.hpp")
list(APPEND PCTC_SOURCES CMakeLists.txt)
list(SORT PCTC_SOURCES)
set(PCTC_HASH_INPUT "")
foreach(f IN LISTS PCTC_SOURCES)
  file(SHA256 "${CMAKE_CURRENT_SOURCE_DIR}/${f}" h)
  string(APPEND PCTC_HASH_INPUT "${f}:${h}\n")
endforeach()
string(SHA256 PCTC_SOURCE_HASH "${PCTC_HASH_INPUT}")
file(CONFIGURE OUTPUT "${CMAKE_CURRENT_BINARY_DIR}/_build_info.py" CONTENT
"\"\"\"What this module was built from (written by CMakeLists.txt at build time).\"\"\"

PIN_VERSION = \"${pinocchio_VERSION}\"
SOURCE_HASH = \"${PCTC_SOURCE_HASH}\"
")
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/_build_info.py" DESTINATION parallel_ctc_native)
