#include "kernels/codegen.h"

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

std::string kernel_loop_source(const Schema& schema, const std::string& symbol) {
  std::ostringstream out;
  out << "extern \"C\" void " << symbol
      << "(const float* const* __restrict columns, long begin, long end,\n"
      << "    float* __restrict reward) {\n";
  for (int c = 0; c < schema.num_columns(); ++c)
    out << "  const float* __restrict c" << c << " = columns[" << c << "];\n";
  out << "  for (long i = begin; i < end; ++i) {\n    State s;\n";
  for (int v = 0; v < schema.num_variables(); ++v) {
    const Variable& var = schema.variables()[v];
    int first = schema.first_column(v);
    if (var.width == 1) {
      out << "    s." << var.name << " = c" << first << "[i];\n";
    } else {
      for (int k = 0; k < var.width; ++k)
        out << "    s." << var.name << "[" << k << "] = c" << first + k << "[i];\n";
    }
  }
  out << "    reward[i] = reward_curriculum(s);\n  }\n}\n";
  return out.str();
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
