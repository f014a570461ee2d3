add_library(curricullm_robots STATIC bullet_world.cpp ant_body.cpp ant_env.cpp humanoid_spec.cpp pendulum.cpp point_reach.cpp registry.cpp)
target_link_libraries(curricullm_robots PUBLIC curricullm_core PkgConfig::BULLET)
