// The arm model file (data/arm/*.yaml): reading and validating it.
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "brace/arm.hpp"

namespace brace::arm {

Expected<ArmModel> parse_arm_model(const std::string &text, const std::string &what) {
    using E = Expected<ArmModel>;
    try {
        const YAML::Node y = YAML::Load(text);
        if (!y["version"] || y["version"].as<int>() != kArmModelVersion) {
            return E::fail(what + ": version is not " + std::to_string(kArmModelVersion) + " (unknown arm model format)");
        }
        ArmModel m;
        m.name = y["name"] ? y["name"].as<std::string>() : "arm";
        const auto l = y["links"];
        if (!l) return E::fail(what + ": no links");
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
        for (const auto &j : y["joints"]) {
            Joint J;
            J.name = j["name"].as<std::string>();
            J.id = j["id"].as<int>();
            J.center = j["center"] ? j["center"].as<int>() : 512;
            J.direction = j["direction"] ? j["direction"].as<int>() : 1;
            J.min = j["min"].as<double>();
            J.max = j["max"].as<double>();
            J.vmax = j["vmax"].as<double>();
            J.amax = j["amax"].as<double>();
            J.jmax = j["jmax"].as<double>();
            if (!(J.min < J.max) || !std::isfinite(J.min) || !std::isfinite(J.max) || !positive(J.vmax) ||
                !positive(J.amax) || !positive(J.jmax) || (J.direction != 1 && J.direction != -1)) {
                return E::fail(what + ": joint " + J.name + " has bad limits (finite min < max, positive finite vmax/amax/jmax, direction +-1)");
            }
            m.joints.push_back(J);
        }
        const auto g = y["gripper"];
        if (!g) return E::fail(what + ": no gripper");
        m.gripper.joint = g["joint"].as<std::string>();
        m.gripper.closed_at = g["closed_at"].as<double>();
        m.gripper.opening_per_rad = g["opening_per_rad"].as<double>();
        m.gripper.max_opening = g["max_opening"].as<double>();
        m.gripper.finger_width = g["finger_width"].as<double>();
        if (!std::isfinite(m.gripper.closed_at) || !positive(m.gripper.opening_per_rad) ||
            !positive(m.gripper.max_opening) || !positive(m.gripper.finger_width)) {
            return E::fail(what + ": gripper opening_per_rad, max_opening and finger_width must be positive (closed_at finite)");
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
        for (const auto &[name, idx] : {std::pair<std::string, int *>{"waist", &m.waist}, {"shoulder", &m.shoulder},
                                        {"elbow", &m.elbow}, {"wrist", &m.wrist}, {m.gripper.joint, &m.grip}}) {
            if (!find(name, idx)) return E::fail(what + ": no joint named " + name + " (a 4-DOF arm with a gripper)");
        }
        return E::ok(std::move(m));
    } catch (const YAML::Exception &e) {
        return E::fail(what + ": not a valid arm model (" + std::string(e.what()) + ")");
    }
}

Expected<ArmModel> load_arm_model(const std::string &path) {
    std::ifstream f(path);
    if (!f) return Expected<ArmModel>::fail("cannot read arm model " + path + " (missing or unreadable)");
    std::stringstream ss;
    ss << f.rdbuf();
    return parse_arm_model(ss.str(), path);
}

}  // namespace brace::arm
