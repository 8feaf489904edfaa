// brace-bench-planner: (1) the grasp search at N contour points per object (default 1,000), pruned vs
// exhaustive in one run on the same problem (the final insertion of a bundled scene): candidates
// scored, time, and whether the best grasps agree; (2) the whole plan of that scene (median wall and
// CPU time over repeats; the wall time is the target, the CPU time shows what other load added); (3)
// success rate over every scene folder under --scenes, failures by reason. The arm stands at the work
// cell's base (--cell, default data/calib/cell.yaml), or with --place-arm at the layout helper's.
// Prints Markdown tables; --json FILE also writes the numbers.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "brace/atomic_file.hpp"
#include "brace/planner.hpp"

namespace fs = std::filesystem;
using namespace brace;

namespace {

struct Args {
    std::string scene = std::string(BRACE_ROOT) + "/data/scenes/demo";
    std::vector<std::string> scene_roots;
    std::string model = std::string(BRACE_ROOT) + "/data/grasps/bundled.model";
    std::string arm = std::string(BRACE_ROOT) + "/data/arm/reactor.yaml";
    std::string cell = std::string(BRACE_ROOT) + "/data/calib/cell.yaml";
    std::string json;
    int points = 1000, repeats = 20;
    long few_triples = -1; // -1: the search's default
    int coarse_keep = -1;  // -1: the search's default
    int joint_radius = -1; // -1: the search's default
    bool skip_exhaustive = false, place_arm = false;
};

// The reason class of a failure message (its most specific known cause).
std::string reason_class(const std::string &f) {
    const std::pair<const char *, const char *> classes[] = {
        {"no arm base", "no arm base (the axes do not cross within reach)"},
        {"out of reach", "unreachable by the arm"},
        {"cannot turn", "the hand cannot turn (4-DOF: finger line or slide off the radial)"},
        {"turns the hand past it", "the roll cannot follow the held object's turn"},
        {"beyond its", "joint limit"},
        {"passes through the obstacle", "slide hits the obstacle"},
        {"penetrates the obstacle", "final pose hits the obstacle"},
        {"no feasible grasp", "no feasible grasp (opening/pads)"},
        {"no viable third contact", "not braced (no third contact on the obstacle)"},
        {"no contact with the obstacle", "no bracing placement"},
    };
    for (const auto &[key, name] : classes) {
        if (f.find(key) != std::string::npos)
            return name;
    }
    return "other: " + f.substr(0, 60);
}

// Why a planned assembly fails its simulation.
std::string simulation_class(const planner::Simulation &s, const planner::Options &o) {
    if (s.obstacle_depth_m > o.collision_tol)
        return "simulation: the obstacle penetrated";
    if (s.contact_error_m > o.final_tol_m)
        return "simulation: a contact off its outline";
    return "simulation: pair error";
}

struct Loaded {
    assembly::Scene scene;
    planner::Problem pb;
};

} // namespace

