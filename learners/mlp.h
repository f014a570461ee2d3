// Mlp: float32 multi-layer perceptrons on Eigen (optionally bfloat16 products, set_bf16)
// with fused forward and backward passes, plus the Adam optimiser and global gradient-norm clipping
// over flat parameter blocks.
//
// Layout. Samples are columns: a batch of B inputs is an (in x B) column-major matrix, which is
// exactly a row-major (B x in) array of rows, i.e. a BatchEnv's obs buffer as it is. An Mlp does
// not own its parameters: it describes where each layer sits inside a flat float block
//   layer l: weight (out_l x in_l, column-major) at weight_offset(l), bias (out_l) at
//   bias_offset(l); num_params() floats in all.
// so a learner keeps all of its networks in one block, and Adam, clipping, Polyak averaging and
// checkpoints are single loops over it. Gradients use the same layout.
//
// Forward (per layer): Z = W X (one GEMM), then bias + activation in one pass (hidden layers
// only; the last layer is linear). Backward (per layer, last first): dZ = dY * f'(Y) with
// f' computed from the stored output Y (ELU: Y > 0 ? 1 : Y + 1; ReLU: Y > 0; tanh: 1 - Y^2),
// fused with the bias-gradient row sum; dW += dZ X^T, dX = W^T dZ (skipped for the first layer
// unless the caller wants the input gradient). Gradients accumulate (+=), so a batch can be fed
// in chunks. Eigen runs single-threaded inside the caller's task (EIGEN_DONT_PARALLELIZE);
// parallelism comes from the caller splitting batches over the ThreadPool.
//
// Allocation: an MlpWorkspace is sized once for a maximum batch; forward/backward then allocate
// nothing (Eigen's GEMM blocking buffers live on the stack: EIGEN_STACK_ALLOCATION_LIMIT is
// raised for the learners library, see learners/CMakeLists.txt).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

#include "core/rng.h"
#include "learners/checkpoint.h"

namespace curricullm {

using FloatBuffer = std::vector<float, Eigen::aligned_allocator<float>>;

enum class Activation { kElu, kRelu, kTanh };
const char* activation_name(Activation a);
// Throws std::invalid_argument for anything but "elu", "relu", "tanh".
Activation parse_activation(const std::string& name);

class Mlp {
 public:
  Mlp() = default;
  // sizes = {in, hidden..., out}; at least {in, out}; every size >= 1.
  Mlp(std::vector<int> sizes, Activation activation);

  int num_layers() const { return static_cast<int>(sizes_.size()) - 1; }
  int in_dim() const { return sizes_.front(); }
  int out_dim() const { return sizes_.back(); }
  int layer_in(int l) const { return sizes_[l]; }
  int layer_out(int l) const { return sizes_[l + 1]; }
  int max_width() const;
  const std::vector<int>& sizes() const { return sizes_; }
  Activation activation() const { return activation_; }
  // bfloat16 products (AMX tiles or AVX512-BF16, learners/matmul_bf16.h) instead of Eigen's GEMMs,
  // for every forward and backward of this network. A training-speed setting, not part of the
  // architecture: describe() and checkpoints do not record it. Throws std::invalid_argument
  // with the reason where the CPU cannot do it.
  void set_bf16(bool on);
  bool bf16() const { return bf16_; }
  size_t num_params() const { return num_params_; }
  size_t weight_offset(int l) const { return weight_offsets_[l]; }
  size_t bias_offset(int l) const { return weight_offsets_[l] + size_t(sizes_[l]) * sizes_[l + 1]; }
  // "[45, 128, 128, 128, 12] elu": the shape text stored in checkpoints and compared on load.
  std::string describe() const;

  // PyTorch's nn.Linear default initialisation: W, b ~ U(-1/sqrt(in), 1/sqrt(in)).
  void init(float* params, Rng& rng) const;
  // FLOPs per sample actually executed: forward (GEMMs 2*in*out, bias 1, activation 1 per
  // element) and backward (dW and dX GEMMs, derivative + bias-gradient 2 per element).
  double forward_flops_per_sample() const;
  double backward_flops_per_sample(bool input_grad, bool param_grads = true) const;

