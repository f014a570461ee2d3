// FetchSlideDense-v2's reward (the SAC baseline's "human" reward): minus the distance between the
// puck (achieved goal) and the goal (desired goal), in metres.
float reward_curriculum(const State& s) {
  return -distance(s.block_position, s.goal_position);
}
