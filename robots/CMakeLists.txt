add_library(curricullm_robots STATIC bullet_world.cpp ant_body.cpp ant_env.cpp humanoid_spec.cpp registry.cpp
  pendulum.cpp point_reach.cpp
  fetch_world.cpp fetch_env.cpp antmaze_env.cpp
  robot_model.cpp urdf.cpp humanoid_model.cpp humanoid_env.cpp)
target_link_libraries(curricullm_robots PUBLIC curricullm_core curricullm_bullet PRIVATE tinyxml2::tinyxml2)
# fill_joint_row() repeats sums that Bullet's solver also forms; Bullet's packaged build does not
# fuse multiply-adds, so neither may this file, or its rows would differ from Bullet's in the last
# bit (AntBody.OneBodyJointRowsMoveTheAntAsBulletsOwnRows compares them bitwise; it passes with
# scripts/build-bullet-native's -O3 -march=native Bullet too, where -O3 -march=native here fails).
set_source_files_properties(bullet_world.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
