// AntMaze_UMazeDense-v4's reward (the SAC baseline's "human" reward): exp(-d), d the distance
// between the torso xy (achieved goal) and the goal (desired goal) in metres.
float reward_curriculum(const State& s) {
  return expf(-distance(s.torso_coordinate, s.goal_pos));
}
