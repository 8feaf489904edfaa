// Inside brace_arm: the shared part of the arm file read from an already parsed YAML document, so
// that parse_arm_model (which also reads the links) parses the text once.
#pragma once

#include <optional>
#include <string>
#include <yaml-cpp/yaml.h>

#include "brace/arm.hpp"
#include "brace/arm_urdf.hpp"

namespace brace::arm {

// As parse_arm_file, from the document's root node.
Expected<ArmFile> parse_arm_node(const YAML::Node &root, const std::string &what);

// The 4-DOF model's link lengths from a URDF chain (urdf_chain.cpp), after checking that it follows
// brace's joint convention; the error names the joint and what is off.
std::optional<std::string> links_from_chain(const UrdfChain &c, const std::string &what, ArmModel &m);

} // namespace brace::arm
