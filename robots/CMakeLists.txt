add_library(curricullm_robots STATIC bullet_world.cpp ant_body.cpp ant_env.cpp humanoid_spec.cpp registry.cpp
  pendulum.cpp point_reach.cpp
  fetch_world.cpp fetch_env.cpp antmaze_env.cpp
  robot_model.cpp urdf.cpp humanoid_model.cpp humanoid_env.cpp)
target_link_libraries(curricullm_robots PUBLIC curricullm_core curricullm_bullet PRIVATE tinyxml2::tinyxml2)
