# realtime_loop: parallel_ctc's controllers in a 1 kHz C++ loop, no Python (realtime_loop.cpp);
# rt_thread: the controller in a periodic SCHED_FIFO thread, as on a PREEMPT_RT machine (rt_thread.cpp).
#   cmake -S examples/cpp -B build -DCMAKE_PREFIX_PATH=$(parallel-ctc native-prefix)
#   cmake --build build && build/realtime_loop --robot fivebar.pctc --controller overconstraint_free --paper
#   build/rt_thread --robot fivebar.pctc --controller overconstraint_free --seconds 2
cmake_minimum_required(VERSION 3.18...3.31)
project(parallel_ctc_realtime_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
find_package(parallel_ctc CONFIG REQUIRED)  # from the parallel-ctc-native wheel: parallel-ctc native-prefix
find_package(Threads REQUIRED)
add_executable(realtime_loop realtime_loop.cpp)
target_link_libraries(realtime_loop PRIVATE parallel_ctc::parallel_ctc)
add_executable(rt_thread rt_thread.cpp)
target_link_libraries(rt_thread PRIVATE parallel_ctc::parallel_ctc Threads::Threads)
