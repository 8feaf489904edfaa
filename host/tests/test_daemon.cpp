// braced's pure pieces: arm file parsing, plan checks (raw bytes and content), plan id ledger,
// one plan's flow control and completion, fault texts, status and arm state messages.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <unistd.h>

#include "brace/command_t.hpp"
#include "brace/daemon.hpp"

using namespace brace::daemon;

namespace {

const char *kArm = R"(
version: 1
name: test arm
joints:
  - {name: base, id: 1, center: 512, direction: 1, min: -2.0, max: 2.0,
     vmax: 3.0, amax: 10.0, jmax: 100.0}
  - {name: grip, id: 7, center: 500, direction: -1, min: -1.0, max: 1.0,
     vmax: 2.0, amax: 8.0, jmax: 50.0}
gripper: {joint: grip, closed_at: -1.5, opening_per_rad: 0.02}
control: {telemetry_hz: 50, estop: torque_off}
)";

brace::plan_t make_plan(int64_t id, int segments, int joints = 2) {
    brace::plan_t p;
    p.utime = 1;
    p.plan_id = id;
    p.name = "test";
    p.num_joints = joints;
    p.joint_names.assign(static_cast<size_t>(joints), "");
    p.num_segments = segments;
    for (int i = 0; i < segments; i++) {
        brace::segment_t s{};
        s.num_joints = static_cast<int8_t>(joints);
        for (int j = 0; j < joints; j++) {
            s.position[j] = 0.1f * static_cast<float>(i + 1);
        }
        s.min_duration = 0.5f;
        p.segments.push_back(s);
    }
    p.num_steps = 0;
    return p;
}

std::vector<uint8_t> encode(const brace::plan_t &p) {
    std::vector<uint8_t> buf(static_cast<size_t>(p.getEncodedSize()));
    p.encode(buf.data(), 0, static_cast<int>(buf.size()));
    return buf;
}

PlanLimits two_joints() {
    PlanLimits l;
    l.num_joints = 2;
    return l;
}

brace_link_ack_t ack(int32_t ref, int8_t code, int16_t queue_free) {
    brace_link_ack_t a;
    std::memset(&a, 0, sizeof(a));
    a.ref = ref;
    a.code = code;
    a.joint = -1;
    a.queue_free = queue_free;
    return a;
}

brace_controller_status_t status(int32_t last_done, int32_t segments_done, int depth, float p0, float p1) {
    brace_controller_status_t st;
    std::memset(&st, 0, sizeof(st));
    st.state = BRACE_CONTROLLER_STATUS_T_STATE_RUNNING;
    st.num_joints = 2;
    st.position[0] = p0;
    st.position[1] = p1;
    st.queue_capacity = 4;
    st.queue_depth = static_cast<int16_t>(depth);
    st.active_segment = -1;
    st.last_done_segment = last_done;
    st.segments_done = segments_done;
    return st;
}

} // namespace

// ---- arm file -------------------------------------------------------------------------------------

TEST(ArmFile, ParsesJointsGripperAndControllerRates) {
    auto arm = brace::arm::parse_arm_file(kArm, "arm.yaml");
    ASSERT_TRUE(arm) << arm.error;
    ASSERT_EQ(arm->joints.size(), 2u);
    EXPECT_EQ(arm->joints[1].name, "grip");
    EXPECT_EQ(arm->joints[1].id, 7);
    EXPECT_EQ(arm->joints[1].direction, -1);
    ASSERT_TRUE(arm->gripper);
    EXPECT_EQ(arm->gripper->joint, 1);
    EXPECT_EQ(arm->control.telemetry_hz, 50);
    EXPECT_EQ(arm->control.control_hz, 200);
    const brace_joint_config_t c = to_joint_config(*arm);
    EXPECT_EQ(c.num_joints, 2);
    EXPECT_EQ(c.servo_id[1], 7);
    EXPECT_EQ(c.center[1], 500);
    EXPECT_FLOAT_EQ(c.max_jerk[1], 50.0f);
    EXPECT_EQ(c.estop_mode, BRACE_JOINT_CONFIG_T_ESTOP_TORQUE_OFF);
}

