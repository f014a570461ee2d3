#include "learners/matmul_bf16.h"

#include <cpuid.h>
#include <immintrin.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <vector>

namespace curricullm {

namespace {

constexpr long kArchReqXcompPerm = 0x1023;  // arch_prctl: ask for an extended state component
constexpr long kXfeatureXtiledata = 18;     // the AMX tile data state component
constexpr int kTile = 16;                   // rows of a tile; float32 columns of a C tile
constexpr int kTileK = 32;                  // bf16 values along K in an A tile row
constexpr int kBlock = 2 * kTile;           // C is computed in 32 x 32 blocks of 4 tiles

std::string probe_amx() {
  unsigned eax = 0, ebx = 0, ecx = 0, edx = 0;
  if (!__get_cpuid_count(7, 0, &eax, &ebx, &ecx, &edx))
    return "this CPU does not report its extended features (cpuid leaf 7)";
  const bool tile = (edx >> 24) & 1, bf16 = (edx >> 22) & 1;
  if (!tile || !bf16)
    return "this CPU has no AMX-BF16 (Intel Xeon 4th generation and later have it)";
  if (syscall(SYS_arch_prctl, kArchReqXcompPerm, kXfeatureXtiledata) != 0)
    return "the kernel refused AMX tile data to this process (arch_prctl ARCH_REQ_XCOMP_PERM: " +
           std::string(std::strerror(errno)) + ")";
  return "";
}

// __builtin_cpu_supports also checks that the OS saves the zmm state (XCR0).
std::string probe_avx512() {
  if (!__builtin_cpu_supports("avx512f") || !__builtin_cpu_supports("avx512bw") ||
      !__builtin_cpu_supports("avx512bf16"))
    return "this CPU has no AVX512-BF16 (AMD Zen 4 and later, Intel Cooper Lake and Xeon 4th "
           "generation and later have it)";
  return "";
}

const std::string& probe_result(Bf16Kernel kernel) {
  static const std::string amx = probe_amx(), avx512 = probe_avx512();
  return kernel == Bf16Kernel::kAmx ? amx : avx512;
}

// Round to nearest even, as the tile unit's own conversion (inputs are finite). The vector form
// below is the same integer arithmetic, so every packing path gives the same bits.
inline uint16_t to_bf16(float x) {
  uint32_t u;
  std::memcpy(&u, &x, sizeof u);
  u += 0x7fffu + ((u >> 16) & 1u);
  return static_cast<uint16_t>(u >> 16);
}
inline __m256i to_bf16(__m512 x) {
  const __m512i u = _mm512_castps_si512(x);
  const __m512i lsb = _mm512_and_si512(_mm512_srli_epi32(u, 16), _mm512_set1_epi32(1));
  const __m512i rounded = _mm512_add_epi32(u, _mm512_add_epi32(lsb, _mm512_set1_epi32(0x7fff)));
  return _mm512_cvtepi32_epi16(_mm512_srli_epi32(rounded, 16));
}
// Lanes [from, from + 16) that lie below `end`.
inline __mmask16 lanes_below(int from, int end) {
  const int left = end - from;
  return left >= 16 ? __mmask16(0xffff) : left <= 0 ? __mmask16(0) : __mmask16((1u << left) - 1);
}

int round_up(int v, int to) {
  return (v + to - 1) / to * to;
}

// The palette-1 tile configuration: 8 tiles of 16 rows x 64 bytes.
struct alignas(64) TileConfig {
  uint8_t palette = 1, start_row = 0;
  uint8_t reserved[14] = {};
  uint16_t colsb[16] = {};
  uint8_t rows[16] = {};
};

struct Scratch {
  std::vector<uint16_t> a;  // (mp x kp) row-major: the AMX "A" operand
  std::vector<uint16_t> b;  // (kp / 2 x np x 2): the AMX "B" operand in pair-interleaved form
};

// In place: r[i] holds row i of a 16 x 16 block; afterwards r[j] holds its column j.
inline void transpose16(__m512 r[16]) {
  __m512 t[16], u[16];
  for (int i = 0; i < 16; i += 2) {
    t[i] = _mm512_unpacklo_ps(r[i], r[i + 1]);
    t[i + 1] = _mm512_unpackhi_ps(r[i], r[i + 1]);
  }
  auto lo = [](__m512 a, __m512 b) {
    return _mm512_castpd_ps(_mm512_unpacklo_pd(_mm512_castps_pd(a), _mm512_castps_pd(b)));
  };
  auto hi = [](__m512 a, __m512 b) {
    return _mm512_castpd_ps(_mm512_unpackhi_pd(_mm512_castps_pd(a), _mm512_castps_pd(b)));
  };
  for (int i = 0; i < 16; i += 4) {
    u[i] = lo(t[i], t[i + 2]);
    u[i + 1] = hi(t[i], t[i + 2]);
    u[i + 2] = lo(t[i + 1], t[i + 3]);
    u[i + 3] = hi(t[i + 1], t[i + 3]);
  }
  for (int i = 0; i < 4; ++i) {
    t[i] = _mm512_shuffle_f32x4(u[i], u[i + 4], 0x88);
    t[i + 4] = _mm512_shuffle_f32x4(u[i], u[i + 4], 0xdd);
    t[i + 8] = _mm512_shuffle_f32x4(u[i + 8], u[i + 12], 0x88);
    t[i + 12] = _mm512_shuffle_f32x4(u[i + 8], u[i + 12], 0xdd);
  }
  for (int i = 0; i < 8; ++i) {
    r[i] = _mm512_shuffle_f32x4(t[i], t[i + 8], 0x88);
    r[i + 8] = _mm512_shuffle_f32x4(t[i], t[i + 8], 0xdd);
  }
}

// Ar (mp x kp, row-major bf16) with Ar(i, j) = src[j * rs + i * cs] for i < rows, j < k; zeros
// elsewhere.
void pack_rows(const float* src, int rs, int cs, int rows, int k, int mp, int kp, uint16_t* out) {
  if (rs != 1 && cs == 1) {  // a transposed operand (dW's X^T): 16 x 16 blocks in registers
    for (int i0 = 0; i0 < mp; i0 += 16) {
      if (i0 >= rows) {
        std::memset(out + static_cast<size_t>(i0) * kp, 0, sizeof(uint16_t) * 16 * kp);
        continue;
      }
      const __mmask16 live = lanes_below(i0, rows);
      for (int j0 = 0; j0 < kp; j0 += 16) {
        __m512 block[16];
        for (int jj = 0; jj < 16; ++jj)
          block[jj] = j0 + jj < k ? _mm512_maskz_loadu_ps(
                                        live, src + static_cast<size_t>(j0 + jj) * rs + i0)
                                  : _mm512_setzero_ps();
        transpose16(block);
        for (int ii = 0; ii < 16; ++ii)
          _mm256_storeu_si256(
              reinterpret_cast<__m256i*>(out + static_cast<size_t>(i0 + ii) * kp + j0),
              to_bf16(block[ii]));
      }
    }
    return;
  }
  const __m512i lane = _mm512_set_epi32(15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0);
  for (int i = 0; i < mp; ++i) {
    uint16_t* row = out + static_cast<size_t>(i) * kp;
    if (i >= rows) {
      std::memset(row, 0, sizeof(uint16_t) * kp);
      continue;
    }
    const float* base = src + static_cast<size_t>(i) * cs;
    for (int j = 0; j < kp; j += 16) {
      const __mmask16 live = lanes_below(j, k);
      __m512 x;
      if (rs == 1) {
        x = _mm512_maskz_loadu_ps(live, base + j);
      } else {  // neither stride is 1 (no MLP product): gather down the column
        const __m512i index =
            _mm512_mullo_epi32(_mm512_add_epi32(lane, _mm512_set1_epi32(j)), _mm512_set1_epi32(rs));
        x = _mm512_mask_i32gather_ps(_mm512_setzero_ps(), live, index, base, 4);
      }
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(row + j), to_bf16(x));
    }
  }
}

// Br in pair-interleaved form: out[(j / 2) * 2 np + 2 r + (j & 1)] = src[r * rs + j * cs] for
// r < cols, j < k; zeros elsewhere.
void pack_pairs(const float* src, int rs, int cs, int cols, int k, int np, int kp, uint16_t* out) {
  if (rs != 1 && cs == 1) {  // a transposed operand (dX's W^T): 16 x 16 dword blocks
    // Row r of the source holds j contiguously, so 32 of its j's are 16 bf16 pairs, i.e. 16
    // dwords; pair row p of the output takes dword p of 16 consecutive r's: a 16 x 16 transpose.
    for (int r0 = 0; r0 < np; r0 += 16)
      for (int j0 = 0; j0 < kp; j0 += 32) {
        __m512 block[16];
        for (int rr = 0; rr < 16; ++rr) {
          if (r0 + rr >= cols) {
            block[rr] = _mm512_setzero_ps();
            continue;
          }
          const float* row = src + static_cast<size_t>(r0 + rr) * rs + j0;
          const __m256i first = to_bf16(_mm512_maskz_loadu_ps(lanes_below(j0, k), row));
          const __m256i next = to_bf16(_mm512_maskz_loadu_ps(lanes_below(j0 + 16, k), row + 16));
          block[rr] =
              _mm512_castsi512_ps(_mm512_inserti64x4(_mm512_castsi256_si512(first), next, 1));
        }
        transpose16(block);
        for (int pp = 0; pp < 16; ++pp)
          _mm512_storeu_ps(out + static_cast<size_t>(j0 / 2 + pp) * 2 * np + 2 * r0, block[pp]);
      }
    return;
  }
  if (rs != 1) {  // neither stride is 1 (no MLP product): scalar
    std::memset(out, 0, sizeof(uint16_t) * static_cast<size_t>(kp) * np);
    for (int j = 0; j < k; ++j) {
      uint16_t* pair_row = out + static_cast<size_t>(j / 2) * 2 * np + (j & 1);
      const float* col = src + static_cast<size_t>(j) * cs;
      for (int r = 0; r < cols; ++r) pair_row[2 * r] = to_bf16(col[static_cast<size_t>(r) * rs]);
    }
    return;
  }
  // [lo0, hi0, lo1, hi1, ...] from [lo0..lo15, hi0..hi15].
  alignas(64) static const uint16_t kInterleave[32] = {0,  16, 1,  17, 2,  18, 3,  19, 4,  20, 5,
                                                       21, 6,  22, 7,  23, 8,  24, 9,  25, 10, 26,
                                                       11, 27, 12, 28, 13, 29, 14, 30, 15, 31};
  const __m512i interleave = _mm512_load_si512(kInterleave);
  for (int p = 0; p < kp / 2; ++p) {
    uint16_t* pair_row = out + static_cast<size_t>(p) * 2 * np;
    const int j0 = 2 * p, j1 = 2 * p + 1;
    if (j0 >= k) {
      std::memset(pair_row, 0, sizeof(uint16_t) * 2 * np);
      continue;
    }
    const float* row0 = src + static_cast<size_t>(j0) * cs;
    const float* row1 = j1 < k ? src + static_cast<size_t>(j1) * cs : nullptr;
    for (int r = 0; r < np; r += 16) {
      const __mmask16 live = lanes_below(r, cols);
      const __m256i lo = to_bf16(_mm512_maskz_loadu_ps(live, row0 + r));
      const __m256i hi =
          row1 ? to_bf16(_mm512_maskz_loadu_ps(live, row1 + r)) : _mm256_setzero_si256();
      const __m512i both = _mm512_inserti64x4(_mm512_castsi256_si512(lo), hi, 1);
      _mm512_storeu_si512(pair_row + 2 * r, _mm512_permutexvar_epi16(interleave, both));
    }
  }
}

// The tile unit computes Cr (M x N, row-major) = Ar (M x K) Br (K x N). With Cr = C^T, i.e.
// Cr(i, j) = C(j, i) at c[j + i * ldc], that is Ar = op(B)^T (M = n) and Br = op(A)^T (N = m).
// Blocks of Cr that lie inside C are loaded and stored in place; edge blocks go through a
// 32 x 32 buffer.
void amx_product(int m, int n, int k, const Scratch& s, int mp, int np, int kp, float* c, int ldc,
                 bool accumulate) {
  TileConfig config;
  for (int t = 0; t < 8; ++t) config.rows[t] = kTile, config.colsb[t] = 64;
  _tile_loadconfig(&config);
  const size_t a_stride = sizeof(uint16_t) * kp, b_stride = sizeof(uint16_t) * 2 * np;
  alignas(64) float edge[kBlock * kBlock];
  for (int i = 0; i < mp; i += kBlock)
    for (int j = 0; j < np; j += kBlock) {
      const bool inside = i + kBlock <= n && j + kBlock <= m;
      const int rows = std::min(kBlock, n - i), cols = std::min(kBlock, m - j);
      float* out = inside ? c + static_cast<size_t>(i) * ldc + j : edge;
      const size_t out_stride = sizeof(float) * (inside ? static_cast<size_t>(ldc) : kBlock);
      const size_t out_half = static_cast<size_t>(kTile) * (inside ? ldc : kBlock);
      if (!inside) {
        std::memset(edge, 0, sizeof edge);
        if (accumulate)
          for (int r = 0; r < rows; ++r)
            std::memcpy(edge + r * kBlock, c + static_cast<size_t>(i + r) * ldc + j,
                        sizeof(float) * cols);
      }
      if (accumulate || !inside) {
        _tile_loadd(0, out, out_stride);
        _tile_loadd(1, out + kTile, out_stride);
        _tile_loadd(2, out + out_half, out_stride);
        _tile_loadd(3, out + out_half + kTile, out_stride);
      } else {
        _tile_zero(0);
        _tile_zero(1);
        _tile_zero(2);
        _tile_zero(3);
      }
      for (int q = 0; q < kp; q += kTileK) {
        const uint16_t* a0 = s.a.data() + static_cast<size_t>(i) * kp + q;
        const uint16_t* b0 = s.b.data() + static_cast<size_t>(q / 2) * 2 * np + 2 * j;
        _tile_loadd(4, a0, a_stride);
        _tile_loadd(5, a0 + static_cast<size_t>(kTile) * kp, a_stride);
        _tile_loadd(6, b0, b_stride);
        _tile_loadd(7, b0 + 2 * kTile, b_stride);
        _tile_dpbf16ps(0, 4, 6);
        _tile_dpbf16ps(1, 4, 7);
        _tile_dpbf16ps(2, 5, 6);
        _tile_dpbf16ps(3, 5, 7);
      }
      _tile_stored(0, out, out_stride);
      _tile_stored(1, out + kTile, out_stride);
      _tile_stored(2, out + out_half, out_stride);
      _tile_stored(3, out + out_half + kTile, out_stride);
      if (!inside)
        for (int r = 0; r < rows; ++r)
          std::memcpy(c + static_cast<size_t>(i + r) * ldc + j, edge + r * kBlock,
                      sizeof(float) * cols);
    }
  _tile_release();
}

// The same product on AVX512-BF16 registers: a block of 8 rows x 32 columns of Cr in 16
// accumulators, one pair of K per step (vdpbf16ps: lane c += a0 b0c + a1 b1c, products exact,
// float32 sums). Cr row i is a column of C, contiguous over j, so blocks load and store C in
// place (masked at the edges). Pairs past k are zeros in both packs and are not visited.
// noinline: inlined into matmul_bf16, GCC 12 keeps the accumulators on the stack (2.3 x slower).
__attribute__((noinline)) void avx512_block(const Scratch& s, int np, int kp, int pairs, int i0,
                                            int j0, int rows, int cols, float* c, int ldc,
                                            bool accumulate) {
  const __mmask16 live[2] = {lanes_below(0, cols), lanes_below(16, cols)};
  float* out = c + static_cast<size_t>(i0) * ldc + j0;
  __m512 acc[8][2];
  for (int r = 0; r < 8; ++r)
    for (int v = 0; v < 2; ++v)  // rows past `rows` (and a fresh product) start at zero
      acc[r][v] = _mm512_maskz_loadu_ps(accumulate && r < rows ? live[v] : __mmask16(0),
                                        out + static_cast<size_t>(r) * ldc + 16 * v);
  const int32_t* a_pairs =
      reinterpret_cast<const int32_t*>(s.a.data() + static_cast<size_t>(i0) * kp);
  const int a_row = kp / 2;  // pairs per row of the A pack
  const uint16_t* b_row = s.b.data() + 2 * j0;
  for (int p = 0; p < pairs; ++p, b_row += 2 * np) {
    const __m512bh b0 = (__m512bh)_mm512_loadu_si512(b_row);
    const __m512bh b1 = (__m512bh)_mm512_loadu_si512(b_row + 32);
    for (int r = 0; r < 8; ++r) {
      const __m512bh a = (__m512bh)_mm512_set1_epi32(a_pairs[r * a_row + p]);
      acc[r][0] = _mm512_dpbf16_ps(acc[r][0], a, b0);
      acc[r][1] = _mm512_dpbf16_ps(acc[r][1], a, b1);
    }
  }
  for (int r = 0; r < rows; ++r)
    for (int v = 0; v < 2; ++v)
      _mm512_mask_storeu_ps(out + static_cast<size_t>(r) * ldc + 16 * v, live[v], acc[r][v]);
}

void avx512_product(int m, int n, int k, const Scratch& s, int np, int kp, float* c, int ldc,
                    bool accumulate) {
  const int pairs = (k + 1) / 2;
  for (int j0 = 0; j0 < m; j0 += 32)
    for (int i0 = 0; i0 < n; i0 += 8)
      avx512_block(s, np, kp, pairs, i0, j0, std::min(8, n - i0), std::min(32, m - j0), c, ldc,
                   accumulate);
}

}  // namespace

