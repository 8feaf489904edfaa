// The planning steps `brace plan` and `brace run` share: loading the arm and grasp model, and
// scene -> plan -> simulation -> arm motions. Errors are std::runtime_error with one clear line.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>

#include "brace/arm.hpp"
#include "brace/assembly.hpp"
#include "brace/learn.hpp"
#include "brace/planner.hpp"
#include "options.hpp"

namespace brace::cli {

// A file of the repository found from the running binary (host/build/brace), else rel as given.
std::string repo_path(const std::string &rel);

struct Planning {
    arm::ArmModel arm;
    learn::Model model;
    grasp::FeatureSet features = grasp::FeatureSet::Base;
};

// Empty paths mean the defaults: data/arm/reactor.yaml and data/grasps/bundled.model.
Planning load_planning(const std::string &arm_path, const std::string &model_path);

struct PlanOptions {
    int depth = 2;
    bool exhaustive = false;
    arm::ArmPlacement base;   // the installation's: the cell file's arm_base or --arm-base
    bool place_arm = false;   // --place-arm: search bases near the objects instead (a layout helper)
    bool stop_and_go = false; // --stop-and-go: every waypoint a rest-to-rest segment, no waypoint motions
    std::string base_source;  // where base came from, for the summary and plan.json
};

// The arm's base from --place-arm, else --arm-base X,Y,TH (mm, mm, rad), else the cell file (--cell
// FILE, default data/calib/cell.yaml) into po. Throws a usage error for a malformed --arm-base and a
// runtime error for an unreadable cell file.
void base_options(const Options &o, PlanOptions &po);

// Where plan_assembly's time went, ms: the planner's search, the plan's simulation, the arm motions.
struct PlanTimes {
    double planner = 0, simulation = 0, arm_motions = 0;
};

struct Planned {
    planner::Problem problem;
    planner::Result result;
    planner::Simulation simulation;
    arm::Plan plan;
    PlanTimes ms;
};

// Plan the scene's assembly. When the planner finds none, result.ok is false (result.failure and
// result.trace say why) and nothing else is filled; throws when the arm cannot carry out a plan.
// scene and planning must outlive the result (the problem points at them).
Planned plan_assembly(const Planning &planning, const assembly::Scene &scene, const PlanOptions &options,
                      const std::string &name);

// The one-line error for a scene without a plan.
std::string no_plan_message(const assembly::Scene &scene, const planner::Result &result);

} // namespace brace::cli