TEST(ArmFile, MissingLimitIsNamedWithItsJoint) {
    const auto arm =
        brace::arm::parse_arm_file("joints:\n  - {id: 1, min: -1, max: 1, vmax: 1, amax: 1}\n", "arm.yaml");
    EXPECT_FALSE(arm);
    EXPECT_EQ(arm.error, "arm.yaml: joints[0].jmax is missing or not a number");
}

TEST(ArmFile, LimitsBeyondOneTurnOrFloatRangeAreRefused) {
    // -1e300 passed every check and became -inf in joint_config_t (noticed while fuzzing)
    const auto far =
        brace::arm::parse_arm_file("joints:\n  - {id: 1, min: -1e300, max: 1, vmax: 1, amax: 1, jmax: 1}\n", "a");
    EXPECT_FALSE(far);
    EXPECT_EQ(far.error, "a: joints[0].min must be within -6.2832..6.2832 rad (one turn)");
    const auto fast =
        brace::arm::parse_arm_file("joints:\n  - {id: 1, min: -1, max: 1, vmax: 1e39, amax: 1, jmax: 1}\n", "a");
    EXPECT_FALSE(fast);
    EXPECT_EQ(fast.error, "a: joints[0].vmax must be a positive number up to 1e+06");
}

TEST(ArmFile, TheBundledArmModelConfiguresTheController) {
    const auto arm = brace::arm::load_arm_file(std::string(BRACE_ROOT) + "/data/arm/pincher.yaml");
    ASSERT_TRUE(arm) << arm.error;
    ASSERT_EQ(arm->joints.size(), 5u);
    EXPECT_EQ(arm->joints[4].name, "gripper");
    EXPECT_EQ(arm->joints[1].id, 2);
    EXPECT_DOUBLE_EQ(arm->joints[1].max, 1.80);
    EXPECT_DOUBLE_EQ(arm->joints[1].vmax, 3.0);
    ASSERT_TRUE(arm->gripper);
    EXPECT_EQ(arm->gripper->joint, 4);
    const brace_joint_config_t c = to_joint_config(*arm);
    EXPECT_EQ(c.control_hz, 200);
    EXPECT_EQ(c.watchdog_ms, 200);
    EXPECT_EQ(c.status_return_level, 1);
}

TEST(ArmFile, DuplicateServoIdIsRefused) {
    const std::string j = "{id: 3, min: -1, max: 1, vmax: 1, amax: 1, jmax: 1}";
    const auto arm = brace::arm::parse_arm_file("joints:\n  - " + j + "\n  - " + j + "\n", "a");
    EXPECT_FALSE(arm);
    EXPECT_NE(arm.error.find("joints[1].id 3 is used twice"), std::string::npos) << arm.error;
}

TEST(ArmFile, InvertedLimitsAndBadYamlAreRefused) {
    const auto inverted =
        brace::arm::parse_arm_file("joints:\n  - {id: 1, min: 1, max: -1, vmax: 1, amax: 1, jmax: 1}\n", "a");
    EXPECT_FALSE(inverted);
    EXPECT_EQ(inverted.error, "a: joints[0].min must be below max");
    const auto yaml = brace::arm::parse_arm_file("joints: [", "a");
    EXPECT_FALSE(yaml);
    EXPECT_EQ(yaml.error.rfind("a: not valid YAML", 0), 0u) << yaml.error;
    EXPECT_FALSE(brace::arm::parse_arm_file("joints: []\n", "a"));
}

// ---- plan checks ----------------------------------------------------------------------------------

TEST(PlanCheck, WellFormedPlanPassesBothChecks) {
    const brace::plan_t p = make_plan(5, 3);
    const auto bytes = encode(p);
    EXPECT_FALSE(precheck_plan_bytes(bytes.data(), bytes.size()));
    EXPECT_FALSE(validate_plan(p, two_joints()));
}

TEST(PlanCheck, JunkAndOtherTypesAreRefusedBeforeDecoding) {
    const uint8_t junk[] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
    EXPECT_EQ(*precheck_plan_bytes(junk, sizeof(junk)), "not a brace.plan_t (fingerprint mismatch)");
    std::vector<uint8_t> huge(kMaxPlanBytes + 1, 0);
    EXPECT_NE(precheck_plan_bytes(huge.data(), huge.size())->find("exceeds"), std::string::npos);
}

