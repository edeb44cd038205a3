# The native hot-path kernels of parallel_ctc: a shared library of C++ kernels on the pin wheel's
# Pinocchio (libparallel_ctc, with the real-time C++ API of include/parallel_ctc/realtime.hpp), the
# nanobind module linking it, and the CMake package config for C++ users (find_package(parallel_ctc)).
# Built by scikit-build-core at install time (pip install ./native); see docs/native-backend.md.
cmake_minimum_required(VERSION 3.18...3.31)
project(pctc_native VERSION 0.1.0 LANGUAGES CXX)

# PCTC_PYTHON=OFF: the library alone (a plain CMake build for development, with CMAKE_PREFIX_PATH
# naming the cmeel prefixes of the pin wheel and of cmeel-eigen / cmeel-urdfdom)
option(PCTC_PYTHON "build the nanobind module (pip install ./native)" ON)
if(PCTC_PYTHON AND NOT SKBUILD)
  message(WARNING "this project is built by pip (scikit-build-core): run `pip install ./native` from the parallel_ctc checkout")
endif()

# where the library, the headers and the CMake config go: beside the module in the wheel
if(PCTC_PYTHON)
  set(PCTC_LIB parallel_ctc_native/lib)
  set(PCTC_INC parallel_ctc_native/include)
else()
  set(PCTC_LIB lib)
  set(PCTC_INC include)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# -O2, no -march=native: the kernels link the wheel's libraries, whose Eigen alignment they must share
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")

if(PCTC_PYTHON)
  find_package(Python 3.10 COMPONENTS Interpreter Development.Module REQUIRED)
  find_package(nanobind CONFIG REQUIRED)  # from the build environment's site-packages (scikit-build-core)
  # the pin wheel keeps Pinocchio, its dependencies and their CMake configs under its cmeel prefix
  execute_process(COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
                  OUTPUT_VARIABLE PCTC_CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE PCTC_CMEEL_RC)
  if(NOT PCTC_CMEEL_RC EQUAL 0 OR NOT PCTC_CMEEL_PREFIX)
    message(FATAL_ERROR "`${Python_EXECUTABLE} -m cmeel cmake` failed: is pin (the cmeel wheel) installed?")
  endif()
  list(PREPEND CMAKE_PREFIX_PATH "${PCTC_CMEEL_PREFIX}")
endif()
find_package(pinocchio 4.1.0 EXACT CONFIG REQUIRED)

# the kernels and the real-time API: one shared library whose units share a precompiled header of
# the Pinocchio headers. Installed as parallel_ctc_native/lib/libparallel_ctc.so beside the module;
# it finds the pin wheel's libraries in site-packages/cmeel.prefix/lib through its relative rpath.
add_library(parallel_ctc SHARED
  src/model.cpp src/closure.cpp src/analyze.cpp src/models.cpp src/control.cpp src/plant.cpp src/run.cpp
  src/robot_file.cpp src/realtime.cpp)
target_include_directories(parallel_ctc PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${PCTC_INC}>)
# (BUILD_INTERFACE: the exported target names no Pinocchio target; its users link the library alone)
target_link_libraries(parallel_ctc PRIVATE $<BUILD_INTERFACE:pinocchio::pinocchio_default>)
target_compile_options(parallel_ctc PRIVATE -Wno-deprecated-declarations)
target_compile_definitions(parallel_ctc PRIVATE PCTC_PINOCCHIO_VERSION="${pinocchio_VERSION}")
target_precompile_headers(parallel_ctc PRIVATE src/pch.hpp)
# (no SOVERSION: a wheel holds no symbolic links)
set_target_properties(parallel_ctc PROPERTIES INSTALL_RPATH "$ORIGIN/../../cmeel.prefix/lib")