int main(int argc, char **argv) {
    Args a;
    for (int i = 1; i < argc; ++i) {
        const std::string s = argv[i];
        auto next = [&]() -> std::string {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "brace: error: %s needs a value; see --help\n", s.c_str());
                std::exit(2);
            }
            return argv[++i];
        };
        if (s == "--help" || s == "-h") {
            std::printf("usage: brace-bench-planner [--scene DIR] [--scenes ROOT]... [--points N] [--repeats N]\n"
                        "                           [--model MODEL] [--arm FILE] [--cell FILE | --place-arm]\n"
                        "                           [--json FILE] [--skip-exhaustive]\n"
                        "                           [--few-triples N] [--coarse-keep N] [--joint-radius N]\n"
                        "defaults: --scene data/scenes/demo, --scenes data/scenes, --points 1000, --repeats 20,\n"
                        "--arm data/arm/reactor.yaml at the base of --cell data/calib/cell.yaml\n");
            return 0;
        } else if (s == "--scene")
            a.scene = next();
        else if (s == "--scenes")
            a.scene_roots.push_back(next());
        else if (s == "--points")
            a.points = std::stoi(next());
        else if (s == "--repeats")
            a.repeats = std::stoi(next());
        else if (s == "--model")
            a.model = next();
        else if (s == "--arm")
            a.arm = next();
        else if (s == "--cell")
            a.cell = next();
        else if (s == "--place-arm")
            a.place_arm = true;
        else if (s == "--few-triples")
            a.few_triples = std::stol(next());
        else if (s == "--coarse-keep")
            a.coarse_keep = std::stoi(next());
        else if (s == "--joint-radius")
            a.joint_radius = std::stoi(next());
        else if (s == "--json")
            a.json = next();
        else if (s == "--skip-exhaustive")
            a.skip_exhaustive = true;
        else {
            std::fprintf(stderr, "brace: error: unknown option %s; see --help\n", s.c_str());
            return 2;
        }
    }
    if (a.scene_roots.empty())
        a.scene_roots.push_back(std::string(BRACE_ROOT) + "/data/scenes");
    auto arm = arm::load_arm_model(a.arm);
    auto model = learn::Model::load(a.model);
    auto cell = arm::load_cell(a.cell);
    if (!arm || !model || !cell) {
        std::fprintf(stderr, "brace: error: %s; run make host and check data/\n",
                     (!arm     ? arm.error
                      : !model ? model.error
                               : cell.error)
                         .c_str());
        return 1;
    }
    const char *base_mode = a.place_arm ? "arm base placed per scene by --place-arm" : "arm at the cell's base";
    auto plan_placed = [&](planner::Problem &pb) {
        return a.place_arm ? planner::plan_auto_placed(pb) : planner::plan(pb);
    };
    const grasp::Scorer scorer{&*model, *grasp::parse_feature_set(model->feature_set())};
    auto setup = [&](const std::string &folder, int index, Loaded &L) -> std::string {
        auto sc = assembly::load_scene_folder(folder, 0.001, arm->gripper.finger_width, index);
        if (!sc)
            return sc.error;
        L.scene = std::move(*sc);
        L.pb.scene = &L.scene;
        L.pb.arm = &*arm;
        L.pb.scorer = scorer;
        L.pb.options.fingers.max_opening = arm->gripper.max_opening;
        L.pb.options.fingers.finger_width = arm->gripper.finger_width;
        L.pb.placement = cell->base;
        if (a.few_triples >= 0)
            L.pb.options.search.few_triples = static_cast<std::uint64_t>(a.few_triples);
        if (a.coarse_keep > 0)
            L.pb.options.search.coarse_keep = a.coarse_keep;
        if (a.joint_radius >= 0)
            L.pb.options.search.joint_radius = a.joint_radius;
        if (a.place_arm) {
            const auto bases = planner::auto_placements(L.scene, *arm, L.pb.options.motion);
            if (!bases.empty())
                L.pb.placement = bases.front();
        }
        return "";
    };
    nlohmann::json out;

    // (1) and (2): the bundled scene.
    Loaded L;
    if (auto e = setup(a.scene, 0, L); !e.empty()) {
        std::fprintf(stderr, "brace: error: %s; pass --scene DIR\n", e.c_str());
        return 1;
    }
    const auto res = planner::plan(L.pb);
    if (!res.ok) {
        std::fprintf(stderr, "brace: error: no plan for %s (%s); the search benchmark needs a planned scene\n",
                     a.scene.c_str(), res.failure.c_str());
        return 1;
    }
    const planner::Move *ins = nullptr;
    for (const auto &m : res.moves) {
        if (m.purpose == "insert")
            ins = &m;
    }
    const auto sim = planner::simulate(L.pb, res);
    std::map<int, assembly::Pose2> pose;
    for (const auto &[id, p] : sim.after_move.back())
        pose[id] = p;
    const int other = ins->object == L.scene.spec.inserted ? L.scene.spec.receiving : L.scene.spec.inserted;
    const double fw = arm->gripper.finger_width;
    const grasp::Contour A =
        assembly::transformed(grasp::resample_count(L.scene.object(ins->object)->contour, a.points, fw), ins->to);
    const grasp::Contour B =
        assembly::transformed(grasp::resample_count(L.scene.object(other)->contour, a.points, fw), pose[other]);
    const auto &last = ins->path.size() >= 2 ? ins->path[ins->path.size() - 2] : ins->from;
    const Eigen::Vector2d dir = (ins->to.t - last.t).normalized();
    grasp::SearchProblem sp;
    sp.a = &A;
    sp.b = &B;
    sp.limits = L.pb.options.fingers;
    sp.third_ok = planner::braced_contacts(B, L.scene.object(L.scene.obstacle)->polygon, dir, L.pb.options);
    const int n_third = static_cast<int>(std::count(sp.third_ok.begin(), sp.third_ok.end(), 1));
    grasp::SearchOptions po = L.pb.options.search, eo = po;
    eo.exhaustive = true;
    grasp::SearchStats ps, es;
    const auto pg = grasp::search(sp, scorer, po, &ps);
    std::vector<grasp::Grasp> eg;
    if (!a.skip_exhaustive)
        eg = grasp::search(sp, scorer, eo, &es);
    const bool same = !a.skip_exhaustive && !pg.empty() && !eg.empty() && pg[0].i == eg[0].i && pg[0].j == eg[0].j &&
                      pg[0].k == eg[0].k;
    std::printf("\n## grasp search, %s final insertion, %d contour points per object (%d braced third contacts)\n\n",
                L.scene.id.c_str(), a.points, n_third);
    std::printf("| search | triples enumerated | candidates scored | time (ms) | best (i, j, k) | score "
                "|\n|---|---|---|---|---|---|\n");
    auto row = [&](const char *name, const grasp::SearchStats &s, const std::vector<grasp::Grasp> &g) {
        std::printf("| %s | %llu | %llu | %.1f | (%d, %d, %d) | %.4f |\n", name,
                    static_cast<unsigned long long>(s.enumerated), static_cast<unsigned long long>(s.scored),
                    s.seconds * 1000, g.empty() ? -1 : g[0].i, g.empty() ? -1 : g[0].j, g.empty() ? -1 : g[0].k,
                    g.empty() ? 0.0 : g[0].score);
    };
    if (!a.skip_exhaustive)
        row("exhaustive", es, eg);
    row("pruned", ps, pg);
    if (!a.skip_exhaustive) {
        std::printf("\nscored ratio exhaustive/pruned: %.0fx (target >= 100x); time ratio %.0fx; same best grasp: %s\n",
                    static_cast<double>(es.scored) / std::max<double>(1, static_cast<double>(ps.scored)),
                    es.seconds / std::max(1e-9, ps.seconds), same ? "yes" : "NO");
    }
    out["search"] = {{"scene", L.scene.id},
                     {"points", a.points},
                     {"third_contacts", n_third},
                     {"pruned", {{"scored", ps.scored}, {"seconds", ps.seconds}}},
                     {"exhaustive", {{"scored", es.scored}, {"seconds", es.seconds}}},
                     {"same_best", same}};

    std::vector<double> times, cpu;
    for (int r = 0; r < a.repeats; ++r) {
        const std::clock_t c0 = std::clock();
        times.push_back(planner::plan(L.pb).stats.seconds);
        cpu.push_back(static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC);
    }
    std::sort(times.begin(), times.end());
    std::sort(cpu.begin(), cpu.end());
    const double med = times[times.size() / 2] * 1000, med_cpu = cpu[cpu.size() / 2] * 1000;
    std::printf("\n## whole plan, %s (default pruned search, 1 mm contour spacing)\n\n", L.scene.id.c_str());
    std::printf("| moves | grasp searches | candidates scored | median time (ms) | max (ms) | median CPU (ms) | target "
                "|\n|---|---|---|---|---|---|---|\n");
    std::printf("| %zu | %d | %llu | %.2f | %.2f | %.2f | <= 20 ms |\n", res.moves.size(), res.stats.searches,
                static_cast<unsigned long long>(res.stats.search.scored), med, times.back() * 1000, med_cpu);
    out["plan"] = {{"scene", L.scene.id},
                   {"median_ms", med},
                   {"max_ms", times.back() * 1000},
                   {"median_cpu_ms", med_cpu},
                   {"moves", res.moves.size()}};

    // (3) success over every scene folder (each assembly of each scene).
    for (const auto &root : a.scene_roots) {
        if (!fs::is_directory(root)) {
            std::printf("\n(no scenes at %s)\n", root.c_str());
            continue;
        }
        std::vector<std::string> folders;
        for (const auto &e : fs::directory_iterator(root)) {
            if (fs::exists(e.path() / "scene.json"))
                folders.push_back(e.path().string());
        }
        std::sort(folders.begin(), folders.end());
        int total = 0, ok = 0, within = 0;
        std::map<std::string, int> reasons;
        double worst_ms = 0, sum_ms = 0;
        for (const auto &f : folders) {
            std::ifstream js(fs::path(f) / "scene.json");
            const auto d = nlohmann::json::parse(js);
            const int n_asm = static_cast<int>(d.value("assemblies", nlohmann::json::array()).size());
            for (int k = 0; k < n_asm; ++k) {
                Loaded S;
                if (auto e = setup(f, k, S); !e.empty()) {
                    ++total;
                    ++reasons["unreadable scene"];
                    continue;
                }
                ++total;
                const auto r = plan_placed(S.pb);
                worst_ms = std::max(worst_ms, r.stats.seconds * 1000);
                sum_ms += r.stats.seconds * 1000;
                if (!r.ok) {
                    ++reasons[reason_class(r.failure)];
                    continue;
                }
                const auto s = planner::simulate(S.pb, r);
                auto ap = planner::arm_plan(S.pb, r, "bench");
                if (!ap) {
                    ++reasons[reason_class(ap.error)];
                    continue;
                }
                ++ok;
                within += s.within_tolerance;
                if (!s.within_tolerance)
                    ++reasons[simulation_class(s, S.pb.options)];
            }
        }
        std::printf("\n## success over %s (%s, %zu scene folders, %d assemblies, %s)\n\n", root.c_str(),
                    arm->name.c_str(), folders.size(), total, base_mode);
        std::printf(
            "| planned | final within tolerance | success rate | mean / worst plan time (ms) |\n|---|---|---|---|\n");
        std::printf("| %d / %d | %d | %.1f%% | %.1f / %.1f |\n\n", ok, total, within,
                    total ? 100.0 * within / total : 0.0, total ? sum_ms / total : 0.0, worst_ms);
        std::printf("| failure reason | count |\n|---|---|\n");
        for (const auto &[k, v] : reasons)
            std::printf("| %s | %d |\n", k.c_str(), v);
        out["success"][root] = {{"assemblies", total},
                                {"planned", ok},
                                {"within_tolerance", within},
                                {"reasons", reasons},
                                {"arm", arm->name},
                                {"base", base_mode},
                                {"mean_ms", total ? sum_ms / total : 0.0}};
    }
    if (!a.json.empty())
        calib::write_file_atomic(a.json, out.dump(1) + "\n");
    return 0;
}