// A plan_t of another schema version (a field added or changed gives LCM another fingerprint) and a
// message of another type published on BRACE_PLAN are refused by the fingerprint, before any decoding.
TEST(PlanCheck, PlanOfAnotherSchemaVersionOrTypeIsRefusedByItsFingerprint) {
    auto other_version = encode(make_plan(5, 2));
    other_version[7] ^= 0x01; // the fingerprint is the first 8 bytes (big-endian)
    EXPECT_EQ(*precheck_plan_bytes(other_version.data(), other_version.size()),
              "not a brace.plan_t (fingerprint mismatch)");
    brace::command_t cmd{};
    cmd.utime = 1;
    std::vector<uint8_t> other_type(static_cast<size_t>(cmd.getEncodedSize()));
    ASSERT_EQ(cmd.encode(other_type.data(), 0, static_cast<int>(other_type.size())),
              static_cast<int>(other_type.size()));
    EXPECT_EQ(*precheck_plan_bytes(other_type.data(), other_type.size()), "not a brace.plan_t (fingerprint mismatch)");
}

TEST(PlanCheck, AbsurdSegmentCountInASmallMessageIsRefused) {
    brace::plan_t p = make_plan(5, 1);
    auto bytes = encode(p);
    // num_segments follows fingerprint 8, utime 8, plan_id 8, name (4 + 5), num_joints 4, 2 names (4 + 1 each)
    const size_t at = 8 + 8 + 8 + 4 + 5 + 4 + 2 * 5;
    ASSERT_EQ(bytes[at + 3], 1);
    bytes[at] = 0x7F;
    bytes[at + 3] = 0xFF;
    EXPECT_NE(precheck_plan_bytes(bytes.data(), bytes.size())->find("absurd num_segments"), std::string::npos);
}

TEST(PlanCheck, TruncatedPlanIsRefused) {
    const auto bytes = encode(make_plan(5, 3));
    EXPECT_TRUE(precheck_plan_bytes(bytes.data(), bytes.size() - 20));
}

TEST(PlanCheck, WrongJointCountNonFiniteTargetAndSegmentBoundsAreRefused) {
    EXPECT_EQ(*validate_plan(make_plan(1, 2, 3), two_joints()), "plan has 3 joints, the arm has 2");
    brace::plan_t p = make_plan(1, 2);
    p.segments[1].position[0] = std::numeric_limits<float>::quiet_NaN();
    EXPECT_EQ(*validate_plan(p, two_joints()), "segment 1 joint 0: position is not finite");
    p = make_plan(1, 2);
    p.segments[0].max_velocity[1] = -1.0f;
    EXPECT_NE(validate_plan(p, two_joints())->find("limits must be finite"), std::string::npos);
    p = make_plan(1, 2);
    p.segments[0].min_duration = 1e6f;
    EXPECT_NE(validate_plan(p, two_joints())->find("min_duration"), std::string::npos);
    EXPECT_NE(validate_plan(make_plan(1, 0), two_joints())->find("0 segments"), std::string::npos);
}

TEST(PlanCheck, TargetOutsideTheArmFileLimitsNamesTheJoint) {
    PlanLimits l = two_joints();
    l.min_position = {-0.15, -1.0};
    l.max_position = {0.15, 1.0};
    const auto why = validate_plan(make_plan(1, 2), l); // segment 1 goes to 0.2
    ASSERT_TRUE(why);
    EXPECT_EQ(why->rfind("segment 1 joint 0: target 0.2", 0), 0u) << *why;
}

TEST(PlanCheck, JointNamesMustMatchTheArm) {
    PlanLimits l = two_joints();
    l.joint_names = {"base", "grip"};
    brace::plan_t p = make_plan(1, 1);
    p.joint_names = {"base", "elbow"};
    EXPECT_EQ(*validate_plan(p, l), "joint 1 is 'elbow' in the plan, 'grip' on the arm");
}

// ---- plan ids -------------------------------------------------------------------------------------

TEST(PlanLedger, RepeatedIdIsSeenAndOldestIsForgottenBeyondCapacity) {
    PlanLedger ledger(2);
    EXPECT_FALSE(ledger.seen(10));
    ledger.record(10);
    ledger.record(10);
    EXPECT_TRUE(ledger.seen(10));
    ledger.record(11);
    ledger.record(12);
    EXPECT_FALSE(ledger.seen(10));
    EXPECT_TRUE(ledger.seen(11));
    EXPECT_TRUE(ledger.seen(12));
    EXPECT_EQ(ledger.size(), 2u);
}

