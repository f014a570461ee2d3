#include "kernels/codegen.h"

#include <cstdio>
#include <sstream>

namespace curricullm {

std::string state_struct_source(const Schema& schema) {
  std::ostringstream out;
  out << "struct State {\n";
  for (const Variable& v : schema.variables()) {
    out << "  float " << v.name;
    if (v.width > 1) out << "[" << v.width << "]";
    out << ";  // " << v.description;
    if (!v.unit.empty()) out << " [" << v.unit << "]";
    out << "\n";
  }
  out << "};\n";
  return out.str();
}

namespace {

// Envs per chunk of the env loop: a multiple of every vector width times the JIT's interleave
// count (16 lanes x 4 on AVX-512), so a loop over whole chunks never reaches the vectoriser's
// scalar (or narrower-vector) remainder.
constexpr int kChunk = 64;

// `x` as a C float literal that reads back as exactly `x`.
std::string float_literal(float x) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.9ef", static_cast<double>(x));
  return buf;
}

// The statements that fill `State s` from row `row` of the column pointers `prefix<c>`.
void load_state(std::ostringstream& out, const Schema& schema, const std::string& prefix,
                const std::string& row) {
  for (int v = 0; v < schema.num_variables(); ++v) {
    const Variable& var = schema.variables()[v];
    int first = schema.first_column(v);
    for (int k = 0; k < var.width; ++k) {
      out << "    s." << var.name;
      if (var.width > 1) out << "[" << k << "]";
      out << " = " << prefix << first + k << "[" << row << "]";
      // A protocol's view (rescaled_schema): the columns hold the env's own normalisation.
      if (const float f = schema.view_factor(v, k); f != 1.0f) out << " * " << float_literal(f);
      out << ";\n";
    }
  }
}

}  // namespace

// Why the remainder goes through a padded copy: vectorised math (libmvec) and scalar libm round
// differently, so if the last envs of a block took the vectoriser's scalar remainder an env's
// reward would depend on where blocks start and end, and the batch's block size depends on the
// thread count. Every env therefore runs through the same vector code: whole chunks in place,
// the last partial chunk on a copy padded with its final row (a real state, so no new faults)
// whose padding rewards are dropped. One out-of-line row loop serves both, so the reward is
// compiled (and vectorised) once. The loop is `flatten`ed: a reward too long for the inliner's
// cost threshold (a 30-line snippet already) would otherwise stay a call per env, and a loop
// with a call in it is not vectorised.
std::string kernel_loop_source(const Schema& schema, const std::string& symbol) {
  const int columns = schema.num_columns();
  const std::string rows = kernel_rows_symbol(symbol);
  std::ostringstream out;
  out << "extern \"C\" {\nstatic __attribute__((noinline, flatten)) void " << rows
      << "(const float* const* __restrict columns, long begin, long end,\n"
      << "    float* __restrict reward) {\n";
  for (int c = 0; c < columns; ++c)
    out << "  const float* __restrict c" << c << " = columns[" << c << "];\n";
  out << "  for (long i = begin; i < end; ++i) {\n    State s;\n";
  load_state(out, schema, "c", "i");
  out << "    reward[i] = reward_curriculum(s);\n  }\n}\n}\n";
  out << "extern \"C\" void " << symbol
      << "(const float* const* __restrict columns, long begin, long end,\n"
      << "    float* __restrict reward) {\n";
  out << "  const long whole_end = begin + (end - begin) / " << kChunk << " * " << kChunk << ";\n";
  out << "  " << rows << "(columns, begin, whole_end, reward);\n";
  out << "  if (whole_end == end) return;\n";
  out << "  const long rest = end - whole_end;\n";
  out << "  float padded[" << columns << "][" << kChunk << "];\n";
  out << "  const float* padded_columns[" << columns << "];\n";
  out << "  float padded_reward[" << kChunk << "];\n";
  out << "  for (int c = 0; c < " << columns << "; ++c) {\n";
  out << "    for (int j = 0; j < " << kChunk << "; ++j)\n";
  out << "      padded[c][j] = columns[c][j < rest ? whole_end + j : end - 1];\n";
  out << "    padded_columns[c] = padded[c];\n  }\n";
  out << "  " << rows << "(padded_columns, 0, " << kChunk << ", padded_reward);\n";
  out << "  for (long j = 0; j < rest; ++j) reward[whole_end + j] = padded_reward[j];\n}\n";
  return out.str();
}

std::string kernel_rows_symbol(const std::string& symbol) {
  return symbol + "_rows";
}

std::string kernel_translation_unit(const Schema& schema, const std::string& api_include,
                                    const std::string& snippet, const std::string& snippet_name,
                                    const std::string& symbol) {
  std::ostringstream out;
  out << "#include \"" << api_include << "\"\n" << state_struct_source(schema);
  out << "#line 1 \"" << snippet_name << "\"\n" << snippet;
  if (!snippet.empty() && snippet.back() != '\n') out << "\n";
  out << "#line 1 \"<kernel loop>\"\n" << kernel_loop_source(schema, symbol);
  return out.str();
}

}  // namespace curricullm
