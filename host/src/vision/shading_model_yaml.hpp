// The shading model read from a node of an already parsed model.yml: bg_method.cpp reads the file
// once, and the node holds 12,000 numbers that a second YAML parse would scan again.
#pragma once

#include <yaml-cpp/yaml.h>

#include <string>

#include "brace/expected.hpp"
#include "brace/shading_model.hpp"

namespace brace::vision {

// colours: the node's colours block when the caller has cut it out of the text (see bg_method.cpp);
// null: the node's own.
Expected<ShadingModel> shading_model_from_node(const YAML::Node &doc, const std::string *colours = nullptr);

} // namespace brace::vision