// A fresh ledger path in a temporary folder of its own (removed at the end of the test).
struct LedgerDir {
    std::filesystem::path dir;
    LedgerDir() {
        dir =
            std::filesystem::temp_directory_path() / ("brace-ledger-" + std::to_string(::getpid()) + "-" +
                                                      ::testing::UnitTest::GetInstance()->current_test_info()->name());
        std::filesystem::remove_all(dir);
        std::filesystem::create_directories(dir);
    }
    ~LedgerDir() { std::filesystem::remove_all(dir); }
    std::string path() const { return (dir / "plan_ledger").string(); }
    std::string text() const {
        std::ifstream in(path());
        std::stringstream ss;
        ss << in.rdbuf();
        return ss.str();
    }
    void write(const std::string &t) const { std::ofstream(path()) << t; }
};

TEST(PlanLedger, FileLedgerRemembersIdsAcrossARestart) {
    LedgerDir d;
    std::string err;
    {
        PlanLedger ledger;
        ASSERT_TRUE(ledger.open(d.path(), &err)) << err;
        EXPECT_EQ(d.text(), "brace plan ledger v1\n");
        ASSERT_TRUE(ledger.record(41, &err)) << err;
        ASSERT_TRUE(ledger.record(-7, &err)) << err;
    }
    EXPECT_EQ(d.text(), "brace plan ledger v1\n41\n-7\n");
    PlanLedger again;
    ASSERT_TRUE(again.open(d.path(), &err)) << err;
    EXPECT_TRUE(again.seen(41));
    EXPECT_TRUE(again.seen(-7));
    EXPECT_FALSE(again.seen(42));
}

TEST(PlanLedger, TornLastLineIsDroppedAndTheFileRepaired) {
    LedgerDir d;
    d.write("brace plan ledger v1\n5\n12"); // power lost in the middle of appending an id
    PlanLedger ledger;
    std::string err;
    ASSERT_TRUE(ledger.open(d.path(), &err)) << err;
    EXPECT_TRUE(ledger.seen(5));
    EXPECT_FALSE(ledger.seen(12)); // its plan was never acknowledged as accepted
    EXPECT_EQ(d.text(), "brace plan ledger v1\n5\n");
    ASSERT_TRUE(ledger.record(6, &err)) << err;
    EXPECT_EQ(d.text(), "brace plan ledger v1\n5\n6\n");
}

TEST(PlanLedger, CorruptLineOrHeaderIsRefusedNamingTheFileAndLine) {
    LedgerDir d;
    std::string err;
    d.write("brace plan ledger v1\n5\nxyz\n6\n");
    PlanLedger a;
    EXPECT_FALSE(a.open(d.path(), &err));
    EXPECT_NE(err.find("line 3 'xyz' is not a plan id"), std::string::npos) << err;
    EXPECT_NE(err.find(d.path()), std::string::npos) << err;
    d.write("something else\n1\n");
    PlanLedger b;
    EXPECT_FALSE(b.open(d.path(), &err));
    EXPECT_NE(err.find("does not start with 'brace plan ledger v1'"), std::string::npos) << err;
    EXPECT_EQ(d.text(), "something else\n1\n"); // a refused file is left as it was
}

TEST(PlanLedger, FileIsCompactedToTheNewestIdsBeyondTwiceTheCapacity) {
    LedgerDir d;
    PlanLedger ledger(3);
    std::string err;
    ASSERT_TRUE(ledger.open(d.path(), &err)) << err;
    for (int64_t id = 1; id <= 7; ++id)
        ASSERT_TRUE(ledger.record(id, &err)) << err;
    EXPECT_EQ(d.text(), "brace plan ledger v1\n5\n6\n7\n"); // 7 lines > 2 x 3: rewritten
    PlanLedger again(3);
    ASSERT_TRUE(again.open(d.path(), &err)) << err;
    EXPECT_FALSE(again.seen(4));
    EXPECT_TRUE(again.seen(5) && again.seen(7));
}

