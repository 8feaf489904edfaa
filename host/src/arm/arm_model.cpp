// The arm model file (data/arm/*.yaml): reading and validating it.
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "arm_yaml.hpp"
#include "brace/arm.hpp"

namespace brace::arm {

Expected<ArmModel> parse_arm_model(const std::string &text, const std::string &what) {
    using E = Expected<ArmModel>;
    try {
        const YAML::Node y = YAML::Load(text);
        if (!y.IsMap() || !y["version"] || y["version"].as<int>() != kArmModelVersion) {
            return E::fail(what + ": version is not " + std::to_string(kArmModelVersion) +
                           " (unknown arm model format)");
        }
        const auto file = parse_arm_node(y, what); // joints, gripper mapping, control: checked there
        if (!file)
            return E::fail(file.error);
        ArmModel m;
        m.name = file->name.empty() ? "arm" : file->name;
        m.joints = file->joints;
        const auto l = y["links"];
        if (!l)
            return E::fail(what + ": no links");
        m.base_height = l["base_height"].as<double>();
        m.upper_arm = l["upper_arm"].as<double>();
        m.forearm = l["forearm"].as<double>();
        m.hand = l["hand"].as<double>();
        // Written so NaN fails too (NaN <= 0 is false: a `vmax: .nan` was accepted; found with host/fuzz)
        auto positive = [](double v) { return v > 0 && std::isfinite(v); };
        if (!(m.base_height >= 0 && std::isfinite(m.base_height)) || !positive(m.upper_arm) || !positive(m.forearm) ||
            !positive(m.hand)) {
            return E::fail(what + ": link lengths must be positive finite numbers (metres)");
        }
        if (!file->gripper)
            return E::fail(what + ": no gripper");
        const auto g = y["gripper"];
        m.gripper.joint = file->joints[static_cast<std::size_t>(file->gripper->joint)].name;
        m.gripper.closed_at = file->gripper->closed_at;
        m.gripper.opening_per_rad = file->gripper->opening_per_rad;
        m.gripper.max_opening = g["max_opening"].as<double>();
        m.gripper.finger_width = g["finger_width"].as<double>();
        if (!positive(m.gripper.opening_per_rad) || !positive(m.gripper.max_opening) ||
            !positive(m.gripper.finger_width)) {
            return E::fail(what + ": gripper opening_per_rad, max_opening and finger_width must be positive");
        }
        if (g["finger_axis"]) {
            m.gripper.finger_axis = g["finger_axis"].as<double>();
            if (!(m.gripper.finger_axis >= 0 && m.gripper.finger_axis <= M_PI)) {
                return E::fail(what +
                               ": gripper finger_axis must be an angle from 0 to pi (rad, from the radial direction)");
            }
        }
        auto find = [&](const std::string &name, int *idx) {
            for (std::size_t i = 0; i < m.joints.size(); ++i) {
                if (m.joints[i].name == name) {
                    *idx = static_cast<int>(i);
                    return true;
                }
            }
            return false;
        };
        for (const auto &[name, idx] : {std::pair<std::string, int *>{"waist", &m.waist},
                                        {"shoulder", &m.shoulder},
                                        {"elbow", &m.elbow},
                                        {"wrist", &m.wrist},
                                        {m.gripper.joint, &m.grip}}) {
            if (!find(name, idx))
                return E::fail(what + ": no joint named " + name + " (a 4-DOF arm with a gripper)");
        }
        return E::ok(std::move(m));
    } catch (const YAML::Exception &e) {
        return E::fail(what + ": not a valid arm model (" + std::string(e.what()) + ")");
    }
}

Expected<ArmModel> load_arm_model(const std::string &path) {
    std::ifstream f(path);
    if (!f)
        return Expected<ArmModel>::fail("cannot read arm model " + path + " (missing or unreadable)");
    std::stringstream ss;
    ss << f.rdbuf();
    return parse_arm_model(ss.str(), path);
}

} // namespace brace::arm
