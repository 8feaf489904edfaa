// The arm model file (data/arm/*.yaml): reading and validating it.
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>

#include "arm_yaml.hpp"
#include "brace/arm.hpp"
#include "brace/arm_urdf.hpp"

namespace brace::arm {
namespace {

// Written as v > 0, not !(v <= 0), so that NaN fails too.
bool positive(double v) {
    return v > 0 && std::isfinite(v);
}

// The links from the URDF the file names (`urdf`, `hand_link`): every joint but the gripper's drives
// a revolute joint of the chain to the hand.
std::optional<std::string> urdf_links(const YAML::Node &y, const std::string &what, const std::string &folder,
                                      ArmModel &m) {
    if (!y["hand_link"])
        return what + ": urdf needs hand_link (the URDF link at the fingertip)";
    const std::string urdf = y["urdf"].as<std::string>();
    const std::string path = !urdf.empty() && urdf.front() == '/' ? urdf : folder + "/" + urdf;
    std::vector<std::string> driven;
    for (const auto &j : m.joints) {
        if (j.name != m.gripper.joint)
            driven.push_back(j.name);
    }
    const auto chain = load_urdf_chain(path, y["hand_link"].as<std::string>(), driven);
    if (!chain)
        return what + ": " + chain.error;
    return links_from_chain(*chain, what, m);
}

// The links section (or the URDF) into m; the error when it is missing or a length is not usable.
std::optional<std::string> parse_links(const YAML::Node &y, const std::string &what, const std::string &folder,
                                       ArmModel &m) {
    const auto l = y["links"];
    if (l && y["urdf"])
        return what + ": give links or urdf, not both";
    if (y["urdf"]) {
        if (auto error = urdf_links(y, what, folder, m))
            return error;
    } else if (!l) {
        return what + ": no links (or urdf)";
    } else {
        m.base_height = l["base_height"].as<double>();
        m.upper_arm = l["upper_arm"].as<double>();
        m.forearm = l["forearm"].as<double>();
        m.hand = l["hand"].as<double>();
    }
    if (!(m.base_height >= 0 && std::isfinite(m.base_height)) || !positive(m.upper_arm) || !positive(m.forearm) ||
        !positive(m.hand)) {
        return what + ": link lengths must be positive finite numbers (metres)";
    }
    return std::nullopt;
}

// The gripper: its joint mapping from the arm file, its geometry from the gripper section.
std::optional<std::string> parse_gripper(const YAML::Node &y, const ArmFile &file, const std::string &what,
                                         ArmModel &m) {
    if (!file.gripper)
        return what + ": no gripper";
    const auto g = y["gripper"];
    m.gripper.joint = file.joints[static_cast<std::size_t>(file.gripper->joint)].name;
    m.gripper.closed_at = file.gripper->closed_at;
    m.gripper.opening_per_rad = file.gripper->opening_per_rad;
    m.gripper.max_opening = g["max_opening"].as<double>();
    m.gripper.finger_width = g["finger_width"].as<double>();
    if (!positive(m.gripper.opening_per_rad) || !positive(m.gripper.max_opening) || !positive(m.gripper.finger_width))
        return what + ": gripper opening_per_rad, max_opening and finger_width must be positive";
    if (g["finger_axis"]) {
        m.gripper.finger_axis = g["finger_axis"].as<double>();
        if (!(m.gripper.finger_axis >= 0 && m.gripper.finger_axis <= M_PI))
            return what + ": gripper finger_axis must be an angle from 0 to pi (rad, from the radial direction)";
    }
    return std::nullopt;
}

// The planner's joints by name (waist, shoulder, elbow, wrist, the gripper's) into their indices.
std::optional<std::string> find_named_joints(const std::string &what, ArmModel &m) {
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
            return what + ": no joint named " + name + " (a 4-DOF arm with a gripper)";
    }
    if (!find("wrist_rotate", &m.roll))
        m.roll = -1;
    return std::nullopt;
}

} // namespace

Expected<ArmModel> parse_arm_model(const std::string &text, const std::string &what) {
    return parse_arm_model_in(text, what, ".");
}

Expected<ArmModel> parse_arm_model_in(const std::string &text, const std::string &what, const std::string &folder) {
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
        if (auto error = parse_gripper(y, *file, what, m))
            return E::fail(*error);
        if (auto error = parse_links(y, what, folder, m))
            return E::fail(*error);
        if (auto error = find_named_joints(what, m))
            return E::fail(*error);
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
    const std::string folder = std::filesystem::path(path).parent_path().string();
    return parse_arm_model_in(ss.str(), path, folder.empty() ? "." : folder);
}

} // namespace brace::arm
