#include "learners/mlp.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "learners/matmul_bf16.h"

namespace curricullm {

namespace {

using MatMap = Eigen::Map<Eigen::MatrixXf>;
using ConstMatMap = Eigen::Map<const Eigen::MatrixXf>;
using ArrMap = Eigen::Map<Eigen::ArrayXf>;
using ConstArrMap = Eigen::Map<const Eigen::ArrayXf>;

// Z += b (per column), then the activation, in one pass over each column. Only packet ops
// (Eigen 3.4's select() is scalar): ELU(z) = max(z, 0) + exp(min(z, 0)) - 1.
void bias_activation(float* z, const float* bias, int rows, int cols, bool hidden, Activation act) {
  ConstArrMap b(bias, rows);
  for (int j = 0; j < cols; ++j) {
    ArrMap c(z + static_cast<size_t>(j) * rows, rows);
    if (!hidden) {
      c += b;
      continue;
    }
    switch (act) {
      case Activation::kElu:
        c = (c + b).max(0.0f) + ((c + b).min(0.0f).exp() - 1.0f);
        break;
      case Activation::kRelu:
        c = (c + b).max(0.0f);
        break;
      case Activation::kTanh:
        c = (c + b).tanh();
        break;
    }
  }
}

// d *= f'(y) (from the layer's output y), and db += sum over columns of d, in one pass.
// Plain loops: GCC vectorises the blends at -O3.
void activation_grad(float* d, const float* y, float* db, int rows, int cols, Activation act) {
  for (int j = 0; j < cols; ++j) {
    size_t off = static_cast<size_t>(j) * rows;
    float* __restrict dc = d + off;
    const float* __restrict yc = y + off;
    switch (act) {
      case Activation::kElu:
        for (int i = 0; i < rows; ++i) dc[i] *= yc[i] > 0.0f ? 1.0f : yc[i] + 1.0f;
        break;
      case Activation::kRelu:
        for (int i = 0; i < rows; ++i) dc[i] = yc[i] > 0.0f ? dc[i] : 0.0f;
        break;
      case Activation::kTanh:
        for (int i = 0; i < rows; ++i) dc[i] *= 1.0f - yc[i] * yc[i];
        break;
    }
    if (db) {
      float* __restrict acc = db;
      for (int i = 0; i < rows; ++i) acc[i] += dc[i];
    }
  }
}

void bias_grad(const float* d, float* db, int rows, int cols) {
  ArrMap acc(db, rows);
  for (int j = 0; j < cols; ++j) acc += ConstArrMap(d + static_cast<size_t>(j) * rows, rows);
}

}  // namespace

const char* activation_name(Activation a) {
  switch (a) {
    case Activation::kElu:
      return "elu";
    case Activation::kRelu:
      return "relu";
    case Activation::kTanh:
      return "tanh";
  }
  return "?";
}

Activation parse_activation(const std::string& name) {
  if (name == "elu") return Activation::kElu;
  if (name == "relu") return Activation::kRelu;
  if (name == "tanh") return Activation::kTanh;
  throw std::invalid_argument("unknown activation '" + name + "' (known: elu, relu, tanh)");
}

Mlp::Mlp(std::vector<int> sizes, Activation activation)
    : sizes_(std::move(sizes)), activation_(activation) {
  if (sizes_.size() < 2) throw std::invalid_argument("Mlp: need at least input and output sizes");
  for (int s : sizes_)
    if (s < 1)
      throw std::invalid_argument("Mlp: layer sizes must be >= 1 (got " + describe() + ")");
  size_t off = 0;
  for (int l = 0; l < num_layers(); ++l) {
    weight_offsets_.push_back(off);
    off += static_cast<size_t>(sizes_[l]) * sizes_[l + 1] + sizes_[l + 1];
  }
  num_params_ = off;
}

void Mlp::set_bf16(bool on) {
  if (on && !bf16_available())
    throw std::invalid_argument("bf16 matrix products: " + bf16_unavailable_reason());
  bf16_ = on;
}

int Mlp::max_width() const {
  return *std::max_element(sizes_.begin(), sizes_.end());
}

std::string Mlp::describe() const {
  std::string s = "[";
  for (size_t i = 0; i < sizes_.size(); ++i) s += (i ? ", " : "") + std::to_string(sizes_[i]);
  return s + "] " + activation_name(activation_);
}

void Mlp::init(float* params, Rng& rng) const {
  for (int l = 0; l < num_layers(); ++l) {
    float bound = 1.0f / std::sqrt(static_cast<float>(layer_in(l)));
    size_t n = static_cast<size_t>(layer_in(l)) * layer_out(l) + layer_out(l);
    float* p = params + weight_offset(l);
    for (size_t k = 0; k < n; ++k) p[k] = rng.uniform(-bound, bound);
  }
}

double Mlp::forward_flops_per_sample() const {
  double f = 0;
  for (int l = 0; l < num_layers(); ++l) {
    double i = layer_in(l), o = layer_out(l);
    f += 2 * i * o + o + (l + 1 < num_layers() ? o : 0);
  }
  return f;
}

double Mlp::backward_flops_per_sample(bool input_grad, bool param_grads) const {
  double f = 0;
  for (int l = 0; l < num_layers(); ++l) {
    double i = layer_in(l), o = layer_out(l);
    if (param_grads) f += 2 * i * o + o;      // dW GEMM, bias row sum
    if (l > 0 || input_grad) f += 2 * i * o;  // dX GEMM
    if (l + 1 < num_layers()) f += o;         // activation derivative
  }
  return f;
}

void MlpWorkspace::resize(const Mlp& mlp, int batch) {
  max_batch = batch;
  out.resize(mlp.num_layers());
  for (int l = 0; l < mlp.num_layers(); ++l)
    out[l].assign(static_cast<size_t>(mlp.layer_out(l)) * batch, 0.0f);
  grad_a.assign(static_cast<size_t>(mlp.max_width()) * batch, 0.0f);
  grad_b = grad_a;
}

const float* mlp_forward(const Mlp& mlp, const float* params, const float* x, int batch,
                         MlpWorkspace& ws) {
  if (batch > ws.max_batch)
    throw std::invalid_argument("mlp_forward: batch " + std::to_string(batch) +
                                " exceeds the workspace's " + std::to_string(ws.max_batch));
  const float* in = x;
  const int layers = mlp.num_layers();
  for (int l = 0; l < layers; ++l) {
    const int i = mlp.layer_in(l), o = mlp.layer_out(l);
    const float* w = params + mlp.weight_offset(l);
    float* z = ws.out[l].data();
    if (mlp.bf16())
      matmul_bf16(o, batch, i, w, 1, o, in, 1, i, z, o, false);
    else
      MatMap(z, o, batch).noalias() = ConstMatMap(w, o, i) * ConstMatMap(in, i, batch);
    bias_activation(z, params + mlp.bias_offset(l), o, batch, l + 1 < layers, mlp.activation());
    in = z;
  }
  return in;
}

void mlp_backward(const Mlp& mlp, const float* params, const float* x, const float* dout, int batch,
                  MlpWorkspace& ws, float* grads, float* dx) {
  const int layers = mlp.num_layers();
  const float* dz = dout;  // gradient w.r.t. the current layer's pre-activation
  float* dy = nullptr;     // mutable gradient w.r.t. a hidden layer's output (in ws)
  for (int l = layers - 1; l >= 0; --l) {
    const int i = mlp.layer_in(l), o = mlp.layer_out(l);
    const bool hidden = l + 1 < layers;
    float* db = grads ? grads + mlp.bias_offset(l) : nullptr;
    if (hidden) {
      activation_grad(dy, ws.out[l].data(), db, o, batch, mlp.activation());
      dz = dy;
    } else if (db) {
      bias_grad(dz, db, o, batch);
    }
    const float* xin = l == 0 ? x : ws.out[l - 1].data();
    const float* w = params + mlp.weight_offset(l);
    if (grads) {  // dW += dZ X^T
      float* dw = grads + mlp.weight_offset(l);
      if (mlp.bf16())
        matmul_bf16(o, i, batch, dz, 1, o, xin, i, 1, dw, o, true);
      else
        MatMap(dw, o, i).noalias() +=
            ConstMatMap(dz, o, batch) * ConstMatMap(xin, i, batch).transpose();
    }
    float* input_grad = nullptr;  // dX = W^T dZ
    if (l > 0)
      input_grad = dy = (dz == ws.grad_a.data()) ? ws.grad_b.data() : ws.grad_a.data();
    else
      input_grad = dx;
    if (!input_grad) continue;
    if (mlp.bf16())
      matmul_bf16(i, batch, o, w, o, 1, dz, 1, o, input_grad, i, false);
    else
      MatMap(input_grad, i, batch).noalias() =
          ConstMatMap(w, o, i).transpose() * ConstMatMap(dz, o, batch);
  }
}

void adam_step(float* params, const float* grads, size_t n, float lr, const AdamConfig& c,
               AdamState& s) {
  s.step += 1;
  const double bc1 = 1.0 - std::pow(static_cast<double>(c.beta1), static_cast<double>(s.step));
  const double bc2 = 1.0 - std::pow(static_cast<double>(c.beta2), static_cast<double>(s.step));
  const float step_size = static_cast<float>(lr / bc1);
  const float inv_bc2_sqrt = static_cast<float>(1.0 / std::sqrt(bc2));
  const float b1 = c.beta1, b2 = c.beta2, one_b1 = 1.0f - c.beta1, one_b2 = 1.0f - c.beta2;
  float* m = s.m.data();
  float* v = s.v.data();
  // Moments that decay into the subnormal range (a parameter whose gradient stays 0, as a dead
  // ReLU unit's) are flushed to 0: subnormal operands cost ~30 x per step here (microcode
  // assists; measured 600 vs 20 us for 52k parameters), and they would reach 0 anyway (m within
  // ~150 steps). Subnormal values only: the step of every other parameter is unchanged.
  const float tiny = std::numeric_limits<float>::min();
  for (size_t k = 0; k < n; ++k) {
    float g = grads[k];
    float mk = b1 * m[k] + one_b1 * g;
    float vk = b2 * v[k] + one_b2 * g * g;
    mk = std::fabs(mk) < tiny ? 0.0f : mk;
    vk = vk < tiny ? 0.0f : vk;
    m[k] = mk;
    v[k] = vk;
    float denom = std::sqrt(vk) * inv_bc2_sqrt + c.eps;
    params[k] -= step_size * mk / denom;
  }
}

double grad_norm(const float* g, size_t n) {
  double s = 0;
  for (size_t k = 0; k < n; ++k) s += static_cast<double>(g[k]) * g[k];
  return std::sqrt(s);
}

double clip_grad_norm(float* g, size_t n, double max_norm) {
  double norm = grad_norm(g, n);
  double coef = max_norm / (norm + 1e-6);
  if (coef < 1.0) {
    float c = static_cast<float>(coef);
    for (size_t k = 0; k < n; ++k) g[k] *= c;
  }
  return norm;
}

void ObsNormalizer::init(int d, bool on) {
  enabled = on;
  dim = d;
  count = 0;
  mean.assign(d, 0.0);
  m2.assign(d, 0.0);
  scale.assign(d, 1.0f);
  shift.assign(d, 0.0f);
  refresh();
}

namespace {

// Mean and sum of squared deviations of column k of n rows (`stride` floats apart).
void column_moments(const float* rows, int n, int stride, int k, double& mean, double& m2) {
  double s = 0;
  for (int r = 0; r < n; ++r) s += rows[static_cast<size_t>(r) * stride + k];
  mean = s / n;
  m2 = 0;
  for (int r = 0; r < n; ++r) {
    double d = rows[static_cast<size_t>(r) * stride + k] - mean;
    m2 += d * d;
  }
}

// Chan et al.'s merge of a batch of n (mean, m2) into running statistics of `count`.
void merge_column(double count, double n, double bmean, double bm2, double& mean, double& m2) {
  double total = count + n, delta = bmean - mean;
  mean += delta * n / total;
  m2 += bm2 + delta * delta * count * n / total;
}

}  // namespace

void batch_moments(const float* rows, int n, int dim, int stride, double* mean, double* m2) {
  for (int k = 0; k < dim; ++k) column_moments(rows, n, stride, k, mean[k], m2[k]);
}

void ObsNormalizer::merge(double n, const double* bmean, const double* bm2) {
  if (n <= 0) return;
  for (int k = 0; k < dim; ++k) merge_column(count, n, bmean[k], bm2[k], mean[k], m2[k]);
  count += n;
}

void ObsNormalizer::update(const float* rows, int n, int stride) {
  if (!enabled || n <= 0) return;
  for (int k = 0; k < dim; ++k) {
    double bmean, bm2;
    column_moments(rows, n, stride, k, bmean, bm2);
    merge_column(count, n, bmean, bm2, mean[k], m2[k]);
  }
  count += n;
  refresh();
}

void ObsNormalizer::refresh() {
  for (int k = 0; k < dim; ++k) {
    double var = count > 0 ? m2[k] / count : 1.0;
    scale[k] = static_cast<float>(1.0 / (std::sqrt(var) + 1e-2));
    shift[k] = static_cast<float>(mean[k]);
  }
}

void ObsNormalizer::normalize(const float* rows, int n, int stride, float* out) const {
  for (int r = 0; r < n; ++r) {
    const float* x = rows + static_cast<size_t>(r) * stride;
    float* y = out + static_cast<size_t>(r) * dim;
    if (!enabled) {
      std::copy(x, x + dim, y);
      continue;
    }
    for (int k = 0; k < dim; ++k) y[k] = std::clamp((x[k] - shift[k]) * scale[k], -clip, clip);
  }
}

void persist(CheckpointFields& f, const std::string& name, AdamState& s) {
  f.vector(name + ".m", s.m);
  f.vector(name + ".v", s.v);
  f.value(name + ".step", s.step);
}

void persist(CheckpointFields& f, const std::string& name, ObsNormalizer& n) {
  uint8_t enabled = n.enabled ? 1 : 0;
  f.value(name + ".enabled", enabled);
  n.enabled = enabled != 0;
  int32_t dim = n.dim;
  f.value(name + ".dim", dim);
  if (dim != n.dim)
    f.fail("normaliser '" + name + "' has " + std::to_string(dim) + " features, expected " +
           std::to_string(n.dim));
  f.value(name + ".clip", n.clip);
  f.value(name + ".count", n.count);
  f.vector(name + ".mean", n.mean);
  f.vector(name + ".m2", n.m2);
  if (f.loading()) n.refresh();
}

void persist_shape(CheckpointFields& f, const std::string& name, const std::string& role,
                   const Mlp& net) {
  std::string shape = net.describe();
  f.text(name, shape);
  if (shape != net.describe()) f.fail(role + " " + shape + " does not match " + net.describe());
}

void persist_architecture(CheckpointFields& f, const std::string& name, const std::string& role,
                          Mlp& net) {
  std::vector<int32_t> sizes(net.sizes().begin(), net.sizes().end());
  std::string activation = activation_name(net.activation());
  f.sized_vector(name + ".sizes", sizes);
  f.text(name + ".activation", activation);
  if (!f.loading()) return;
  try {
    net = Mlp(std::vector<int>(sizes.begin(), sizes.end()), parse_activation(activation));
  } catch (const std::invalid_argument& e) {
    f.fail("bad " + role + " network: " + e.what());
  }
}

}  // namespace curricullm
