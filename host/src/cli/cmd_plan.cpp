// brace plan SPEC -o plan.json [--png sequence.png]: the recursive assembly planner from a spec file
// (or a scene folder) to a joint-space plan, with its simulation in the plane and pictures.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "brace/atomic_file.hpp"
#include "brace/planner.hpp"
#include "command.hpp"
#include "plan_pipeline.hpp"

namespace brace::cli {
namespace {

namespace fs = std::filesystem;

const char *kHelp = "usage: brace plan SPEC -o plan.json [--png sequence.png] [options]\n\n"
                    "SPEC is an assembly spec (JSON or YAML, version 1: scene or components, inserted, receiving,\n"
                    "obstacle, point_pairs in table mm) or a scene folder (its first assembly).\n\n"
                    "options:\n"
                    "  -o FILE             write the plan (JSON, version 1) atomically\n"
                    "  --png FILE          pictures: camera image, start, every step, final configuration\n"
                    "  --model MODEL       grasp SVM (default data/grasps/bundled.model)\n"
                    "  --arm FILE          arm model (default data/arm/reactor.yaml)\n"
                    "  --cell FILE         the work cell: where the arm is bolted to the table (default\n"
                    "                      data/calib/cell.yaml)\n"
                    "  --arm-base X,Y,TH   the installed arm's base on the table, mm and rad, instead of the cell's\n"
                    "  --place-arm         layout helper: search bases near the objects (within reach, for an arm\n"
                    "                      without wrist rotate on the insertion's line) and say which one planned\n"
                    "  --exhaustive        score every feasible grasp (O(n^3)) instead of the pruned search\n"
                    "  --depth N           recursion depth (default 2)\n"
                    "  --spacing MM        contour spacing of grasp candidates (default 1.0)\n"
                    "  --assembly K        which assembly of a scene folder (default 0)\n"
                    "  --suggest           print the automatic pairing suggestions (ranked by boundary fit); with -o\n"
                    "                      and no pairing in SPEC, plan the best one\n"
                    "  --trace             print the planner's decisions\n"
                    "  --stop-and-go       every waypoint a rest-to-rest segment (no waypoint motions; for\n"
                    "                      comparison)\n"
                    "Exit 0 with a plan, 1 when there is none (the reasons are printed), 2 on usage errors.\n";

struct Args {
    std::string spec, out, png, model, arm;
    PlanOptions plan;
    bool exhaustive = false, suggest = false, trace = false;
    int depth = 2, assembly = 0;
    double spacing_mm = 1.0;
};

Args parse(const std::vector<std::string> &argv) {
    const Options o(
        std::vector<std::string>(argv.begin() + 1, argv.end()),
        {"--output", "--png", "--model", "--arm", "--cell", "--arm-base", "--depth", "--spacing", "--assembly"},
        {"--exhaustive", "--suggest", "--trace", "--place-arm", "--stop-and-go"}, {{"-o", "--output"}});
    Args r;
    if (o.help())
        return r;
    if (o.positional().size() != 1)
        throw UsageError("expected one SPEC (a spec file or a scene folder)");
    r.spec = o.positional().front();
    r.out = o.get("--output").value_or("");
    r.png = o.get("--png").value_or("");
    r.model = o.get("--model").value_or("");
    r.arm = o.get("--arm").value_or("");
    r.exhaustive = o.flag("--exhaustive");
    r.suggest = o.flag("--suggest");
    r.trace = o.flag("--trace");
    r.depth = static_cast<int>(o.integer("--depth").value_or(2));
    r.assembly = static_cast<int>(o.integer("--assembly").value_or(0));
    r.spacing_mm = o.number("--spacing").value_or(1.0);
    if (r.out.empty() && !r.suggest)
        throw UsageError("missing -o plan.json");
    if (r.depth < 0 || r.depth > 6)
        throw UsageError("--depth is 0..6");
    if (!(r.spacing_mm >= 0.1 && r.spacing_mm <= 10))
        throw UsageError("--spacing is 0.1..10 mm");
    r.plan.depth = r.depth;
    r.plan.exhaustive = r.exhaustive;
    r.plan.stop_and_go = o.flag("--stop-and-go");
    base_options(o, r.plan);
    return r;
}

// The spec: a scene folder stands for its assembly a.assembly, else a spec file is read.
assembly::SpecFile load_spec(const Args &a) {
    assembly::SpecFile sf;
    if (fs::is_directory(a.spec)) {
        sf.scene = a.spec;
        sf.assembly_index = a.assembly;
        return sf;
    }
    auto s = assembly::load_spec_file(a.spec);
    if (!s)
        throw std::runtime_error(s.error + "; see brace plan --help for the spec format");
    return *s;
}

// The scene the spec names (a scene folder or a components file), with the spec's choices over it.
assembly::Scene load_scene(const assembly::SpecFile &sf, double spacing, double finger_width) {
    assembly::Scene scene;
    if (!sf.scene.empty()) {
        auto s = assembly::load_scene_folder(sf.scene, spacing, finger_width, sf.assembly_index);
        if (!s)
            throw std::runtime_error(s.error + "; check the scene folder");
        scene = std::move(*s);
    } else {
        auto objs = assembly::load_components(sf.components, spacing, finger_width);
        if (!objs)
            throw std::runtime_error(objs.error + "; check the components file");
        scene.id = fs::path(sf.components).stem().string();
        scene.objects = std::move(*objs);
    }
    if (sf.obstacle)
        scene.obstacle = *sf.obstacle;
    if (sf.inserted)
        scene.spec.inserted = *sf.inserted;
    if (sf.receiving)
        scene.spec.receiving = *sf.receiving;
    if (!sf.pairs.empty())
        scene.spec.pairs = sf.pairs;
    scene.spec.obstacle = scene.obstacle;
    if (!scene.object(scene.obstacle))
        throw std::runtime_error("no obstacle (id " + std::to_string(scene.obstacle) +
                                 " is not an object); give obstacle: ID in the spec");
    return scene;
}

void print_suggestions(const std::vector<assembly::Suggestion> &sug) {
    std::printf("suggested assemblies (best first; confirm one by writing it into a spec):\n");
    for (std::size_t i = 0; i < sug.size() && i < 5; ++i) {
        const auto &s = sug[i];
        std::printf("  %zu. fit %.3f  inserted %d, receiving %d: %s\n", i + 1, s.fit, s.spec.inserted, s.spec.receiving,
                    s.why.c_str());
        for (const auto &pp : s.spec.pairs) {
            std::printf("       point pair: inserted [%.1f, %.1f] mm, receiving [%.1f, %.1f] mm\n",
                        pp.inserted.x() * 1000, pp.inserted.y() * 1000, pp.receiving.x() * 1000,
                        pp.receiving.y() * 1000);
        }
    }
}

// The base belongs to the installation: a spec that places the arm is refused, not obeyed.
void refuse_spec_base(const Args &a, const assembly::SpecFile &sf) {
    if (sf.arm_base) {
        throw std::runtime_error(a.spec + " gives arm_base (the arm's base belongs to the installation, not the "
                                          "scene); delete it and put the base in the cell file (--cell) or pass "
                                          "--arm-base");
    }
}

// plan.json, the pictures when asked for, and the one-line summary.
void write_plan(const Args &a, const Planned &p) {
    const auto &result = p.result;
    const auto &sim = p.simulation;
    calib::write_file_atomic(a.out, planner::plan_json(p.problem, result, sim, p.plan));
    if (!a.png.empty())
        planner::write_sequence_png(p.problem, result, sim, a.png);
    if (a.plan.place_arm)
        std::printf("layout helper (--place-arm): put the arm's base at %.1f,%.1f,%.3f (x mm, y mm, theta rad); "
                    "write it into the cell file's arm_base\n",
                    p.problem.placement.x_mm, p.problem.placement.y_mm, p.problem.placement.theta);
    std::printf("%s: %zu moves, %zu segments, %zu steps; final pair error %.3f mm (%s); planned in %.1f ms "
                "(%d grasp searches %.1f ms, %llu candidates scored)\n",
                a.out.c_str(), result.moves.size(), p.plan.segments.size(), p.plan.steps.size(),
                sim.pair_error_m * 1000, sim.within_tolerance ? "within tolerance" : "OUT OF TOLERANCE",
                result.stats.seconds * 1000, result.stats.searches, result.stats.search.seconds * 1000,
                static_cast<unsigned long long>(result.stats.search.scored));
}

int run(const std::vector<std::string> &argv) {
    const Args a = parse(argv);
    if (a.spec.empty()) { // --help
        std::printf("%s", kHelp);
        return 0;
    }
    const Planning planning = load_planning(a.arm, a.model);
    const assembly::SpecFile sf = load_spec(a);
    refuse_spec_base(a, sf);
    assembly::Scene scene = load_scene(sf, a.spacing_mm / 1000.0, planning.arm.gripper.finger_width);
    if (a.suggest) {
        const auto sug = assembly::suggest(scene.objects, scene.obstacle);
        print_suggestions(sug);
        if (a.out.empty())
            return 0;
        if (scene.spec.pairs.empty() && !sug.empty())
            scene.spec = sug.front().spec;
    }
    if (scene.spec.pairs.size() < 2)
        throw std::runtime_error("the spec has no point pairs (none given and the scene has no assembly); give "
                                 "point_pairs or use --suggest");

    const Planned p = plan_assembly(planning, scene, a.plan, "assemble " + scene.id);
    if (a.trace) {
        for (const auto &t : p.result.trace)
            std::printf("  %s\n", t.c_str());
    }
    if (!p.result.ok)
        throw std::runtime_error(no_plan_message(scene, p.result));
    write_plan(a, p);
    return p.simulation.within_tolerance ? 0 : 1;
}

} // namespace

BRACE_COMMAND("plan", "plan an assembly: spec -> grasps -> arm motions -> joint-space plan.json", run);

} // namespace brace::cli
