// brace run: the end-to-end pipeline. Camera image (a scene folder) -> background subtraction ->
// components and contours in table coordinates -> assembly spec resolved onto the components ->
// plan -> BRACE_PLAN on LCM; with --execute, follows BRACE_PLAN_STATUS (published by braced) to the
// end with a progress bar. Writes plan.json, components.json, pipeline.png, sequence.png and
// run.json (stage timings, outcome) into --out.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <vector>
#include <yaml-cpp/yaml.h>
#include <unistd.h>

#include <lcm/lcm-cpp.hpp>

#include "brace_names.h"
#include "brace/atomic_file.hpp"
#include "brace/bg_method.hpp"
#include "brace/calib.hpp"
#include "brace/components.hpp"
#include "brace/plan_status_t.hpp"
#include "brace/plan_t.hpp"
#include "brace/scene_files.hpp"
#include "brace/vision.hpp"
#include "command.hpp"
#include "options.hpp"
#include "pairing_ui.hpp"
#include "perception.hpp"
#include "plan_pipeline.hpp"

namespace brace::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

const char *kHelp =
    "usage: brace run (--scene DIR | --camera N) --bg model.yml --calib calib.yml [--spec spec.json | --interactive]\n"
    "                 [--fov fov.png] [--execute]\n"
    "                 [--out DIR] [--lcm-url URL] [--arm FILE] [--model MODEL] [--plan-id N]\n"
    "                 [--timeout S] [--depth N] [--cell FILE | --arm-base X,Y,TH | --place-arm]\n"
    "                 [--method M] [--no-refine]\n\n"
    "The whole pipeline on one camera image: DIR/image.png or DIR/image.jpg (and DIR/fov.png, the field of view, if\n"
    "present) -> background model -> components with contours in table mm (calibration) -> the\n"
    "assembly spec resolved onto the components -> plan -> BRACE_PLAN on LCM. --camera N takes one\n"
    "frame from camera N (OpenCV VideoCapture) instead; then --spec is required and --fov optional.\n\n"
    "  --spec FILE      assembly spec (default DIR/spec.json): version 1, point_pairs (table mm:\n"
    "                   {\"inserted\": [x, y], \"receiving\": [x, y]}, at least two) and obstacle_table\n"
    "                   [x, y] mm (a point on the support obstacle); the objects are the components\n"
    "                   those points lie on (or give inserted/receiving/obstacle component ids)\n"
    "  --interactive    say what to assemble by clicking the image, as brace pair does (window;\n"
    "                   --click U,V, repeatable, gives the clicks headless); writes OUT/spec.json and\n"
    "                   OUT/pairing.png, then plans that spec\n"
    "  --execute        wait for braced to carry the plan out (BRACE_PLAN_STATUS), with a progress\n"
    "                   bar; exit 1 if it fails\n"
    "  --out DIR        where plan.json, components.json, pipeline.png, sequence.png, run.json go\n"
    "                   (default out/run)\n"
    "  --lcm-url URL    LCM provider (default: $LCM_DEFAULT_URL, else LCM's default)\n"
    "  --arm FILE       arm model (default data/arm/reactor.yaml)\n"
    "  --model MODEL    grasp SVM (default data/grasps/bundled.model)\n"
    "  --plan-id N      plan id (default: the current time in microseconds; a repeated id is not\n"
    "                   executed again by braced)\n"
    "  --timeout S      seconds to wait for the execution (default 300)\n"
    "  --depth N        planner recursion depth (default 2)\n"
    "  --cell FILE      the work cell: where the arm is bolted to the table (default\n"
    "                   data/calib/cell.yaml)\n"
    "  --arm-base X,Y,TH  the installed arm's base on the table, mm and rad, instead of the cell's\n"
    "  --place-arm      layout helper: search a base near the objects (as brace plan --place-arm)\n"
    "  --method M       background method, shading or original (default: shading when the --bg file\n"
    "                   holds it; see brace segment --help)\n"
    "  --no-refine      segment by the background model's per-pixel test alone (default: then the\n"
    "                   boundary refinement of brace segment)\n"
    "Exit 0: planned (and with --execute, done on the arm); 1: runtime error or failed plan; 2: usage.\n";