TEST(PlanLedger, UnwritableLedgerFailsTheRecordSoThePlanIsNotAccepted) {
    LedgerDir d;
    PlanLedger ledger;
    std::string err;
    ASSERT_TRUE(ledger.open(d.path(), &err)) << err;
    std::filesystem::remove(d.path());
    std::filesystem::create_directory(d.path()); // the ledger's path is now a folder: appends fail
    EXPECT_FALSE(ledger.record(9, &err));
    EXPECT_NE(err.find("cannot append to the plan ledger"), std::string::npos) << err;
    EXPECT_FALSE(ledger.seen(9));
}

// ---- one plan -------------------------------------------------------------------------------------

TEST(PlanRun, SegmentsGetConsecutiveControllerIdsAndThePlansLow31Bits) {
    brace::plan_t p = make_plan((int64_t(1) << 40) | 0x7FFFFFFF, 3);
    PlanRun run(p, 17, 8, 0);
    std::vector<int32_t> ids;
    while (auto s = run.next_segment()) {
        EXPECT_EQ(s->plan_id, 0x7FFFFFFF);
        ids.push_back(s->segment_id);
        if (s->segment_id == 17) {
            run.on_segment_ack(ack(17, BRACE_LINK_ACK_T_OK, 7)); // the first goes alone
        }
    }
    EXPECT_EQ(ids, (std::vector<int32_t>{17, 18, 19}));
}

TEST(PlanRun, WaypointMotionFieldsReachTheController) {
    brace::plan_t p = make_plan(1, 3);
    for (int i = 0; i < 3; i++) {
        p.segments[static_cast<size_t>(i)].waypoint = static_cast<int16_t>(i);
        p.segments[static_cast<size_t>(i)].blend_tolerance = i < 2 ? 0.02f : 0.0f;
    }
    p.segments[0].start_position[1] = 0.25f;
    PlanRun run(p, 5, 8, 0);
    std::vector<brace_segment_t> sent;
    while (auto s = run.next_segment()) {
        sent.push_back(*s);
        if (s->segment_id == 5) {
            run.on_segment_ack(ack(5, BRACE_LINK_ACK_T_OK, 7));
        }
    }
    ASSERT_EQ(sent.size(), 3u);
    for (int i = 0; i < 3; i++) {
        EXPECT_EQ(sent[static_cast<size_t>(i)].waypoint, i);
        EXPECT_FLOAT_EQ(sent[static_cast<size_t>(i)].blend_tolerance, i < 2 ? 0.02f : 0.0f);
    }
    EXPECT_FLOAT_EQ(sent[0].start_position[1], 0.25f);
}

TEST(PlanRun, NeverMoreInFlightThanTheLastQueueFree) {
    PlanRun run(make_plan(1, 6), 1, 3, 0);
    ASSERT_TRUE(run.next_segment());
    EXPECT_FALSE(run.next_segment()); // the first goes alone
    run.on_segment_ack(ack(1, BRACE_LINK_ACK_T_OK, 2));
    ASSERT_TRUE(run.next_segment());
    ASSERT_TRUE(run.next_segment());
    EXPECT_FALSE(run.next_segment()); // 2 free, 2 in flight
    run.on_segment_ack(ack(2, BRACE_LINK_ACK_T_OK, 1));
    EXPECT_EQ(run.credit(), 0); // 1 free after seg 2, seg 3 still in flight
    EXPECT_FALSE(run.next_segment());
    run.on_segment_ack(ack(3, BRACE_LINK_ACK_T_OK, 0));
    EXPECT_FALSE(run.next_segment());
    EXPECT_TRUE(run.wants_start());           // queue full: start while the rest waits
    run.on_status(status(-1, 0, 3, 0, 0), 0); // one slot of 4 freed
    auto s = run.next_segment();
    ASSERT_TRUE(s);
    EXPECT_EQ(s->segment_id, 4);
    EXPECT_FALSE(run.next_segment());
}