bool bf16_kernel_available(Bf16Kernel kernel) {
  return probe_result(kernel).empty();
}
const std::string& bf16_kernel_unavailable_reason(Bf16Kernel kernel) {
  return probe_result(kernel);
}
const char* bf16_kernel_name(Bf16Kernel kernel) {
  return kernel == Bf16Kernel::kAmx ? "amx" : "avx512-bf16";
}
bool bf16_available() {
  return bf16_kernel_available(Bf16Kernel::kAmx) || bf16_kernel_available(Bf16Kernel::kAvx512);
}
const std::string& bf16_unavailable_reason() {
  static const std::string reason =
      bf16_available() ? std::string()
                       : "this CPU has neither AMX-BF16 (Intel Xeon 4th generation and later) nor "
                         "AVX512-BF16 (AMD Zen 4 and later, Intel Cooper Lake)";
  return reason;
}
Bf16Kernel bf16_kernel() {
  if (!bf16_available()) throw std::logic_error("matmul_bf16: " + bf16_unavailable_reason());
  return bf16_kernel_available(Bf16Kernel::kAmx) ? Bf16Kernel::kAmx : Bf16Kernel::kAvx512;
}

void matmul_bf16(int m, int n, int k, const float* a, int a_rs, int a_cs, const float* b, int b_rs,
                 int b_cs, float* c, int ldc, bool accumulate) {
  matmul_bf16(bf16_kernel(), m, n, k, a, a_rs, a_cs, b, b_rs, b_cs, c, ldc, accumulate);
}

void matmul_bf16(Bf16Kernel kernel, int m, int n, int k, const float* a, int a_rs, int a_cs,
                 const float* b, int b_rs, int b_cs, float* c, int ldc, bool accumulate) {
  if (!bf16_kernel_available(kernel))
    throw std::logic_error(std::string("matmul_bf16 (") + bf16_kernel_name(kernel) +
                           "): " + bf16_kernel_unavailable_reason(kernel));
  const int mp = round_up(n, kBlock), np = round_up(m, kBlock), kp = round_up(k, kTileK);
  thread_local Scratch s;
  s.a.resize(static_cast<size_t>(mp) * kp);
  s.b.resize(static_cast<size_t>(kp) * np);
  pack_rows(b, b_rs, b_cs, n, k, mp, kp, s.a.data());
  pack_pairs(a, a_rs, a_cs, m, k, np, kp, s.b.data());
  if (kernel == Bf16Kernel::kAmx)
    amx_product(m, n, k, s, mp, np, kp, c, ldc, accumulate);
  else
    avx512_product(m, n, k, s, np, kp, c, ldc, accumulate);
}

}  // namespace curricullm