if(PCTC_PYTHON)
  nanobind_add_module(_pctc_native NB_STATIC src/bindings.cpp)
  target_link_libraries(_pctc_native PRIVATE parallel_ctc pinocchio::pinocchio_default)
  # installed as site-packages/parallel_ctc_native/_pctc_native*.so: the kernels in lib/ beside it, the
  # pin wheel's libraries in site-packages/cmeel.prefix/lib of the environment (no LD_LIBRARY_PATH)
  set_target_properties(_pctc_native PROPERTIES INSTALL_RPATH "$ORIGIN/lib:$ORIGIN/../cmeel.prefix/lib")
  install(TARGETS _pctc_native LIBRARY DESTINATION parallel_ctc_native)
endif()

# ------------------------------------------------------------------ for C++ users (docs/native-backend.md)
# <prefix> = site-packages/parallel_ctc_native (`parallel-ctc native-prefix`): include/parallel_ctc/,
# lib/libparallel_ctc.so, lib/cmake/parallel_ctc/ (find_package(parallel_ctc) with
# CMAKE_PREFIX_PATH=<prefix>); the public header includes nothing but the C++ standard library
install(TARGETS parallel_ctc EXPORT parallel_ctcTargets LIBRARY DESTINATION ${PCTC_LIB})
install(DIRECTORY include/parallel_ctc DESTINATION ${PCTC_INC} FILES_MATCHING PATTERN "*.hpp")
install(EXPORT parallel_ctcTargets NAMESPACE parallel_ctc:: DESTINATION ${PCTC_LIB}/cmake/parallel_ctc)
include(CMakePackageConfigHelpers)
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/parallel_ctcConfigVersion.cmake"
                                 COMPATIBILITY ExactVersion)
install(FILES cmake/parallel_ctcConfig.cmake "${CMAKE_CURRENT_BINARY_DIR}/parallel_ctcConfigVersion.cmake"
        DESTINATION ${PCTC_LIB}/cmake/parallel_ctc)

if(NOT PCTC_PYTHON)
  return()
endif()

# the size and sha256 of the module as installed (after stripping), checked by parallel_ctc before it
# loads it: a truncated or altered module is refused with one line instead of crashing the process
install(CODE [[
  file(GLOB _pctc_mod "${CMAKE_INSTALL_PREFIX}/parallel_ctc_native/_pctc_native*")
  list(GET _pctc_mod 0 _pctc_mod)
  get_filename_component(_pctc_name "${_pctc_mod}" NAME)
  file(SIZE "${_pctc_mod}" _pctc_size)
  file(SHA256 "${_pctc_mod}" _pctc_sha)
  set(_pctc_lib "${CMAKE_INSTALL_PREFIX}/parallel_ctc_native/lib/libparallel_ctc.so")
  file(SIZE "${_pctc_lib}" _pctc_lsize)
  file(SHA256 "${_pctc_lib}" _pctc_lsha)
  file(WRITE "${CMAKE_INSTALL_PREFIX}/parallel_ctc_native/_module_digest.py"
       "\"\"\"The extension module and its kernels' library as the build installed them (written by CMakeLists.txt).\"\"\"\n\nMODULE_NAME = \"${_pctc_name}\"\nMODULE_SIZE = ${_pctc_size}\nMODULE_SHA256 = \"${_pctc_sha}\"\nLIBRARY_SIZE = ${_pctc_lsize}\nLIBRARY_SHA256 = \"${_pctc_lsha}\"\n")
]])

# what the module was built from, checked by parallel_ctc when it loads it: the pin version, and a
# hash of the C++ sources (sha256 of the lines "<path>:<sha256 of the file>", paths sorted)
file(GLOB PCTC_SOURCES RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" CONFIGURE_DEPENDS
     "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp" "${CMAKE_CURRENT_SOURCE_DIR}/src/*.hpp"
     "${CMAKE_CURRENT_SOURCE_DIR}/include/parallel_ctc/*.hpp" "${CMAKE_CURRENT_SOURCE_DIR}/cmake/*.cmake")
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