double ms_since(Clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// The process's CPU time in ms (all threads): beside the wall times, what the work costs when other
// processes share the cores.
double cpu_ms() {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

// Stage timings in ms, in the order the stages ran (run.json's timings_ms and the summary).
using Timings = nlohmann::ordered_json;

// f()'s result, its time recorded as ms[key].
template <class F>
auto timed(Timings &ms, const char *key, F &&f) {
    const auto t0 = Clock::now();
    auto r = f();
    ms[key] = ms_since(t0);
    return r;
}

Eigen::Vector2d xy(const YAML::Node &n, const std::string &what) {
    if (!n.IsSequence() || n.size() != 2)
        throw std::runtime_error(what + " must be [x, y] in mm");
    return {n[0].as<double>(), n[1].as<double>()};
}

struct RunSpec {
    std::vector<assembly::PointPair> pairs; // table m
    std::optional<Eigen::Vector2d> obstacle_table_mm;
    std::optional<int> inserted, receiving, obstacle;
};

RunSpec load_run_spec(const std::string &path) {
    if (!fs::exists(path)) {
        throw std::runtime_error("no assembly spec " + path +
                                 " (file not found); write one (see brace run --help) "
                                 "or pass --spec");
    }
    YAML::Node y;
    try {
        y = YAML::LoadFile(path);
    } catch (const YAML::Exception &e) {
        throw std::runtime_error(path + " is not a valid spec (" + std::string(e.what()) + "); see brace run --help");
    }
    if (!y["version"] || y["version"].as<int>() != assembly::kSpecVersion) {
        throw std::runtime_error(path + ": version is not 1 (unknown spec format); see brace run --help");
    }
    RunSpec s;
    try {
        for (const auto &pp : y["point_pairs"]) {
            s.pairs.push_back({xy(pp["inserted"], "point_pairs.inserted") / 1000.0,
                               xy(pp["receiving"], "point_pairs.receiving") / 1000.0});
        }
        if (y["obstacle_table"])
            s.obstacle_table_mm = xy(y["obstacle_table"], "obstacle_table");
        if (y["inserted"])
            s.inserted = y["inserted"].as<int>();
        if (y["receiving"])
            s.receiving = y["receiving"].as<int>();
        if (y["obstacle"])
            s.obstacle = y["obstacle"].as<int>();
    } catch (const YAML::Exception &e) {
        throw std::runtime_error(path + ": " + std::string(e.what()) + "; see brace run --help");
    }
    if (s.pairs.size() < 2)
        throw std::runtime_error(path + ": point_pairs needs at least two pairs");
    if (!s.obstacle && !s.obstacle_table_mm) {
        throw std::runtime_error(path + ": no obstacle (give obstacle_table [x, y] mm or an obstacle component id)");
    }
    return s;
}

// The object a table point lies on: inside its outline, else the nearest within 5 mm.
int object_at(const std::vector<assembly::Object> &objects, const Eigen::Vector2d &p, const std::string &what) {
    int best = 0;
    double best_d = 0.005;
    for (const auto &o : objects) {
        if (assembly::point_in_polygon(o.polygon, p))
            return o.id;
        const double d = assembly::distance_to_polygon(o.polygon, p);
        if (d < best_d) {
            best_d = d;
            best = o.id;
        }
    }
    if (best == 0) {
        char buf[160];
        std::snprintf(buf, sizeof buf, "%s at table point (%.1f, %.1f) mm lies on no detected component", what.c_str(),
                      p.x() * 1000, p.y() * 1000);
        throw std::runtime_error(std::string(buf) + "; check the spec's points and the calibration");
    }
    return best;
}

brace::plan_t to_lcm(const arm::Plan &p, int64_t plan_id) {
    brace::plan_t m;
    const auto now =
        std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
            .count();
    m.utime = now;
    m.plan_id = plan_id;
    m.name = p.name;
    m.num_joints = static_cast<int32_t>(p.joint_names.size());
    m.joint_names = p.joint_names;
    m.num_segments = static_cast<int32_t>(p.segments.size());
    for (std::size_t i = 0; i < p.segments.size(); ++i) {
        const auto &s = p.segments[i];
        brace::segment_t seg{};
        seg.utime = now;
        seg.segment_id = static_cast<int32_t>(i);
        seg.plan_id = static_cast<int32_t>(plan_id & 0x7fffffff);
        seg.num_joints = static_cast<int8_t>(s.position.size());
        for (std::size_t j = 0; j < s.position.size() && j < 8; ++j) {
            seg.position[j] = static_cast<float>(s.position[j]);
            seg.max_velocity[j] = j < s.max_velocity.size() ? static_cast<float>(s.max_velocity[j]) : 0.0f;
            seg.max_acceleration[j] = j < s.max_acceleration.size() ? static_cast<float>(s.max_acceleration[j]) : 0.0f;
            seg.max_jerk[j] = j < s.max_jerk.size() ? static_cast<float>(s.max_jerk[j]) : 0.0f;
            seg.start_position[j] = j < s.start_position.size() ? static_cast<float>(s.start_position[j]) : 0.0f;
        }
        seg.min_duration = static_cast<float>(s.min_duration);
        seg.waypoint = static_cast<int16_t>(s.waypoint); // a waypoint motion flows through its waypoints
        seg.blend_tolerance = static_cast<float>(s.blend_tolerance);
        m.segments.push_back(seg);
    }
    m.num_steps = static_cast<int32_t>(p.steps.size());
    for (const auto &st : p.steps) {
        m.step_names.push_back(st.name);
        m.step_first_segment.push_back(st.first_segment);
    }
    return m;
}

cv::Mat labelled(const cv::Mat &img, const std::string &text, int width) {
    cv::Mat out;
    cv::resize(img, out, cv::Size(width, img.rows * width / img.cols), 0, 0, cv::INTER_AREA);
    if (out.channels() == 1)
        cv::cvtColor(out, out, cv::COLOR_GRAY2BGR);
    cv::rectangle(out, cv::Point(0, 0), cv::Point(out.cols, 26), cv::Scalar(0, 0, 0), cv::FILLED);
    cv::putText(out, text, cv::Point(8, 19), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    return out;
}

// original | background subtracted | components, above the grasp sequence and final configuration
void write_pipeline_png(const std::string &path, const cv::Mat &image, const cv::Mat &mask,
                        const std::vector<vision::Component> &comps, const std::string &sequence_png) {
    const int w = 640;
    cv::Mat subtracted = cv::Mat::zeros(image.size(), image.type());
    image.copyTo(subtracted, mask);
    cv::Mat top;
    cv::hconcat(
        std::vector<cv::Mat>{labelled(image, "camera image", w), labelled(subtracted, "background subtracted", w),
                             labelled(vision::draw_overlay(image, mask, comps), "components, contours, normals", w)},
        top);
    cv::Mat sequence = cv::imread(sequence_png, cv::IMREAD_COLOR);
    cv::Mat out = top;
    if (!sequence.empty()) {
        cv::Mat seq = labelled(sequence, "grasp sequence and final configuration", top.cols);
        cv::vconcat(top, seq, out);
    }
    vision::write_png_atomic(path, out);
}

// One frame from a camera (the first frames of many webcams are dark: skip a few).
cv::Mat grab_frame(int index) {
    cv::VideoCapture cap(index);
    if (!cap.isOpened()) {
        throw std::runtime_error("cannot open camera " + std::to_string(index) +
                                 " (no such device or in use); check --camera or use --scene DIR");
    }
    cv::Mat frame;
    for (int i = 0; i < 5; ++i)
        cap.read(frame);
    if (frame.empty())
        throw std::runtime_error("camera " + std::to_string(index) + " gave no frame; check the camera");
    return frame;
}

struct StatusFollower {
    int64_t plan_id = 0;
    bool have = false;
    brace::plan_status_t last;
    void on(const lcm::ReceiveBuffer *, const std::string &, const brace::plan_status_t *m) {
        if (m->plan_id == plan_id) {
            last = *m;
            have = true;
        }
    }
};

// A plan state as brace run prints it: its plan_status_t name (generated from the .lcm) in lower case.
std::string state_name(int8_t s) {
    const char *name = brace_plan_status_t_name(s);
    if (name == nullptr) {
        return "state " + std::to_string(s);
    }
    std::string lower(name);
    for (char &ch : lower) {
        ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    }
    return lower;
}

// Redrawn in place on a terminal; into a log (not a tty) one line per change, so that the log stays
// readable and the final error is not buried under thousands of identical bars.
void progress_bar(const brace::plan_status_t &s) {
    static int last_done = -1, last_state = -1;
    if (s.segments_done == last_done && s.state == last_state) {
        return;
    }
    last_done = s.segments_done;
    last_state = s.state;
    const bool tty = isatty(fileno(stderr)) != 0;
    const int width = 40;
    const int filled = static_cast<int>(std::lround(std::clamp(static_cast<double>(s.progress), 0.0, 1.0) * width));
    std::fprintf(stderr, "%s[%s%s] %3d%% %d/%d segments, %s%s", tty ? "\r" : "",
                 std::string(static_cast<std::size_t>(filled), '#').c_str(),
                 std::string(static_cast<std::size_t>(width - filled), '.').c_str(), static_cast<int>(s.progress * 100),
                 s.segments_done, s.num_segments, state_name(s.state).c_str(), tty ? "   " : "\n");
}

// The command line, every usage error found before anything is read.
struct RunArgs {
    bool help = false;
    std::optional<long> camera;
    fs::path scene_dir, out;
    std::string bg_path, calib_path, spec_path, lcm_url, arm_path, model_path;
    std::optional<std::string> fov;
    std::optional<vision::BgMethod> method;
    bool execute = false, refine = true;
    bool interactive = false;                      // the spec from pairing by clicks (brace pair)
    std::vector<std::pair<double, double>> clicks; // ... headless, in order
    double timeout_s = 300.0;
    PlanOptions plan;
    int64_t plan_id = 0;
};

RunArgs parse_run_args(const std::vector<std::string> &args) {
    Options o(std::vector<std::string>(args.begin() + 1, args.end()),
              {"--scene", "--camera", "--fov", "--bg", "--calib", "--spec", "--out", "--lcm-url", "--arm", "--model",
               "--plan-id", "--timeout", "--depth", "--cell", "--arm-base", "--method", "--click"},
              {"--execute", "--no-refine", "--place-arm", "--interactive"});
    RunArgs a;
    a.help = o.help();
    if (a.help)
        return a;
    if (!o.positional().empty())
        throw UsageError("unexpected argument '" + o.positional().front() + "'");
    a.camera = o.integer("--camera");
    if (a.camera.has_value() == o.get("--scene").has_value())
        throw UsageError("give exactly one of --scene DIR and --camera N");
    for (const auto &c : o.all("--click"))
        a.clicks.push_back(Options::parse_pair("--click", c));
    a.interactive = o.flag("--interactive") || !a.clicks.empty();
    if (a.interactive && o.get("--spec"))
        throw UsageError("--interactive and --click make the spec by clicks: leave out --spec");
    if (a.camera && !o.get("--spec") && !a.interactive)
        throw UsageError("--camera needs --spec (the assembly spec in table mm) or --interactive");
    a.scene_dir = a.camera ? fs::path("camera" + std::to_string(*a.camera)) : fs::path(*o.get("--scene"));
    a.bg_path = o.required("--bg");
    a.calib_path = o.required("--calib");
    a.out = o.get("--out").value_or("out/run");
    a.spec_path = o.get("--spec").value_or((a.scene_dir / "spec.json").string());
    a.execute = o.flag("--execute");
    a.timeout_s = o.number("--timeout").value_or(300.0);
    if (!(a.timeout_s > 0))
        throw UsageError("--timeout must be a positive number of seconds");
    a.plan.depth = static_cast<int>(o.integer("--depth").value_or(2));
    if (a.plan.depth < 0 || a.plan.depth > 6)
        throw UsageError("--depth is 0..6");
    base_options(o, a.plan);
    a.plan_id = o.integer("--plan-id")
                    .value_or(std::chrono::duration_cast<std::chrono::microseconds>(
                                  std::chrono::system_clock::now().time_since_epoch())
                                  .count());
    a.fov = o.get("--fov");
    a.refine = !o.flag("--no-refine");
    if (auto m = o.get("--method"); m && !(a.method = vision::parse_bg_method(*m)))
        throw UsageError("--method is shading or original");
    a.lcm_url = o.get("--lcm-url").value_or("");
    a.arm_path = o.get("--arm").value_or("");
    a.model_path = o.get("--model").value_or("");
    return a;
}

struct RunInputs {
    cv::Mat image, fov;
    vision::BgModelFile model;
    calib::Calibration cal;
    RunSpec spec;
    Planning planning;
};

// Every input file, read before anything is written so that bad input leaves no output behind; the
// time of each into ms.
RunInputs load_inputs(const RunArgs &a, Timings &ms) {
    const cv::Mat image = timed(ms, "load: image", [&] {
        return a.camera ? grab_frame(static_cast<int>(*a.camera))
                        : must(vision::read_colour_image(scene_image_path(a.scene_dir)));
    });
    const cv::Mat fov = timed(ms, "load: field of view", [&] {
        const std::string path = a.fov.value_or(a.camera ? "" : (a.scene_dir / "fov.png").string());
        return !path.empty() && (a.fov || fs::exists(path)) ? must(vision::read_mask(path, image.size())) : cv::Mat();
    });
    // a braced list is evaluated left to right: the files are read (and fail) in this order
    return RunInputs{
        image,
        fov,
        timed(ms, "load: background model", [&] { return must(vision::load_bg_model_file(a.bg_path)); }),
        timed(ms, "load: calibration", [&] { return must(calib::load_calibration(a.calib_path)); }),
        timed(ms, "load: assembly spec", [&] { return a.interactive ? RunSpec{} : load_run_spec(a.spec_path); }),
        timed(ms, "load: arm and grasp model", [&] { return load_planning(a.arm_path, a.model_path); })};
}

// What the camera saw: the foreground mask and its components in table coordinates.
struct Perception {
    cv::Mat mask;
    vision::ComponentOptions copt;
    std::vector<vision::Component> comps;
};

Perception perceive(const RunArgs &a, const RunInputs &in, Timings &timings) {
    Perception p;
    auto t = Clock::now();
    const SeeOptions see{a.method, a.bg_path, a.refine,
                         a.camera ? a.scene_dir.string() : scene_image_path(a.scene_dir)};
    p.mask = segment_image(in.model, in.image, in.fov, see);
    timings["background subtraction"] = ms_since(t);

    t = Clock::now();
    p.copt.obstacle_id = in.spec.obstacle;
    if (!in.spec.obstacle)
        p.copt.obstacle_table_mm = in.spec.obstacle_table_mm;
    p.comps = table_components(p.mask, in.cal, p.copt);
    timings["components and contours"] = ms_since(t);
    return p;
}

// --interactive: the spec from clicks on this frame, as brace pair makes it (written to OUT/spec.json,
// with OUT/pairing.png); the chosen obstacle is marked among the components.
RunSpec spec_by_clicks(const RunArgs &a, const RunInputs &in, Perception &p) {
    const std::string source = a.camera ? a.scene_dir.string() : scene_image_path(a.scene_dir);
    Seen s{in.image, p.mask, in.cal, p.comps, {}, 0};
    seen_objects(s, p.copt, source);
    const PairingAnswer ans =
        pair_by_clicks(s, PairingRequest{a.clicks, false, false, std::nullopt}, "paired for brace run: " + source);
    for (auto &c : p.comps)
        c.obstacle = c.id == ans.spec.obstacle;
    fs::create_directories(a.out);
    calib::write_file_atomic((a.out / "spec.json").string(), pairing_spec_json(ans, source));
    calib::write_file_atomic((a.out / "pairing.png").string(), vision::encode_png(ans.picture));
    RunSpec r;
    r.pairs = ans.spec.pairs;
    r.inserted = ans.spec.inserted;
    r.receiving = ans.spec.receiving;
    r.obstacle = ans.spec.obstacle;
    r.obstacle_table_mm = ans.obstacle_table_mm;
    return r;
}

// The planner's objects of the components, as brace plan makes them from the components.json that
// brace run writes (the same rounded table mm), without the file's round trip.
std::vector<assembly::Object> planner_objects(const RunInputs &in, const Perception &seen,
                                              const std::string &comps_path) {
    std::vector<assembly::ComponentOutline> outlines;
    for (const auto &c : seen.comps) {
        assembly::ComponentOutline o{c.id, c.obstacle, {}};
        o.table_mm.reserve(c.contour_table_mm.size());
        for (const auto &p : c.contour_table_mm)
            o.table_mm.push_back(vision::quantised(p, vision::kComponentsQuantum));
        outlines.push_back(std::move(o));
    }
    return must(assembly::objects_from_components(outlines, comps_path, 0.001, in.planning.arm.gripper.finger_width));
}

// The planner's scene of the components, with the spec resolved onto its objects.
assembly::Scene resolve_scene(const RunArgs &a, const RunInputs &in, const Perception &seen,
                              const std::string &comps_path) {
    assembly::Scene scene;
    scene.id = a.scene_dir.filename().string();
    scene.objects = planner_objects(in, seen, comps_path);
    scene.image = scene_image_path(a.scene_dir);
    for (const auto &c : seen.comps) {
        if (c.obstacle)
            scene.obstacle = c.id;
    }
    if (scene.obstacle == 0)
        throw std::runtime_error("the support obstacle is not among the components; check obstacle_table in " +
                                 a.spec_path);
    const RunSpec &spec = in.spec;
    scene.spec.obstacle = scene.obstacle;
    scene.spec.pairs = spec.pairs;
    scene.spec.inserted =
        spec.inserted.value_or(object_at(scene.objects, spec.pairs[0].inserted, "the inserted point"));
    scene.spec.receiving =
        spec.receiving.value_or(object_at(scene.objects, spec.pairs[0].receiving, "the receiving point"));
    if (scene.spec.inserted == scene.spec.receiving) {
        throw std::runtime_error("the spec's inserted and receiving points lie on one component (" +
                                 std::to_string(scene.spec.inserted) +
                                 "); the objects touch in the image or the points are wrong");
    }
    return scene;
}

// The LCM side of a run: BRACE_PLAN out, braced's BRACE_PLAN_STATUS for this plan back.
class PlanChannel {
public:
    PlanChannel(const std::string &url, int64_t plan_id) : lc_(url) {
        if (!lc_.good())
            throw std::runtime_error("cannot open LCM (" + (url.empty() ? std::string("default URL") : url) +
                                     "); check --lcm-url and the multicast route (brace-lcm-env)");
        follower_.plan_id = plan_id;
        lc_.subscribe("BRACE_PLAN_STATUS", &StatusFollower::on, &follower_);
    }

    void publish(const arm::Plan &plan) {
        const brace::plan_t msg = to_lcm(plan, follower_.plan_id);
        if (lc_.publish("BRACE_PLAN", &msg) != 0)
            throw std::runtime_error("cannot publish BRACE_PLAN on LCM");
    }

    // Follows the plan's status with a progress bar until it ends or timeout_s pass; the last status.
    std::optional<brace::plan_status_t> follow(double timeout_s) {
        const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
        while (Clock::now() < deadline) {
            lc_.handleTimeout(50);
            if (!follower_.have) {
                // braced may have missed a publication made before it subscribed: nothing to do but wait
                continue;
            }
            progress_bar(follower_.last);
            const int8_t state = follower_.last.state;
            if (state == brace::plan_status_t::DONE || state == brace::plan_status_t::FAILED ||
                state == brace::plan_status_t::DUPLICATE || state == brace::plan_status_t::REJECTED) {
                break;
            }
        }
        if (isatty(fileno(stderr)) != 0)
            std::fprintf(stderr, "\n"); // end the redrawn bar
        if (!follower_.have)
            return std::nullopt;
        return follower_.last;
    }

private:
    lcm::LCM lc_;
    StatusFollower follower_;
};

// How the run ended: "published" without --execute, else what braced said.
struct Outcome {
    std::string status = "published";
    bool executed = false;
};

Outcome execution_outcome(const std::optional<brace::plan_status_t> &last) {
    Outcome r;
    if (!last) {
        r.status = "no answer from braced";
        return r;
    }
    r.status = state_name(last->state);
    if (!last->reason.empty())
        r.status += ": " + last->reason;
    r.executed = last->state == brace::plan_status_t::DONE;
    return r;
}

void print_planned(int64_t plan_id, const Planned &planned) {
    std::printf(
        "plan %lld: %zu moves, %zu segments, simulated final pair error %.3f mm (%s); published on BRACE_PLAN\n",
        static_cast<long long>(plan_id), planned.result.moves.size(), planned.plan.segments.size(),
        planned.simulation.pair_error_m * 1000,
        planned.simulation.within_tolerance ? "within tolerance" : "OUT OF TOLERANCE");
    std::fflush(stdout);
}

// run.json, the stage timings on stdout and, with --execute, how it went (a failure throws).
void report(const RunArgs &a, const Planned &planned, const Outcome &outcome, const Timings &timings) {
    nlohmann::ordered_json run_json = {
        {"version", 1},
        {"plan_id", a.plan_id},
        {"scene", a.scene_dir.string()},
        {"moves", planned.result.moves.size()},
        {"segments", planned.plan.segments.size()},
        {"status", outcome.status},
        {"executed", outcome.executed},
        {"simulation",
         {{"within_tolerance", planned.simulation.within_tolerance},
          {"final_error_m", planned.simulation.final_error_m},
          {"final_error_rad", planned.simulation.final_error_rad},
          {"pair_error_m", planned.simulation.pair_error_m}}},
        {"timings_ms", timings},
    };
    calib::write_file_atomic((a.out / "run.json").string(), run_json.dump(2) + "\n");
    for (const auto &[k, v] : timings.items())
        std::printf("  %-34s %8.1f ms\n", k.c_str(), v.get<double>());
    if (a.execute) {
        std::printf("execution: %s\n", outcome.status.c_str());
        if (!outcome.executed) {
            throw std::runtime_error("the plan was not carried out (" + outcome.status +
                                     "); see braced's log and BRACE_FAULT");
        }
    }
}

void write_components(const RunArgs &a, const RunInputs &in, const Perception &seen, const std::string &path) {
    calib::write_file_atomic(
        path, vision::components_to_json(seen.comps, seen.copt, scene_image_path(a.scene_dir), in.image.size()));
}

// The scene's plan, each stage timed ("assembly plan" and its parts, the planner's own search apart);
// when there is none, components.json is written for the diagnosis before the error is thrown.
Planned plan_stage(const RunArgs &a, const RunInputs &in, const Perception &seen, assembly::Scene &scene,
                   Timings &timings) {
    const std::string comps_path = (a.out / "components.json").string();
    const auto t = Clock::now();
    timings["assembly plan"] = 0.0; // the total, first in the summary
    Planned planned;
    try {
        scene = timed(timings, "plan: scene from components", [&] { return resolve_scene(a, in, seen, comps_path); });
        planned = plan_assembly(in.planning, scene, a.plan, "assemble " + scene.id);
        timings["plan: planner search"] = planned.ms.planner;
        timings["plan: simulation check"] = planned.ms.simulation;
        timings["plan: arm motions"] = planned.ms.arm_motions;
        if (!planned.result.ok)
            throw std::runtime_error(no_plan_message(scene, planned.result));
    } catch (...) {
        write_components(a, in, seen, comps_path);
        throw;
    }
    timings["assembly plan"] = ms_since(t);
    return planned;
}

void write_plan(const RunArgs &a, const Planned &planned) {
    calib::write_file_atomic((a.out / "plan.json").string(),
                             planner::plan_json(planned.problem, planned.result, planned.simulation, planned.plan));
}

// BRACE_PLAN out, and the channel that follows its status; when LCM cannot be opened, plan.json (for
// brace-send-plan) and components.json are written before the error is thrown.
std::unique_ptr<PlanChannel> publish_plan(const RunArgs &a, const RunInputs &in, const Perception &seen,
                                          const Planned &planned) {
    try {
        auto channel = std::make_unique<PlanChannel>(a.lcm_url, a.plan_id);
        channel->publish(planned.plan);
        return channel;
    } catch (...) {
        write_plan(a, planned);
        write_components(a, in, seen, (a.out / "components.json").string());
        throw;
    }
}

int run(const std::vector<std::string> &args) {
    const RunArgs a = parse_run_args(args);
    if (a.help) {
        std::printf("%s", kHelp);
        return 0;
    }
    // OpenCV's work here is a few ms at a time: waking its worker threads costs more than it saves,
    // and on a busy machine a woken worker waits for a core while the stage waits for it.
    cv::setNumThreads(1);
    Timings timings;
    const auto t_start = Clock::now();
    const double cpu_start = cpu_ms();
    auto t = Clock::now();
    timings["load inputs"] = 0.0; // the total, first in the summary
    RunInputs in = load_inputs(a, timings);
    timings["load inputs"] = ms_since(t);
    Perception seen = perceive(a, in, timings);
    if (a.interactive)
        in.spec = spec_by_clicks(a, in, seen); // the image -> plan time then includes the clicking

    fs::create_directories(a.out);
    assembly::Scene scene;
    const Planned planned = plan_stage(a, in, seen, scene, timings);
    const std::string seq_path = (a.out / "sequence.png").string();
    t = Clock::now();
    const auto channel = publish_plan(a, in, seen, planned);
    timings["publish plan"] = ms_since(t);
    timings["image -> plan published"] = ms_since(t_start);
    timings["image -> plan published, CPU"] = cpu_ms() - cpu_start;

    // the files and pictures after publishing: they are for people, the arm need not wait for them
    t = Clock::now();
    write_plan(a, planned);
    write_components(a, in, seen, (a.out / "components.json").string());
    timings["plan.json and components.json"] = ms_since(t);
    t = Clock::now();
    planner::write_sequence_png(planned.problem, planned.result, planned.simulation, seq_path);
    write_pipeline_png((a.out / "pipeline.png").string(), in.image, seen.mask, seen.comps, seq_path);
    timings["pictures"] = ms_since(t);
    print_planned(a.plan_id, planned);

    Outcome outcome;
    if (a.execute) {
        t = Clock::now();
        const auto last = channel->follow(a.timeout_s);
        timings["execution on the arm"] = ms_since(t);
        outcome = execution_outcome(last);
    }
    report(a, planned, outcome, timings);
    return planned.simulation.within_tolerance ? 0 : 1;
}

} // namespace

BRACE_COMMAND("run", "the end-to-end pipeline: image -> components -> assembly -> plan -> BRACE_PLAN (--execute)", run);

} // namespace brace::cli
