// ColumnStore: a struct-of-arrays block of float32 columns, one row per env.
//
// Owns (num_columns x stride) floats in one 64-byte-aligned allocation. Column c starts at
// data() + c * stride(), and stride() = num_rows rounded up to a multiple of 16 floats, so every
// column starts on a 64-byte boundary (one AVX-512 vector). Padding rows are zero and never read
// by kernels (which loop over [begin, end) of real rows).
#pragma once

#include <cstddef>
#include <memory>
#include <vector>

namespace curricullm {

class ColumnStore {
 public:
  ColumnStore() = default;
  ColumnStore(int num_columns, int num_rows);
  ColumnStore(ColumnStore&&) noexcept = default;
  ColumnStore& operator=(ColumnStore&&) noexcept = default;

  int num_columns() const { return num_columns_; }
  int num_rows() const { return num_rows_; }
  size_t stride() const { return stride_; }

  float* column(int c) { return data_.get() + c * stride_; }
  const float* column(int c) const { return data_.get() + c * stride_; }
  float& at(int c, int row) { return data_.get()[c * stride_ + row]; }
  float at(int c, int row) const { return data_.get()[c * stride_ + row]; }
  // Column base pointers, the form reward kernels take (`const float* const* columns`).
  const float* const* column_pointers() const { return pointers_.data(); }
  size_t bytes() const { return sizeof(float) * stride_ * num_columns_; }

 private:
  struct AlignedFree {
    void operator()(float* p) const;
  };
  int num_columns_ = 0;
  int num_rows_ = 0;
  size_t stride_ = 0;
  std::unique_ptr<float[], AlignedFree> data_;
  std::vector<const float*> pointers_;
};

}  // namespace curricullm