TEST(PlanRun, QueueFullIsResentLaterInOrder) {
    PlanRun run(make_plan(1, 3), 1, 3, 0);
    ASSERT_TRUE(run.next_segment());
    run.on_segment_ack(ack(1, BRACE_LINK_ACK_T_OK, 2));
    for (int i = 0; i < 2; i++) {
        ASSERT_TRUE(run.next_segment());
    }
    run.on_segment_ack(ack(2, BRACE_LINK_ACK_T_QUEUE_FULL, 0));
    run.on_segment_ack(ack(3, BRACE_LINK_ACK_T_BAD_MESSAGE, 0)); // out of sequence behind 2
    EXPECT_EQ(run.phase(), PlanRun::Phase::queueing);
    EXPECT_FALSE(run.next_segment()); // no room yet
    run.on_status(status(-1, 0, 0, 0, 0), 0);
    auto s = run.next_segment();
    ASSERT_TRUE(s);
    EXPECT_EQ(s->segment_id, 2);
    EXPECT_EQ(run.next_segment()->segment_id, 3);
    run.on_segment_ack(ack(2, BRACE_LINK_ACK_T_OK, 3));
    run.on_segment_ack(ack(3, BRACE_LINK_ACK_T_OK, 2));
    EXPECT_TRUE(run.all_accepted());
}

// After STOP the controller takes any id as a sequence start: a second segment overtaking a damaged
// first would start it there, and the first, resent, would be a DUPLICATE that never runs.
TEST(PlanRun, FirstSegmentGoesAloneUntilTheControllerQueuedItAlsoWhenItArrivedDamaged) {
    PlanRun run(make_plan(1, 3), 1, 8, 0);
    EXPECT_EQ(run.next_segment()->segment_id, 1);
    EXPECT_FALSE(run.next_segment());
    run.on_segment_damaged(1, ack(0, BRACE_LINK_ACK_T_BAD_MESSAGE, 8));
    EXPECT_EQ(run.next_segment()->segment_id, 1); // again, still alone
    EXPECT_FALSE(run.next_segment());
    run.on_segment_ack(ack(1, BRACE_LINK_ACK_T_OK, 7));
    EXPECT_EQ(run.next_segment()->segment_id, 2);
    EXPECT_EQ(run.next_segment()->segment_id, 3);
}

TEST(PlanRun, DamagedSegmentIsSentAgainInOrderAndFailsThePlanOnlyAfterTwoResends) {
    PlanRun run(make_plan(1, 3), 1, 3, 0);
    ASSERT_TRUE(run.next_segment());
    run.on_segment_ack(ack(1, BRACE_LINK_ACK_T_OK, 2));
    for (int i = 0; i < 2; i++) {
        ASSERT_TRUE(run.next_segment());
    }
    run.on_segment_damaged(2, ack(0, BRACE_LINK_ACK_T_BAD_MESSAGE, 2)); // segment 2 broke on the line
    run.on_segment_ack(ack(3, BRACE_LINK_ACK_T_BAD_MESSAGE, 2));        // 3: out of sequence behind it
    EXPECT_EQ(run.phase(), PlanRun::Phase::queueing);
    EXPECT_EQ(run.next_segment()->segment_id, 2); // room: resent at once, in order
    EXPECT_EQ(run.next_segment()->segment_id, 3);
    run.on_segment_damaged(2, ack(0, BRACE_LINK_ACK_T_BAD_MESSAGE, 2)); // second damage: resent again
    run.on_segment_ack(ack(3, BRACE_LINK_ACK_T_BAD_MESSAGE, 2));
    EXPECT_EQ(run.next_segment()->segment_id, 2);
    run.on_segment_damaged(2, ack(0, BRACE_LINK_ACK_T_BAD_MESSAGE, 2)); // third: the line is too bad
    EXPECT_EQ(run.phase(), PlanRun::Phase::failed);
    EXPECT_EQ(run.reason(), "segment 2 of 3 arrived damaged 3 times (BAD_MESSAGE); check the serial line");
}

TEST(PlanRun, JointLimitRefusalFailsThePlanNamingTheJoint) {
    PlanRun run(make_plan(1, 2), 1, 4, 0);
    run.next_segment();
    brace_link_ack_t a = ack(1, BRACE_LINK_ACK_T_JOINT_LIMIT, 4);
    a.joint = 1;
    a.value = 3.0f;
    run.on_segment_ack(a);
    EXPECT_EQ(run.phase(), PlanRun::Phase::failed);
    EXPECT_EQ(run.reason(), "controller refused segment 1 of 2: JOINT_LIMIT (joint 1, value 3)");
}

