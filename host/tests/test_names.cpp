// The names braced prints come from their one definition: the generated tables of
// protocol/build/c/brace_names.h (protocol/gen_names.py over the .lcm files) and the AX-12 error bits
// of firmware/core/ax12_table.h; a value a definition does not have prints its number.
#include <gtest/gtest.h>

#include <iterator>
#include <set>
#include <string>

#include "ax12_table.h"
#include "brace/command_t.hpp"
#include "brace/controller_status_t.hpp"
#include "brace/daemon.hpp"
#include "brace/link_ack_t.hpp"
#include "brace_names.h"

using namespace brace::daemon;

namespace {

// Every row of a generated table is found by its lookup, and no two rows share a name or a value.
template <size_t N>
void expect_table_consistent(const brace_const_name (&table)[N], const char *(*lookup)(int64_t)) {
    std::set<std::string> names;
    std::set<int64_t> values;
    for (const brace_const_name &row : table) {
        ASSERT_NE(row.name, nullptr);
        EXPECT_STREQ(lookup(row.value), row.name);
        names.insert(row.name);
        values.insert(row.value);
    }
    EXPECT_EQ(names.size(), N);
    EXPECT_EQ(values.size(), N);
}

} // namespace

TEST(Names, EveryGeneratedTableFindsEachOfItsConstants) {
    expect_table_consistent(brace_command_t_names, brace_command_t_name);
    expect_table_consistent(brace_link_ack_t_names, brace_link_ack_t_name);
    expect_table_consistent(brace_controller_status_t_state_names, brace_controller_status_t_state_name);
    expect_table_consistent(brace_controller_status_t_fault_names, brace_controller_status_t_fault_name);
    expect_table_consistent(brace_plan_status_t_names, brace_plan_status_t_name);
    expect_table_consistent(brace_hello_t_role_names, brace_hello_t_role_name);
    expect_table_consistent(brace_joint_config_t_estop_names, brace_joint_config_t_estop_name);
}

TEST(Names, TablesHoldTheLcmConstantsUnderTheirOwnNames) {
    EXPECT_STREQ(brace_command_t_name(brace::command_t::CLEAR_FAULTS), "CLEAR_FAULTS");
    EXPECT_STREQ(brace_command_t_name(brace::command_t::KEEPALIVE), "KEEPALIVE");
    EXPECT_STREQ(brace_link_ack_t_name(brace::link_ack_t::DUPLICATE), "DUPLICATE");
    EXPECT_STREQ(brace_controller_status_t_state_name(brace::controller_status_t::STATE_ESTOP), "ESTOP");
    EXPECT_STREQ(brace_controller_status_t_fault_name(brace::controller_status_t::FAULT_TICK_OVERRUN), "TICK_OVERRUN");
    EXPECT_EQ(BRACE_COMMAND_T_NAME_COUNT, static_cast<unsigned>(brace::command_t::KEEPALIVE) + 1u);
    EXPECT_STREQ(brace_link_ack_t_name(brace::link_ack_t::BAD_WAYPOINT), "BAD_WAYPOINT");
    EXPECT_EQ(BRACE_LINK_ACK_T_NAME_COUNT, static_cast<unsigned>(brace::link_ack_t::BAD_WAYPOINT) + 1u);
}

TEST(Names, DaemonTextsNameEveryConstantAndNumberAnUnknownOne) {
    for (const brace_const_name &row : brace_command_t_names) {
        EXPECT_EQ(command_op_name(static_cast<int>(row.value)), row.name);
    }
    for (const brace_const_name &row : brace_link_ack_t_names) {
        EXPECT_EQ(ack_code_name(static_cast<int>(row.value)), row.name);
    }
    EXPECT_EQ(controller_state_name(brace::controller_status_t::STATE_STOPPING), "stopping");
    EXPECT_EQ(command_op_name(42), "op 42");
    EXPECT_EQ(ack_code_name(-3), "code -3");
    EXPECT_EQ(controller_state_name(42), "state 42");
}

TEST(Names, EveryAx12ErrorBitHasItsNameAndBitSevenItsNumber) {
    int all = 0;
#define EXPECT_ERROR_NAME_(id, bit, name)                                                                              \
    EXPECT_EQ(servo_error_names(AX12_ERR_##id), name);                                                                 \
    all |= bit;
    AX12_ERROR_BITS(EXPECT_ERROR_NAME_)
#undef EXPECT_ERROR_NAME_
    EXPECT_EQ(AX12_ERROR_BIT_COUNT, 7);
    EXPECT_EQ(all, 0x7F);
    EXPECT_EQ(servo_error_names(0x80 | AX12_ERR_RANGE), "range,bit 7");
    EXPECT_EQ(servo_error_names(0), "none");
}
