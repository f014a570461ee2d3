// Gymnasium Pendulum-v1's reward: -(theta^2 + 0.1 theta_dot^2 + 0.001 torque^2) on the state the
// torque acted on (theta normalised to [-pi, pi)).
float reward_curriculum(const State& s) {
  const float w_angle = 1.0f;
  const float w_velocity = 0.1f;
  const float w_torque = 0.001f;
  return -(w_angle * square(s.theta) + w_velocity * square(s.theta_dot) +
           w_torque * square(s.torque));
}