TEST(PlanRun, DoneOnlyWhenTheLastSegmentIsDoneAndJointsAreWithinTolerance) {
    PlanRun run(make_plan(1, 2), 5, 4, 10); // targets 0.1 then 0.2
    run.next_segment();
    run.next_segment();
    run.on_segment_ack(ack(5, BRACE_LINK_ACK_T_OK, 3));
    run.on_segment_ack(ack(6, BRACE_LINK_ACK_T_OK, 2));
    run.on_status(status(4, 10, 2, 0, 0), 0); // an older segment: nothing of ours done
    EXPECT_EQ(run.segments_done(), 0);
    run.on_status(status(5, 11, 1, 0.1f, 0.1f), 1000);
    EXPECT_EQ(run.segments_done(), 1);
    EXPECT_FLOAT_EQ(run.progress(), 0.5f);
    run.on_status(status(6, 12, 0, 0.15f, 0.2f), 2000); // last done, joint 0 still 0.05 away
    EXPECT_EQ(run.phase(), PlanRun::Phase::queueing);
    run.on_status(status(6, 12, 0, 0.199f, 0.2f), 3000);
    EXPECT_EQ(run.phase(), PlanRun::Phase::done);
    EXPECT_FLOAT_EQ(run.progress(), 1.0f);
}

TEST(PlanRun, JointsThatNeverSettleFailThePlanAfterTheSettleTimeout) {
    PlanRun run(make_plan(1, 1), 1, 4, 0);
    run.next_segment();
    run.on_segment_ack(ack(1, BRACE_LINK_ACK_T_OK, 3));
    run.on_status(status(1, 1, 0, 0.0f, 0.1f), 1000);
    run.on_status(status(1, 1, 0, 0.0f, 0.1f), 1000 + kSettleTimeoutUs + 1);
    EXPECT_EQ(run.phase(), PlanRun::Phase::failed);
    EXPECT_NE(run.reason().find("joint 0 is 0.1"), std::string::npos) << run.reason();
}

TEST(PlanRun, StallsOnlyAfterTenSecondsWithoutAChangeAndNeverWhilePaused) {
    constexpr uint64_t s = 1000000;
    PlanRun run(make_plan(1, 2), 1, 4, 0);
    ASSERT_TRUE(run.take_changed(0)); // acceptance is the first change
    EXPECT_FALSE(run.take_changed(1 * s));
    EXPECT_FALSE(run.stalled(PlanRun::kPlanStallUs, false));
    EXPECT_TRUE(run.stalled(PlanRun::kPlanStallUs + 1, false));
    run.next_segment();
    run.on_segment_ack(ack(1, BRACE_LINK_ACK_T_OK, 3)); // progress: the count starts again
    ASSERT_TRUE(run.take_changed(11 * s));
    EXPECT_FALSE(run.stalled(20 * s, false));
    EXPECT_TRUE(run.stalled(22 * s, false));
    EXPECT_FALSE(run.stalled(30 * s, true)); // paused for as long as the operator likes
    EXPECT_FALSE(run.stalled(39 * s, false));
    EXPECT_TRUE(run.stalled(41 * s, false));
}

TEST(PlanRun, SegmentRunTwiceIsDetectedFromSegmentsDone) {
    PlanRun run(make_plan(1, 2), 1, 4, 0);
    run.next_segment();
    run.on_segment_ack(ack(1, BRACE_LINK_ACK_T_OK, 3));
    run.on_status(status(1, 2, 0, 0.1f, 0.1f), 0); // 2 completions, but only our first is done
    EXPECT_EQ(run.phase(), PlanRun::Phase::failed);
    EXPECT_NE(run.reason().find("segment count mismatch"), std::string::npos);
}

// ---- texts and messages ---------------------------------------------------------------------------

TEST(FaultText, ServoAlarmNamesTheServoTheJointTheErrorAndTheFix) {
    const std::string m =
        describe_fault(BRACE_CONTROLLER_STATUS_T_FAULT_SERVO_ALARM, 2, 3, 0x20, 0, {"base", "shoulder", "elbow"});
    EXPECT_EQ(m, "servo alarm on servo 3 (joint 2 'elbow'): overload; remove the obstruction or reduce the load; "
                 "then send BRACE_COMMAND CLEAR_FAULTS");
    EXPECT_EQ(m.find('\n'), std::string::npos);
}

