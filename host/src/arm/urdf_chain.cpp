// An arm's kinematic chain from a URDF (urdfdom), and the links of brace's 4-DOF model from it.
#include <urdf_parser/urdf_parser.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include "arm_yaml.hpp"
#include "brace/arm.hpp"
#include "brace/arm_urdf.hpp"

namespace brace::arm {
namespace {

const char *type_name(int t) {
    switch (t) {
        case urdf::Joint::REVOLUTE:
            return "revolute";
        case urdf::Joint::CONTINUOUS:
            return "continuous";
        case urdf::Joint::PRISMATIC:
            return "prismatic";
        case urdf::Joint::FLOATING:
            return "floating";
        case urdf::Joint::PLANAR:
            return "planar";
        case urdf::Joint::FIXED:
            return "fixed";
        default:
            return "of unknown type";
    }
}

Eigen::Isometry3d to_eigen(const urdf::Pose &p) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
    t.linear() = Eigen::Quaterniond(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z).toRotationMatrix();
    return t;
}

std::string mm(double m) {
    char b[32];
    std::snprintf(b, sizeof b, "%.1f mm", m * 1000.0);
    return b;
}

// The joints from the root to `hand`, by walking up from the hand (a URDF is a tree).
std::vector<urdf::JointConstSharedPtr> path_to(const urdf::ModelInterface &model, const std::string &hand) {
    std::vector<urdf::JointConstSharedPtr> up;
    for (auto link = model.getLink(hand); link && link->parent_joint;
         link = model.getLink(link->parent_joint->parent_link_name))
        up.push_back(link->parent_joint);
    return {up.rbegin(), up.rend()};
}

std::string path_text(const urdf::ModelInterface &model, const std::vector<urdf::JointConstSharedPtr> &path) {
    std::string s = model.getRoot()->name;
    for (const auto &j : path)
        s += " > " + j->name;
    return s;
}

} // namespace

Expected<UrdfChain> load_urdf_chain(const std::string &path, const std::string &hand_link,
                                    const std::vector<std::string> &driven) {
    using R = Expected<UrdfChain>;
    std::ifstream f(path);
    if (!f)
        return R::fail("cannot read URDF " + path + " (missing or unreadable)");
    std::stringstream ss;
    ss << f.rdbuf();
    const urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(ss.str());
    if (!model)
        return R::fail(path + ": not a valid URDF (urdfdom could not parse it; its message is above)");
    if (!model->getLink(hand_link))
        return R::fail(path + " has no link '" + hand_link +
                       "' (the arm file's hand_link); name the link at the fingertip");
    const auto chain = path_to(*model, hand_link);
    std::set<std::string> on_chain;
    for (const auto &j : chain)
        on_chain.insert(j->name);
    for (const auto &name : driven) {
        const auto j = model->getJoint(name);
        if (!j)
            return R::fail(path + " has no joint '" + name +
                           "' (the arm file maps it to a servo); name the URDF's joints as the arm file does");
        if (j->type != urdf::Joint::REVOLUTE && j->type != urdf::Joint::CONTINUOUS)
            return R::fail(path + ": joint '" + name + "' is " + type_name(j->type) +
                           " (an AX-12 turns: make it revolute or continuous)");
        if (!on_chain.count(name))
            return R::fail(path + ": joint '" + name + "' is not on the chain to the hand '" + hand_link + "' (" +
                           path_text(*model, chain) + "); the hand link must come after every arm joint");
    }
    UrdfChain c{model->getRoot()->name, hand_link, {}};
    const std::set<std::string> drives(driven.begin(), driven.end());
    for (const auto &j : chain) {
        UrdfJoint u{j->name, drives.count(j->name) != 0, to_eigen(j->parent_to_joint_origin_transform),
                    Eigen::Vector3d(j->axis.x, j->axis.y, j->axis.z)};
        if (!u.driven && j->type != urdf::Joint::FIXED)
            return R::fail(path + ": joint '" + j->name + "' on the chain to the hand is " + type_name(j->type) +
                           " but the arm file drives no servo with it; map it or make it fixed");
        if (u.driven && u.axis.norm() < 1e-9)
            return R::fail(path + ": joint '" + j->name + "' has no axis");
        c.joints.push_back(u);
    }
    return R::ok(std::move(c));
}

Eigen::Vector3d chain_fk(const UrdfChain &c, const ArmModel &m, const JointVector &q) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    for (const auto &j : c.joints) {
        t = t * j.origin;
        if (!j.driven)
            continue;
        for (std::size_t k = 0; k < m.joints.size(); ++k) {
            if (m.joints[k].name == j.name)
                t = t * Eigen::AngleAxisd(q[k], j.axis.normalized());
        }
    }
    return t.translation();
}

std::optional<std::string> links_from_chain(const UrdfChain &c, const std::string &what, ArmModel &m) {
    // At 0 rad brace's arms point straight up: the waist turns about +z, shoulder, elbow and wrist
    // pitch forward (towards +y) about -x, the roll about the hand's own (vertical) axis.
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    std::vector<std::pair<std::string, Eigen::Vector3d>> at; // each driven joint's position at 0 rad
    for (const auto &j : c.joints) {
        t = t * j.origin;
        const Eigen::Vector3d axis = t.linear() * j.axis.normalized();
        const bool waist_like = j.name == "waist" || j.name == "wrist_rotate";
        const Eigen::Vector3d want = waist_like ? Eigen::Vector3d(0, 0, 1) : Eigen::Vector3d(-1, 0, 0);
        if (j.driven && (axis - want).norm() > 1e-6 && j.name != m.gripper.joint) {
            char b[200];
            std::snprintf(b, sizeof b,
                          "joint '%s' turns about (%.3g, %.3g, %.3g) at 0 rad, brace's convention is (%g, %g, %g)",
                          j.name.c_str(), axis.x(), axis.y(), axis.z(), want.x(), want.y(), want.z());
            return what + ": " + b + " (0 rad straight up, positive pitching towards +y; see data/arm/reactor.urdf)";
        }
        if (j.driven)
            at.emplace_back(j.name, t.translation());
    }
    at.emplace_back(c.hand, t.translation());
    for (const auto &[name, p] : at) {
        if (std::hypot(p.x(), p.y()) > 1e-4)
            return what + ": at 0 rad the URDF's '" + name + "' is " + mm(std::hypot(p.x(), p.y())) +
                   " off the waist axis (brace's arms are 0 rad straight up); move the offset into the joint origins";
    }
    auto z = [&](const std::string &name) {
        for (const auto &[n, p] : at)
            if (n == name)
                return p.z();
        return std::nan("");
    };
    m.base_height = z("shoulder");
    m.upper_arm = z("elbow") - z("shoulder");
    m.forearm = z("wrist") - z("elbow");
    m.hand = z(c.hand) - z("wrist");
    return std::nullopt;
}

} // namespace brace::arm
