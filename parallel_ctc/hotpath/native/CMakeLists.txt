# The native hot-path kernels of parallel_ctc: a nanobind module linking the pin wheel's Pinocchio.
# Configured and built by build.py (parallel-ctc build-native); see docs/native-backend.md.
cmake_minimum_required(VERSION 3.18...3.31)
project(pctc_native LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# -O2, no -march=native: the module links the wheel's libraries, whose Eigen alignment it must share
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")

find_package(Python 3.10 COMPONENTS Interpreter Development.Module REQUIRED)
find_package(nanobind CONFIG REQUIRED)
find_package(pinocchio CONFIG REQUIRED)  # from the pin wheel's prefix (python -m cmeel cmake)

# the kernels: one object library sharing a precompiled header of the Pinocchio headers
add_library(pctc_core OBJECT
  src/model.cpp src/closure.cpp src/analyze.cpp src/models.cpp src/control.cpp src/plant.cpp src/run.cpp)
target_link_libraries(pctc_core PUBLIC pinocchio::pinocchio_default)
target_compile_options(pctc_core PRIVATE -Wno-deprecated-declarations)
set_target_properties(pctc_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_precompile_headers(pctc_core PRIVATE src/pch.hpp)

nanobind_add_module(_pctc_native NB_STATIC src/bindings.cpp)
target_link_libraries(_pctc_native PRIVATE pctc_core pinocchio::pinocchio_default)
# the wheel's libraries are found at run time through an rpath to the prefix (no LD_LIBRARY_PATH)
get_filename_component(PCTC_PIN_LIBDIR "${pinocchio_DIR}/../.." ABSOLUTE)
set_target_properties(_pctc_native PROPERTIES BUILD_RPATH "${PCTC_PIN_LIBDIR}" INSTALL_RPATH "${PCTC_PIN_LIBDIR}")
