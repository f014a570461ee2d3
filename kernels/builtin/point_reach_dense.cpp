// point-reach's dense shaping reward: minus the distance to the goal (m).
float reward_curriculum(const State& s) {
  return -distance(s.position, s.goal);
}
