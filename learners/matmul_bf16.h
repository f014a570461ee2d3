// bfloat16 matrix products: the optional fast path of the MLPs (Mlp::set_bf16, `--ppo bf16=1`,
// `--sac bf16=1`), on Intel AMX tiles or on AVX512-BF16 registers (vdpbf16ps: AMD Zen 4 and
// later, Intel Cooper Lake), AMX first where both exist. Owns nothing but per-thread packing
// scratch.
//
// Numerics: inputs are rounded to bfloat16 (round to nearest even) as they are packed; the tile
// unit multiplies pairs exactly and accumulates in float32, so an entry's error is within about
// 2^-8 * sum_j |a_rj b_jc| (mixed precision, as PyTorch's CPU autocast does it). Outputs,
// gradients and everything outside the products stay float32.
// Determinism: for a given kernel the order of every sum is fixed by the shapes alone, and column
// c of C depends only on column c of op(B): same inputs, same bits, and a batch split by columns
// gives the same columns as one call. The two kernels sum in different orders (AMX 32 values of
// K per tile step, AVX512-BF16 one pair per step), so a run's bits depend on which one ran
// (`train --json` and `bench learner --bf16 --json` name it: bf16_kernel).
//
// Layout: column-major, as Eigen's: C (m x n), entry (r, c) at c[r + c * ldc];
// op(A) (m x k), entry (r, j) at a[r * a_rs + j * a_cs]; op(B) (k x n), entry (j, c) at
// b[j * b_rs + c * b_cs]. Strides express transposes (a_rs = k, a_cs = 1 is a row-major A).
#pragma once

#include <string>

namespace curricullm {

enum class Bf16Kernel { kAmx, kAvx512 };

// True when this process can run the kernel: AMX needs AMX-TILE and AMX-BF16 and the kernel's
// grant of tile data (arch_prctl ARCH_REQ_XCOMP_PERM); AVX512-BF16 needs AVX512F, AVX512BW and
// AVX512-BF16 with the zmm state enabled by the OS. Checked once.
bool bf16_kernel_available(Bf16Kernel kernel);
// Why not, in words ("this CPU has no AMX-BF16 (Intel Xeon 4th generation and later have it)");
// empty when available.
const std::string& bf16_kernel_unavailable_reason(Bf16Kernel kernel);
const char* bf16_kernel_name(Bf16Kernel kernel);  // "amx", "avx512-bf16"
// Either kernel; the reason names both when neither runs here.
bool bf16_available();
const std::string& bf16_unavailable_reason();
// The kernel matmul_bf16 uses: AMX where available, else AVX512-BF16. Throws std::logic_error
// when neither is.
Bf16Kernel bf16_kernel();

// C = op(A) op(B), or C += op(A) op(B) when `accumulate`, on bf16_kernel(). m, n, k >= 1.
void matmul_bf16(int m, int n, int k, const float* a, int a_rs, int a_cs, const float* b, int b_rs,
                 int b_cs, float* c, int ldc, bool accumulate);
// The same on a given kernel; throws std::logic_error "matmul_bf16 (amx): <reason>" when this
// process cannot run it.
void matmul_bf16(Bf16Kernel kernel, int m, int n, int k, const float* a, int a_rs, int a_cs,
                 const float* b, int b_rs, int b_cs, float* c, int ldc, bool accumulate);

}  // namespace curricullm
