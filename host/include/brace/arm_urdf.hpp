// An arm described by a URDF, the way ROS users describe theirs: the kinematic chain read with
// urdfdom, the arm file then only mapping its joints to AX-12 IDs, centres, directions and limits
// (`urdf: FILE` relative to the arm file's folder and `hand_link: LINK` in place of `links`).
// load_arm_model reads such a file; the chain must follow brace's convention (brace/arm.hpp: 0 rad
// straight up, the waist about +z, the pitch joints about -x, the roll about the hand's axis).
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "brace/arm.hpp"

namespace brace::arm {

// The joints on the path from the root link to the hand link, each fixed or driven (revolute or
// continuous, named as the arm file's joints).
struct UrdfJoint {
    std::string name;
    bool driven = false;
    Eigen::Isometry3d origin = Eigen::Isometry3d::Identity(); // in its parent link's frame
    Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
};
struct UrdfChain {
    std::string root, hand;
    std::vector<UrdfJoint> joints; // root to hand
};

// Errors name the file and the fix: not a URDF, no such hand link, a driven joint missing, of another
// type or off the chain to the hand, a revolute joint on the chain that no servo drives.
Expected<UrdfChain> load_urdf_chain(const std::string &path, const std::string &hand_link,
                                    const std::vector<std::string> &driven);

// The hand link's origin (m, root frame) at joint angles q of the model's joints (matched by name).
Eigen::Vector3d chain_fk(const UrdfChain &c, const ArmModel &m, const JointVector &q);

// As parse_arm_model, with a URDF named relative to `folder`.
Expected<ArmModel> parse_arm_model_in(const std::string &yaml_text, const std::string &what, const std::string &folder);

} // namespace brace::arm
