// `curricullm envs [--json]`: every env with its schema.
#include <algorithm>
#include <cstdio>
#include <string>

#include "apps/commands.h"
#include "core/json_line.h"
#include "robots/registry.h"

namespace curricullm {

int& command_exit_code() {
  static int code = 0;
  return code;
}

namespace {

std::string scales_json(const std::vector<float>& values) {
  std::string out = "[";
  for (size_t k = 0; k < values.size(); ++k) {
    JsonLine tmp;
    tmp.add("s", static_cast<double>(values[k]));
    std::string s = tmp.str();  // {"s": x}
    out += (k ? ", " : "") + s.substr(6, s.size() - 7);
  }
  return out + "]";
}

// `paper_scale`: what `--protocol paper` shows reward code (EnvSpec::paper_scales).
std::string schema_json(const Schema& schema, const Schema& paper) {
  std::string out = "[";
  for (size_t i = 0; i < schema.variables().size(); ++i) {
    const Variable& v = schema.variables()[i];
    JsonLine j;
    j.add("name", v.name).add("width", v.width).add("unit", v.unit);
    j.add_raw("scale", scales_json(v.scales));
    j.add_raw("paper_scale", scales_json(paper.variables()[i].scales));
    j.add("description", v.description);
    out += (i ? ", " : "") + j.str();
  }
  return out + "]";
}

// Scales as short decimals ("1", "0.1", "1.5,1.5,0.3"); one entry when all components agree.
std::string scales_text(const Variable& v) {
  std::string out;
  for (size_t k = 0; k < v.scales.size(); ++k) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", static_cast<double>(v.scales[k]));
    out += (k ? "," : "") + std::string(buf);
  }
  return out;
}

// Columns sized to the env's longest name, unit and scale, so every row lines up.
void print_env_text(const EnvSpec& s) {
  std::printf("%s  (obs %d, actions %d in [%g, %g], %d steps of %.3f s)\n", s.name.c_str(),
              s.obs_dim(), s.action_dim, -static_cast<double>(s.action_bound),
              static_cast<double>(s.action_bound), s.max_episode_steps, s.control_dt);
  int name_w = 4, unit_w = 4, scale_w = 5;
  for (const Variable& v : s.schema.variables()) {
    name_w = std::max(name_w, static_cast<int>(v.name.size()));
    unit_w = std::max(unit_w, static_cast<int>(v.unit.size()));
    scale_w = std::max(scale_w, static_cast<int>(scales_text(v).size()) + 1);
  }
  for (const Variable& v : s.schema.variables()) {
    std::string scale = "x" + scales_text(v);
    std::printf("  %-*s %2d  %-*s %-*s %s\n", name_w, v.name.c_str(), v.width, unit_w,
                v.unit.c_str(), scale_w, scale.c_str(), v.description.c_str());
  }
  for (const GoalDimension& d : s.goal_space)
    std::printf("  goal space: %s target [%g, %g], outer bounds [%g, %g] %s\n", d.name.c_str(),
                static_cast<double>(d.target_lo), static_cast<double>(d.target_hi),
                static_cast<double>(d.outer_lo), static_cast<double>(d.outer_hi), d.unit.c_str());
}

void print_envs(bool json) {
  std::string all = "[";
  bool first = true;
  for (const EnvEntry& e : env_registry()) {
    const EnvSpec& s = e.spec();
    if (json) {
      JsonLine j;
      j.add("name", s.name).add("obs_dim", s.obs_dim()).add("action_dim", s.action_dim);
      j.add("action_bound", static_cast<double>(s.action_bound));
      j.add("max_episode_steps", s.max_episode_steps)
          .add("control_dt", static_cast<double>(s.control_dt));
      j.add_raw("schema", schema_json(s.schema, rescaled_schema(s.schema, s.paper_scales)));
      std::string goals = "[";
      for (size_t g = 0; g < s.goal_space.size(); ++g) {
        const GoalDimension& d = s.goal_space[g];
        JsonLine gj;
        gj.add("name", d.name).add("target_lo", static_cast<double>(d.target_lo));
        gj.add("target_hi", static_cast<double>(d.target_hi));
        gj.add("outer_lo", static_cast<double>(d.outer_lo))
            .add("outer_hi", static_cast<double>(d.outer_hi));
        gj.add("unit", d.unit);
        goals += (g ? ", " : "") + gj.str();
      }
      j.add_raw("goal_space", goals + "]");
      all += (first ? "" : ", ") + j.str();
      first = false;
      continue;
    }
    print_env_text(s);
  }
  if (json) std::printf("{\"envs\": %s]}\n", all.c_str());
}

}  // namespace

void add_envs_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("envs", "List envs and their schemas");
  auto json = std::make_shared<bool>(false);
  cmd->add_flag("--json", *json, "One JSON object on the last line");
  cmd->callback([json] { print_envs(*json); });
}

}  // namespace curricullm
