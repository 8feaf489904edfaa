// Inside brace_arm: the shared part of the arm file read from an already parsed YAML document, so
// that parse_arm_model (which also reads the links) parses the text once.
#pragma once

#include <string>
#include <yaml-cpp/yaml.h>

#include "brace/arm.hpp"

namespace brace::arm {

// As parse_arm_file, from the document's root node.
Expected<ArmFile> parse_arm_node(const YAML::Node &root, const std::string &what);

} // namespace brace::arm
