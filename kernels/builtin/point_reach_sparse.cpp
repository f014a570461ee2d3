// point-reach's sparse reward (as EnvSpec::goal): 0 within 0.1 m of the goal, -1 otherwise.
float reward_curriculum(const State& s) {
  const float success_distance = 0.1f;
  return distance(s.position, s.goal) < success_distance ? 0.0f : -1.0f;
}
