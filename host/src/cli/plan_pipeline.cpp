#include "plan_pipeline.hpp"

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <stdexcept>

#include "command.hpp"

namespace brace::cli {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

// ms from t0 to now, and t0 moved to now (for consecutive stages).
double lap(Clock::time_point &t0) {
    const auto now = Clock::now();
    const double ms = std::chrono::duration<double, std::milli>(now - t0).count();
    t0 = now;
    return ms;
}

} // namespace

std::string repo_path(const std::string &rel) {
    char buf[4096];
    const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
    if (n > 0) {
        buf[n] = 0;
        const fs::path p = fs::path(buf).parent_path().parent_path().parent_path() / rel; // host/build/brace
        if (fs::exists(p))
            return p.string();
    }
    return rel;
}

Planning load_planning(const std::string &arm_path, const std::string &model_path) {
    const std::string ap = arm_path.empty() ? repo_path("data/arm/reactor.yaml") : arm_path;
    auto arm = arm::load_arm_model(ap);
    if (!arm)
        throw std::runtime_error(arm.error + "; pass --arm FILE");
    const std::string mp = model_path.empty() ? repo_path("data/grasps/bundled.model") : model_path;
    auto model = learn::Model::load(mp);
    if (!model)
        throw std::runtime_error(model.error + "; train one with brace grasp train DATA -o MODEL");
    auto fset = grasp::parse_feature_set(model->feature_set());
    if (!fset)
        throw std::runtime_error("model " + mp + " has unknown features '" + model->feature_set() + "'; retrain it");
    return Planning{std::move(*arm), std::move(*model), *fset};
}

Planned plan_assembly(const Planning &planning, const assembly::Scene &scene, const PlanOptions &options,
                      const std::string &name) {
    Planned out;
    planner::Problem &pb = out.problem;
    pb.scene = &scene;
    pb.arm = &planning.arm;
    pb.scorer = {&planning.model, planning.features};
    pb.options.max_depth = options.depth;
    pb.options.search.exhaustive = options.exhaustive;
    pb.options.fingers.max_opening = planning.arm.gripper.max_opening;
    pb.options.fingers.finger_width = planning.arm.gripper.finger_width;
    pb.options.motion.flow = !options.stop_and_go;
    pb.placement = options.base;
    auto t = Clock::now();
    out.result = options.place_arm ? planner::plan_auto_placed(pb) : planner::plan(pb);
    out.ms.planner = lap(t);
    if (!out.result.ok)
        return out;
    out.simulation = planner::simulate(pb, out.result);
    out.ms.simulation = lap(t);
    auto ap = planner::arm_plan(pb, out.result, name);
    out.ms.arm_motions = lap(t);
    if (!ap)
        throw std::runtime_error("the plan's arm motions are impossible (" + ap.error +
                                 "); check the cell's arm_base, or see --place-arm");
    out.plan = std::move(*ap);
    return out;
}

std::string no_plan_message(const assembly::Scene &scene, const planner::Result &result) {
    return "no assembly plan for " + scene.id + " (" + result.failure +
           "); try --trace, --depth, or --place-arm to see where an arm would reach it";
}

void base_options(const Options &o, PlanOptions &po) {
    if (o.flag("--place-arm")) {
        if (o.get("--arm-base"))
            throw UsageError("give one of --place-arm (search a base) and --arm-base (the installed one)");
        po.place_arm = true;
        po.base_source = "--place-arm (layout helper)";
        return;
    }
    if (const auto b = o.get("--arm-base")) {
        const auto v = Options::parse_list("--arm-base", *b, 3, "X,Y,THETA (mm, mm, rad)");
        po.base = {v[0], v[1], v[2]};
        po.base_source = "--arm-base";
        return;
    }
    const std::string path = o.get("--cell").value_or(repo_path("data/calib/cell.yaml"));
    auto cell = arm::load_cell(path);
    if (!cell)
        throw std::runtime_error(cell.error + "; pass --cell FILE (see data/calib/cell.yaml)");
    po.base = cell->base;
    po.base_source = "cell " + path;
}

} // namespace brace::cli
