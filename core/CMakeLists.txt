add_library(curricullm_core STATIC
  schema.cpp obs_layout.cpp columns.cpp rng.cpp env.cpp thread_pool.cpp batch_env.cpp io.cpp json_line.cpp goal_ranges.cpp kernel_guard.cpp
  cluster.cpp)
target_link_libraries(curricullm_core PUBLIC TBB::tbb Threads::Threads)
# MPI (scale-out, core/cluster.h) only where CMake found it: without it there is one rank.
if(CURRICULLM_HAS_MPI)
  target_compile_definitions(curricullm_core PRIVATE CURRICULLM_HAS_MPI)
  target_link_libraries(curricullm_core PUBLIC MPI::MPI_C)
endif()
