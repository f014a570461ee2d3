// The paper's "Basic Locomotion" reward for `humanoid-velocity` (CurricuLLM appendix, first
// subtask of the humanoid curriculum): a weighted sum of -|command - velocity| per axis (x, y
// 0.2; yaw rate 0.4), -|orientation deviation| 0.1, -|base height difference| 0.05,
// -sum |torque| 0.05 and an alive bonus of 1.0. All values are the schema's normalised ones.
float reward_curriculum(const State& s) {
  const float w_lin_vel_x = 0.2f;
  const float w_lin_vel_y = 0.2f;
  const float w_yaw_rate = 0.4f;
  const float w_orientation = 0.1f;
  const float w_height = 0.05f;
  const float w_torque = 0.05f;
  const float w_alive = 1.0f;

  float err_lin_vel_x = fabsf(s.command[0] - s.base_lin_vel[0]);
  float err_lin_vel_y = fabsf(s.command[1] - s.base_lin_vel[1]);
  float err_yaw_rate = fabsf(s.command[2] - s.base_ang_vel[2]);
  float orientation = fabsf(s.nonflat_base_orientation);
  float height = fabsf(s.base_height_diff);
  float torque = sum_abs(s.torques);

  return -w_lin_vel_x * err_lin_vel_x - w_lin_vel_y * err_lin_vel_y - w_yaw_rate * err_yaw_rate -
         w_orientation * orientation - w_height * height - w_torque * torque + w_alive * s.is_alive;
}
