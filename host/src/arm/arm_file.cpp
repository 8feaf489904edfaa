// The arm file (data/arm/*.yaml), the part every reader shares: joints with IDs, zero offsets,
// directions and limits, the gripper mapping and the control section, each field checked and named
// in errors. braced uploads it to the controller; parse_arm_model (arm_model.cpp) adds the links.
#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

#include "brace/arm.hpp"
#include "brace/joint_config_t.hpp"
#include "arm_yaml.hpp"

namespace brace::arm {
namespace {

struct FieldError {
    std::string what;
};

double number(const YAML::Node &node, const std::string &where) {
    if (!node || !node.IsScalar()) {
        throw FieldError{where + " is missing or not a number"};
    }
    try {
        const double v = node.as<double>();
        if (!std::isfinite(v)) {
            throw FieldError{where + " must be finite"};
        }
        return v;
    } catch (const YAML::Exception &) {
        throw FieldError{where + " is not a number"};
    }
}

// Limits above this are typos, and would overflow the float of joint_config_t (1e39 -> inf).
constexpr double kMaxRate = 1e6;
// A joint's range: one turn either way (the AX-12 itself spans 300 degrees).
constexpr double kOneTurn = 6.2832;

double positive(const YAML::Node &node, const std::string &where) {
    const double v = number(node, where);
    if (v <= 0.0 || v > kMaxRate) {
        throw FieldError{where + " must be a positive number up to 1e+06"};
    }
    return v;
}

double angle(const YAML::Node &node, const std::string &where) {
    const double v = number(node, where);
    if (v < -kOneTurn || v > kOneTurn) {
        throw FieldError{where + " must be within -6.2832..6.2832 rad (one turn)"};
    }
    return v;
}

int integer(const YAML::Node &node, const std::string &where, int lo, int hi) {
    const double v = number(node, where);
    if (v != std::floor(v) || v < lo || v > hi) {
        throw FieldError{where + " must be an integer in " + std::to_string(lo) + ".." + std::to_string(hi)};
    }
    return static_cast<int>(v);
}

int optional_integer(const YAML::Node &parent, const char *key, const std::string &where, int lo, int hi,
                     int fallback) {
    return parent[key] ? integer(parent[key], where + "." + key, lo, hi) : fallback;
}

int direction(const YAML::Node &parent, const std::string &where, int fallback) {
    const int d = optional_integer(parent, "direction", where, -1, 1, fallback);
    if (d == 0) {
        throw FieldError{where + ".direction must be 1 or -1"};
    }
    return d;
}

// `pair: {id: 3, center: 511, direction: -1}`: the joint's mirrored second servo. Mounted mirrored,
// it turns the other way: its direction defaults to the opposite of the joint's, and the same
// direction is refused (the two horns would turn against each other).
std::optional<PairedServo> parse_pair(const YAML::Node &j, const std::string &at, int joint_direction) {
    const YAML::Node p = j["pair"];
    if (!p) {
        return std::nullopt;
    }
    if (!p.IsMap()) {
        throw FieldError{at + ".pair must be a mapping {id, center, direction}"};
    }
    PairedServo s;
    s.id = integer(p["id"], at + ".pair.id", 0, 253);
    s.center = optional_integer(p, "center", at + ".pair", 0, 1023, 512);
    s.direction = direction(p, at + ".pair", -joint_direction);
    if (s.direction == joint_direction) {
        throw FieldError{at + ".pair.direction " + std::to_string(s.direction) +
                         " equals the joint's own: a mirrored pair turning the same way would fight; give it " +
                         std::to_string(-joint_direction)};
    }
    return s;
}

Joint parse_joint(const YAML::Node &j, size_t i) {
    const std::string at = "joints[" + std::to_string(i) + "]";
    if (!j.IsMap()) {
        throw FieldError{at + " must be a mapping"};
    }
    Joint s;
    s.name = j["name"] ? j["name"].as<std::string>() : "j" + std::to_string(i);
    s.id = integer(j["id"], at + ".id", 0, 253);
    s.center = optional_integer(j, "center", at, 0, 1023, 512);
    s.direction = direction(j, at, 1);
    s.min = angle(j["min"], at + ".min");
    s.max = angle(j["max"], at + ".max");
    if (s.min >= s.max) {
        throw FieldError{at + ".min must be below max"};
    }
    s.vmax = positive(j["vmax"], at + ".vmax");
    s.amax = positive(j["amax"], at + ".amax");
    s.jmax = positive(j["jmax"], at + ".jmax");
    s.pair = parse_pair(j, at, s.direction);
    if (s.pair && s.pair->id == s.id) {
        throw FieldError{at + ".pair.id " + std::to_string(s.id) + " is the joint's own id"};
    }
    return s;
}

GripperMapping parse_gripper(const YAML::Node &g, const std::vector<Joint> &joints) {
    GripperMapping s;
    const YAML::Node joint = g["joint"];
    if (!joint) {
        throw FieldError{"gripper.joint is missing (a joint name or index)"};
    }
    for (size_t i = 0; i < joints.size(); i++) {
        if (joints[i].name == joint.as<std::string>()) {
            s.joint = static_cast<int>(i);
        }
    }
    if (s.joint < 0) {
        s.joint = integer(joint, "gripper.joint (no joint of that name)", 0, static_cast<int>(joints.size()) - 1);
    }
    // opening = (angle - closed_at) x opening_per_rad, as data/arm/*.yaml defines it
    s.opening_per_rad = number(g["opening_per_rad"], "gripper.opening_per_rad");
    s.closed_at = g["closed_at"] ? number(g["closed_at"], "gripper.closed_at") : 0.0;
    return s;
}

ArmFile arm_file_from_yaml(const YAML::Node &root) {
    if (!root.IsMap()) {
        throw FieldError{"the file is not a YAML mapping"};
    }
    ArmFile arm;
    arm.name = root["name"] ? root["name"].as<std::string>() : "";
    const YAML::Node joints = root["joints"];
    const std::size_t max_joints = static_cast<std::size_t>(brace::joint_config_t::MAX_JOINTS);
    if (!joints || !joints.IsSequence() || joints.size() < 1 || joints.size() > max_joints) {
        throw FieldError{"joints must be a list of 1.." + std::to_string(max_joints) + " joints"};
    }
    std::set<int> ids;
    std::set<std::string> names;
    for (size_t i = 0; i < joints.size(); i++) {
        Joint s = parse_joint(joints[i], i);
        if (!ids.insert(s.id).second) {
            throw FieldError{"joints[" + std::to_string(i) + "].id " + std::to_string(s.id) + " is used twice"};
        }
        if (s.pair && !ids.insert(s.pair->id).second) {
            throw FieldError{"joints[" + std::to_string(i) + "].pair.id " + std::to_string(s.pair->id) +
                             " is used twice"};
        }
        if (!names.insert(s.name).second) {
            throw FieldError{"joints[" + std::to_string(i) + "].name '" + s.name + "' is used twice"};
        }
        arm.joints.push_back(s);
    }
    if (root["gripper"]) {
        arm.gripper = parse_gripper(root["gripper"], arm.joints);
    }
    if (const YAML::Node c = root["control"]) {
        ControlConfig &k = arm.control;
        k.control_hz = optional_integer(c, "control_hz", "control", 10, 1000, k.control_hz);
        k.telemetry_hz = optional_integer(c, "telemetry_hz", "control", 1, k.control_hz, k.telemetry_hz);
        k.watchdog_ms = optional_integer(c, "watchdog_ms", "control", 0, 10000, k.watchdog_ms);
        k.return_delay = optional_integer(c, "return_delay", "control", 0, 254, k.return_delay);
        k.status_return_level = optional_integer(c, "status_return_level", "control", 1, 2, k.status_return_level);
        if (c["pair_tolerance"]) {
            k.pair_tolerance = angle(c["pair_tolerance"], "control.pair_tolerance");
            // the controller's bound: a looser pair would fight unnoticed for too long
            if (k.pair_tolerance <= 0 || k.pair_tolerance > 0.5) {
                throw FieldError{"control.pair_tolerance must be above 0 rad and at most 0.5 rad"};
            }
        }
        if (c["estop"]) {
            const std::string mode = c["estop"].as<std::string>();
            if (mode != "hold" && mode != "torque_off") {
                throw FieldError{"control.estop must be hold or torque_off"};
            }
            k.estop_torque_off = mode == "torque_off";
        }
    }
    return arm;
}

} // namespace

Expected<ArmFile> parse_arm_node(const YAML::Node &root, const std::string &what) {
    try {
        return Expected<ArmFile>::ok(arm_file_from_yaml(root));
    } catch (const FieldError &e) {
        return Expected<ArmFile>::fail(what + ": " + e.what);
    } catch (const YAML::Exception &e) {
        return Expected<ArmFile>::fail(what + ": not valid YAML: " + std::string(e.what()));
    }
}

Expected<ArmFile> parse_arm_file(const std::string &text, const std::string &what) {
    try {
        return parse_arm_node(YAML::Load(text), what);
    } catch (const YAML::Exception &e) {
        return Expected<ArmFile>::fail(what + ": not valid YAML: " + std::string(e.what()));
    }
}

Expected<ArmFile> load_arm_file(const std::string &path) {
    std::ifstream in(path);
    if (!in)
        return Expected<ArmFile>::fail("cannot read " + path + " (" + std::strerror(errno) + ")");
    std::stringstream text;
    text << in.rdbuf();
    return parse_arm_file(text.str(), path);
}

} // namespace brace::arm
