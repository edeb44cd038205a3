# CMake package config of parallel_ctc's C++ API (installed with the parallel-ctc-native wheel):
#   find_package(parallel_ctc CONFIG REQUIRED)   # CMAKE_PREFIX_PATH=$(parallel-ctc native-prefix)
#   target_link_libraries(my_loop PRIVATE parallel_ctc::parallel_ctc)
# The header <parallel_ctc/realtime.hpp> includes only the C++ standard library (C++17); the library
# links the pin wheel's Pinocchio, found at run time through its rpath (site-packages/cmeel.prefix/lib).
include("${CMAKE_CURRENT_LIST_DIR}/parallel_ctcTargets.cmake")
get_filename_component(_pctc_prefix "${CMAKE_CURRENT_LIST_DIR}/../../" ABSOLUTE)
# the pin wheel's libraries, which libparallel_ctc.so needs: for the linker's check of its dependencies
get_filename_component(_pctc_cmeel_lib "${_pctc_prefix}/../cmeel.prefix/lib" ABSOLUTE)
if(EXISTS "${_pctc_cmeel_lib}")
  set_property(TARGET parallel_ctc::parallel_ctc APPEND PROPERTY INTERFACE_LINK_OPTIONS
               "LINKER:-rpath-link,${_pctc_cmeel_lib}")
endif()
set(parallel_ctc_PREFIX "${_pctc_prefix}")
unset(_pctc_prefix)
unset(_pctc_cmeel_lib)
