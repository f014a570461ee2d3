// The reward API: everything an LLM-written reward function may call.
//
// Reward code is one scalar function for one environment,
//     float reward_curriculum(const State& s)
// where `State` is generated from the env's schema (s.base_lin_vel[0], s.is_alive, ...; the
// values are the schema's normalised ones). This header is self-contained (no system headers):
// the JIT compiles snippets against it in a sandbox with no file system, and the build compiles
// the built-in rewards against the very same text ahead of time, so every built-in reward has a
// JIT twin from one source. Functions are declared as the C library's, so both compilers treat
// them as builtins (sqrtf/fabsf/fminf/fmaxf become instructions; expf/logf/sinf/cosf/powf have
// vector variants in glibc's libmvec). tanhf is defined here through expf so it vectorises too.
#ifndef CURRICULLM_REWARD_API_H
#define CURRICULLM_REWARD_API_H

extern "C" {
float fabsf(float x);
float sqrtf(float x);
float expf(float x);
float logf(float x);
float sinf(float x);
float cosf(float x);
float powf(float x, float y);
float fminf(float x, float y);
float fmaxf(float x, float y);
}

namespace curricullm_api {
// tanh(x) = sign(x) (1 - e^(-2|x|)) / (1 + e^(-2|x|)); odd Taylor series near 0 for accuracy.
inline float tanh_impl(float x) {
  float a = fabsf(x);
  float e = expf(-2.0f * a);
  float t = (1.0f - e) / (1.0f + e);
  float small = a * (1.0f - a * a * (1.0f / 3.0f));
  float r = a < 0.004f ? small : t;
  return x < 0.0f ? -r : r;
}
}  // namespace curricullm_api

inline float tanhf(float x) {
  return curricullm_api::tanh_impl(x);
}
inline float clampf(float x, float lo, float hi) {
  return fminf(fmaxf(x, lo), hi);
}
inline float square(float x) {
  return x * x;
}

// Fixed-size array helpers; `a` is a schema variable such as s.joint_vel.
template <int N>
inline float sum(const float (&a)[N]) {
  float r = 0.0f;
  for (int i = 0; i < N; ++i) r += a[i];
  return r;
}
template <int N>
inline float sum_sq(const float (&a)[N]) {
  float r = 0.0f;
  for (int i = 0; i < N; ++i) r += a[i] * a[i];
  return r;
}
template <int N>
inline float sum_abs(const float (&a)[N]) {
  float r = 0.0f;
  for (int i = 0; i < N; ++i) r += fabsf(a[i]);
  return r;
}
template <int N>
inline float mean(const float (&a)[N]) {
  return sum(a) * (1.0f / N);
}
template <int N>
inline float max_abs(const float (&a)[N]) {
  float r = 0.0f;
  for (int i = 0; i < N; ++i) r = fmaxf(r, fabsf(a[i]));
  return r;
}
template <int N>
inline float norm(const float (&a)[N]) {
  return sqrtf(sum_sq(a));
}
template <int N>
inline float dot(const float (&a)[N], const float (&b)[N]) {
  float r = 0.0f;
  for (int i = 0; i < N; ++i) r += a[i] * b[i];
  return r;
}
// Squared and plain Euclidean distance between two equally sized variables.
template <int N>
inline float distance_sq(const float (&a)[N], const float (&b)[N]) {
  float r = 0.0f;
  for (int i = 0; i < N; ++i) r += (a[i] - b[i]) * (a[i] - b[i]);
  return r;
}
template <int N>
inline float distance(const float (&a)[N], const float (&b)[N]) {
  return sqrtf(distance_sq(a, b));
}
// Norm of the first two components (planar speed, planar distance).
template <int N>
inline float norm_xy(const float (&a)[N]) {
  return sqrtf(a[0] * a[0] + a[1] * a[1]);
}

#endif  // CURRICULLM_REWARD_API_H