 private:
  std::vector<int> sizes_;
  Activation activation_ = Activation::kElu;
  bool bf16_ = false;
  std::vector<size_t> weight_offsets_;
  size_t num_params_ = 0;
};

// Scratch for one forward/backward of up to max_batch samples.
//   out[l]      (layer_out(l) x max_batch)  output of layer l (after the activation)
//   grad_a/b    (max_width x max_batch)     ping-pong buffers for dY / dX
struct MlpWorkspace {
  int max_batch = 0;
  std::vector<FloatBuffer> out;
  FloatBuffer grad_a, grad_b;
  void resize(const Mlp& mlp, int max_batch);
};

// Runs the network on `batch` columns of x (in_dim x batch); returns the output
// (out_dim x batch) inside ws. batch <= ws.max_batch.
const float* mlp_forward(const Mlp& mlp, const float* params, const float* x, int batch,
                         MlpWorkspace& ws);
// Back-propagates dout (out_dim x batch) through the activations of the last mlp_forward on the
// same x. Adds dLoss/dparams into grads (when grads != nullptr) and writes dLoss/dx
// (in_dim x batch) into dx (when dx != nullptr).
void mlp_backward(const Mlp& mlp, const float* params, const float* x, const float* dout, int batch,
                  MlpWorkspace& ws, float* grads, float* dx);

// Adam (PyTorch's, eps inside the bias-corrected denominator) over a flat parameter block.
struct AdamConfig {
  float beta1 = 0.9f, beta2 = 0.999f, eps = 1e-8f;
};
struct AdamState {
  FloatBuffer m, v;  // first and second moments, same layout as the parameters
  int64_t step = 0;
  void resize(size_t n) { m.assign(n, 0.0f), v.assign(n, 0.0f), step = 0; }
};
void adam_step(float* params, const float* grads, size_t n, float lr, const AdamConfig& config,
               AdamState& state);
constexpr double kAdamFlopsPerParam = 10;

// L2 norm of a gradient block (accumulated in double, fixed order).
double grad_norm(const float* grads, size_t n);
// PyTorch's clip_grad_norm_: scales grads by max_norm / (norm + 1e-6) when that is < 1.
// Returns the norm before clipping.
double clip_grad_norm(float* grads, size_t n, double max_norm);

// Running observation normaliser: per-feature mean and variance over every observation seen
// (Chan et al.'s parallel merge, in double, batch by batch in a fixed order).
//   y = clamp((x - mean) / (sqrt(var) + 1e-2), -clip, clip)   (rsl_rl's epsilon on the std)
// Disabled normalisers pass inputs through unchanged.
struct ObsNormalizer {
  bool enabled = false;
  int dim = 0;
  float clip = 10.0f;
  double count = 0;
  std::vector<double> mean, m2;  // (dim) running mean and sum of squared deviations
  FloatBuffer scale, shift;      // (dim) cached 1/(std + eps) and mean, as float
  void init(int dim, bool enabled);
  // Adds n rows (row-major n x dim, rows `stride` floats apart) to the statistics (the same
  // arithmetic as batch_moments, then merge).
  void update(const float* rows, int n, int stride);
  // Adds a batch of `n` rows with per-dimension `batch_mean` and `batch_m2` (Chan's merge; does
  // not refresh). A data-parallel learner folds its shards' batches with it.
  void merge(double n, const double* batch_mean, const double* batch_m2);
  // Writes normalised rows (n x dim, contiguous) from rows `stride` floats apart.
  void normalize(const float* rows, int n, int stride, float* out) const;
  void refresh();  // recomputes scale/shift from mean/m2
};

// Per-dimension mean and sum of squared deviations of n rows (row-major, `stride` floats apart).
void batch_moments(const float* rows, int n, int dim, int stride, double* mean, double* m2);

// Checkpoint fields of these types (learners/checkpoint.h: one list for save and load).
// Adam: "<name>.m", "<name>.v", "<name>.step" (the moments must already have their size).
void persist(CheckpointFields& f, const std::string& name, AdamState& s);
// "<name>.enabled|dim|clip|count|mean|m2"; loading fails unless the file's dim is n.dim, then
// refreshes the cached scale and shift.
void persist(CheckpointFields& f, const std::string& name, ObsNormalizer& n);
// A network's shape as text (Mlp::describe) in field `name`: the parameters live in the
// owner's flat block. Loading fails unless the file's shape is `net`'s:
// "<role> 8-64-64-4 elu does not match 8-32-4 elu".
void persist_shape(CheckpointFields& f, const std::string& name, const std::string& role,
                   const Mlp& net);
// A network's architecture, for an owner that learns it from the file (a Policy):
// "<name>.sizes" (int32 layer widths) and "<name>.activation"; loading builds `net` from them
// (zero parameters: the owner holds them) or fails "bad <role> network: <why>".
void persist_architecture(CheckpointFields& f, const std::string& name, const std::string& role,
                          Mlp& net);

}  // namespace curricullm
