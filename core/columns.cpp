#include "core/columns.h"

#include <cstdlib>
#include <cstring>
#include <new>
#include <stdexcept>
#include <string>

namespace curricullm {

void ColumnStore::AlignedFree::operator()(float* p) const {
  std::free(p);
}

ColumnStore::ColumnStore(int num_columns, int num_rows)
    : num_columns_(num_columns), num_rows_(num_rows) {
  if (num_columns < 0 || num_rows < 0)
    throw std::invalid_argument("ColumnStore: negative size " + std::to_string(num_columns) + "x" +
                                std::to_string(num_rows));
  stride_ = (static_cast<size_t>(num_rows) + 15) / 16 * 16;
  size_t bytes = sizeof(float) * stride_ * static_cast<size_t>(num_columns);
  size_t alloc = bytes == 0 ? 64 : (bytes + 63) / 64 * 64;
  void* p = std::aligned_alloc(64, alloc);
  if (!p) throw std::bad_alloc();
  std::memset(p, 0, alloc);
  data_.reset(static_cast<float*>(p));
  pointers_.resize(num_columns);
  for (int c = 0; c < num_columns; ++c) pointers_[c] = column(c);
}

}  // namespace curricullm
