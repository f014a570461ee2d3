add_library(curricullm_core STATIC
  schema.cpp obs_layout.cpp columns.cpp rng.cpp env.cpp thread_pool.cpp batch_env.cpp io.cpp json_line.cpp goal_ranges.cpp kernel_guard.cpp)
target_link_libraries(curricullm_core PUBLIC TBB::tbb Threads::Threads)
