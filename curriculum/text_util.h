// Plain-text helpers of the curriculum library (parsers, prompts, statistics): trimming, line
// splitting, markdown decoration removal, joining, template filling.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "core/text.h"

namespace curricullm {

std::string to_lower(std::string s);
// Splits on '\n' (a trailing '\r' is removed from each line); a final newline adds no line.
std::vector<std::string> split_lines(const std::string& text);
std::string join(const std::vector<std::string>& parts, const std::string& separator);
// Splits on every occurrence of `separator` (non-empty); "" gives one empty part.
std::vector<std::string> split(const std::string& text, const std::string& separator);
// Removes markdown decoration from one line: leading '>' quotes, '#' headers, bullets
// ("- ", "* ", "+ ", "• "), list numbers ("1. ", "2) ") before a word, **bold** / __bold__
// markers and single '*'/'_' emphasis around a "Label:"; then trims.
std::string strip_markdown(const std::string& line);
// Replaces every {{name}} in `text` by values.at(name). Throws std::logic_error naming the
// template and the placeholder when a placeholder has no value or a value is never used.
std::string fill_template(const std::string& template_name, const std::string& text,
                          const std::map<std::string, std::string>& values);

}  // namespace curricullm
