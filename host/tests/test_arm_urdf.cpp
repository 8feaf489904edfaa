// Arms described by a URDF: the shipped URDFs against the arm files, and bad URDFs refused by name.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <unistd.h>

#include "brace/arm.hpp"
#include "brace/arm_urdf.hpp"

using namespace brace::arm;

namespace {

const std::string kRoot = BRACE_ROOT;

std::string read(const std::string &path) {
    std::ifstream f(path);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

std::vector<std::string> driven(const ArmModel &m) {
    std::vector<std::string> names;
    for (const auto &j : m.joints) {
        if (j.name != m.gripper.joint)
            names.push_back(j.name);
    }
    return names;
}

// A folder for the edited URDFs of one test, removed with everything in it when the test ends.
struct ScratchDir {
    std::filesystem::path dir = std::filesystem::temp_directory_path() / ("brace-urdf-" + std::to_string(::getpid()));
    ScratchDir() { std::filesystem::create_directories(dir); }
    ~ScratchDir() { std::filesystem::remove_all(dir); }
};

// The reactor's URDF with one edit, and the servo map pointing at it, in scratch/tag.
std::string edited_reactor(const ScratchDir &scratch, const std::string &from, const std::string &to,
                           const std::string &tag) {
    namespace fs = std::filesystem;
    const fs::path dir = scratch.dir / tag;
    fs::create_directories(dir);
    std::string urdf = read(kRoot + "/data/arm/urdf/reactor.urdf");
    const auto at = urdf.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos)
        urdf.replace(at, from.size(), to);
    std::ofstream(dir / "reactor.urdf") << urdf;
    std::ofstream(dir / "reactor.yaml") << read(kRoot + "/data/arm/urdf/reactor.yaml");
    return (dir / "reactor.yaml").string();
}

} // namespace

TEST(UrdfArm, shipped_urdfs_give_the_arm_files_links_and_forward_kinematics_at_random_angles) {
    for (const std::string arm : {"reactor", "pincher"}) {
        const auto file = load_arm_model(kRoot + "/data/arm/" + arm + ".yaml");
        const auto urdf = load_arm_model(kRoot + "/data/arm/urdf/" + arm + ".yaml");
        ASSERT_TRUE(file) << file.error;
        ASSERT_TRUE(urdf) << urdf.error;
        EXPECT_NEAR(urdf->base_height, file->base_height, 1e-12) << arm;
        EXPECT_NEAR(urdf->upper_arm, file->upper_arm, 1e-12) << arm;
        EXPECT_NEAR(urdf->forearm, file->forearm, 1e-12) << arm;
        EXPECT_NEAR(urdf->hand, file->hand, 1e-12) << arm;
        ASSERT_EQ(urdf->joints.size(), file->joints.size());
        const auto chain = load_urdf_chain(kRoot + "/data/arm/urdf/" + arm + ".urdf", "fingertip", driven(*urdf));
        ASSERT_TRUE(chain) << chain.error;
        std::mt19937 rng(17);
        double worst = 0;
        for (int k = 0; k < 500; ++k) {
            JointVector q;
            for (const auto &j : file->joints)
                q.push_back(std::uniform_real_distribution<double>(j.min, j.max)(rng));
            worst = std::max(worst, (chain_fk(*chain, *urdf, q) - fk(*file, q)).norm());
        }
        EXPECT_LT(worst, 1e-12) << arm << ": the URDF's chain and the arm file disagree by " << worst << " m";
    }
}

TEST(UrdfArm, bad_urdfs_are_refused_naming_the_joint_and_the_fix) {
    struct Case {
        std::string from, to, says;
    };
    const std::vector<Case> cases{
        {"<joint name=\"elbow\"", "<joint name=\"elbow_joint\"",
         "has no joint 'elbow' (the arm file maps it to a servo); name the URDF's joints as the arm file does"},
        {"<joint name=\"shoulder\" type=\"revolute\">", "<joint name=\"shoulder\" type=\"prismatic\">",
         "joint 'shoulder' is prismatic (an AX-12 turns: make it revolute or continuous)"},
        {"<parent link=\"hand_link\"/>\n    <child link=\"fingertip\"/>",
         "<parent link=\"forearm_link\"/>\n    <child link=\"fingertip\"/>",
         "joint 'wrist' is not on the chain to the hand 'fingertip' (base_link > waist > shoulder > elbow > "
         "fingertip_joint); the hand link must come after every arm joint"},
        {"<joint name=\"fingertip_joint\" type=\"fixed\">", "<joint name=\"fingertip_joint\" type=\"continuous\">",
         "joint 'fingertip_joint' on the chain to the hand is continuous but the arm file drives no servo with it"},
        {"<origin xyz=\"0 0 0.0265\" rpy=\"0 0 0\"/>\n    <axis xyz=\"-1 0 0\"/>",
         "<origin xyz=\"0 0 0.0265\" rpy=\"0 0 0\"/>\n    <axis xyz=\"0 1 0\"/>",
         "joint 'shoulder' turns about (0, 1, 0) at 0 rad, brace's convention is (-1, 0, 0)"},
        {"<origin xyz=\"0 0 0.1495\"", "<origin xyz=\"0 0.0385 0.1445\"",
         "at 0 rad the URDF's 'elbow' is 38.5 mm off the waist axis"},
        {"<robot name=", "<robt name=", "not a valid URDF"},
    };
    const ScratchDir scratch;
    int n = 0;
    for (const auto &c : cases) {
        const auto m = load_arm_model(edited_reactor(scratch, c.from, c.to, std::to_string(n++)));
        ASSERT_FALSE(m) << c.says;
        EXPECT_NE(m.error.find(c.says), std::string::npos) << m.error;
    }
    const auto no_hand = load_urdf_chain(kRoot + "/data/arm/urdf/reactor.urdf", "gripper_tip", {"waist"});
    ASSERT_FALSE(no_hand);
    EXPECT_NE(no_hand.error.find("has no link 'gripper_tip' (the arm file's hand_link)"), std::string::npos);
}
