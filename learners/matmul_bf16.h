// bfloat16 matrix products on Intel AMX tiles: the optional fast path of the MLPs (Mlp::set_bf16,
// `--ppo bf16=1`). Owns nothing but per-thread packing scratch.
//
// Numerics: inputs are rounded to bfloat16 (round to nearest even) as they are packed; the tile
// unit multiplies pairs exactly and accumulates in float32, so an entry's error is within about
// 2^-8 * sum_j |a_rj b_jc| (mixed precision, as PyTorch's CPU autocast does it). Outputs,
// gradients and everything outside the products stay float32.
// Determinism: the order of every sum is fixed by the shapes alone, and column c of C depends only
// on column c of op(B): same inputs, same bits, and a batch split by columns gives the same
// columns as one call.
//
// Layout: column-major, as Eigen's: C (m x n), entry (r, c) at c[r + c * ldc];
// op(A) (m x k), entry (r, j) at a[r * a_rs + j * a_cs]; op(B) (k x n), entry (j, c) at
// b[j * b_rs + c * b_cs]. Strides express transposes (a_rs = k, a_cs = 1 is a row-major A).
#pragma once

#include <string>

namespace curricullm {

// True when the CPU has AMX-TILE and AMX-BF16 and the kernel grants this process tile data
// (arch_prctl ARCH_REQ_XCOMP_PERM). Checked once.
bool amx_bf16_available();
// Why not, in words ("this CPU has no AMX-BF16 (Intel Xeon 4th generation and later have it)");
// empty when available.
const std::string& amx_bf16_unavailable_reason();

// C = op(A) op(B), or C += op(A) op(B) when `accumulate`. Requires amx_bf16_available() (throws
// std::logic_error otherwise); m, n, k >= 1.
void matmul_bf16(int m, int n, int k, const float* a, int a_rs, int a_cs, const float* b, int b_rs,
                 int b_cs, float* c, int ldc, bool accumulate);

}  // namespace curricullm
