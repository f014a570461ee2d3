// AntMaze_UMaze-v4's sparse reward (the HER baseline's): 1 when the torso xy is within 0.45 m of
// the goal, else 0 (the same test as the env's success).
float reward_curriculum(const State& s) {
  const float threshold = 0.45f;
  return distance(s.torso_coordinate, s.goal_pos) <= threshold ? 1.0f : 0.0f;
}