TEST(FaultText, PairFaultsNameTheJointAndBothServos) {
    const std::vector<std::string> names = {"waist", "shoulder"};
    const std::string m = describe_fault(BRACE_CONTROLLER_STATUS_T_FAULT_PAIR_MISMATCH, 1, 3, 0, 204, names, 2);
    EXPECT_EQ(m.rfind("paired servos disagree on servo 3 (joint 1 'shoulder', paired with servo 2): 204 mrad apart", 0),
              0u)
        << m;
    EXPECT_NE(m.find("CLEAR_FAULTS"), std::string::npos);
    EXPECT_NE(describe_fault(BRACE_CONTROLLER_STATUS_T_FAULT_SERVO_MISSING, 1, 3, 0, 0, names, 2)
                  .find("servo missing on servo 3 (joint 1 'shoulder', paired with servo 2)"),
              std::string::npos);
}

TEST(Messages, PairedJointsReachTheJointConfiguration) {
    auto arm = brace::arm::parse_arm_file("joints:\n"
                                          "  - {id: 1, min: -1, max: 1, vmax: 1, amax: 1, jmax: 1}\n"
                                          "  - {id: 2, min: -1, max: 1, vmax: 1, amax: 1, jmax: 1,"
                                          " pair: {id: 3, center: 511}}\n"
                                          "control: {pair_tolerance: 0.08}\n",
                                          "arm.yaml");
    ASSERT_TRUE(arm) << arm.error;
    const brace_joint_config_t c = to_joint_config(*arm);
    EXPECT_EQ(c.pair_direction[0], 0);
    EXPECT_EQ(c.pair_id[1], 3);
    EXPECT_EQ(c.pair_center[1], 511);
    EXPECT_EQ(c.pair_direction[1], -1);
    EXPECT_FLOAT_EQ(c.pair_tolerance, 0.08f);
}

TEST(FaultText, WatchdogStatesTheTimeoutAndEstopSaysHowToClear) {
    EXPECT_NE(describe_fault(BRACE_CONTROLLER_STATUS_T_FAULT_WATCHDOG, -1, 0, 0, 200, {}).find("for 200 ms"),
              std::string::npos);
    EXPECT_EQ(describe_fault(BRACE_CONTROLLER_STATUS_T_FAULT_ESTOP, -1, 0, 0, 0, {}),
              "emergency stop: the arm holds still; when it is safe then send BRACE_COMMAND CLEAR_FAULTS");
    EXPECT_EQ(servo_error_names(0x24), "overheating,overload");
    EXPECT_EQ(ack_code_name(BRACE_LINK_ACK_T_QUEUE_FULL), "QUEUE_FULL");
}

TEST(Messages, ArmStateCarriesTelemetryNamesAndGripperOpening) {
    auto arm = brace::arm::parse_arm_file(kArm, "arm.yaml");
    ASSERT_TRUE(arm) << arm.error;
    brace_controller_status_t st = status(-1, 0, 0, 0.5f, 1.0f);
    st.velocity[1] = 0.25f;
    st.faults = BRACE_CONTROLLER_STATUS_T_FAULT_ESTOP;
    st.torque_on = 1;
    const auto names = joint_names_for(arm.value, 2);
    const brace::arm_state_t a = make_arm_state(&st, names, arm->gripper, true, 7);
    EXPECT_TRUE(a.torque_on); // brace calib capture refuses readings while the servos hold
    EXPECT_EQ(a.joint_names, (std::vector<std::string>{"base", "grip"}));
    EXPECT_DOUBLE_EQ(a.position[0], 0.5);
    EXPECT_DOUBLE_EQ(a.velocity[1], 0.25);
    EXPECT_NEAR(a.gripper_opening, 0.03 + 0.02 * 1.0, 1e-9);
    EXPECT_EQ(a.faults, BRACE_CONTROLLER_STATUS_T_FAULT_ESTOP);
    EXPECT_TRUE(a.link_up);
    EXPECT_EQ(joint_names_for(std::nullopt, 3), (std::vector<std::string>{"j0", "j1", "j2"}));
    const brace::arm_state_t none = make_arm_state(nullptr, {"j0"}, std::nullopt, false, 1);
    EXPECT_FALSE(none.link_up);
    EXPECT_FALSE(none.torque_on);
    EXPECT_EQ(none.controller_state, BRACE_CONTROLLER_STATUS_T_STATE_BOOT);
}
