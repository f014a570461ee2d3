// FetchSlide-v2's sparse reward (the HER baseline's): 0 when the puck is within 0.05 m of the goal,
// else -1 (the same test as the env's success and as GoalConditioning, so HER relabels exactly).
float reward_curriculum(const State& s) {
  const float threshold = 0.05f;
  return distance(s.block_position, s.goal_position) < threshold ? 0.0f : -1.0f;
}
