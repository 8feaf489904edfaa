// brace calib capture: calibration by touching marks with the arm's fingertip (torque off) and
// clicking the same marks in the camera image; the window, or the headless click list.
#include "calib_capture.hpp"

#include <cstdio>
#include <deque>
#include <filesystem>
#include <optional>
#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>

#include "arm_watch.hpp"
#include "brace/calib.hpp"
#include "brace/click_t.hpp"
#include "brace/command_t.hpp"
#include "brace/scene_files.hpp"
#include "brace/vision.hpp"
#include "command.hpp"
#include "options.hpp"
#include "plan_pipeline.hpp"

namespace brace::cli {
namespace {

using calib::PointPair;
namespace fs = std::filesystem;

const char *kHelp = R"(usage: brace calib capture (--scene DIR | --image F) -o calib.yml [--arm F] [--cell F]
                          [--lcm-url URL] [--torque-off] [--click U,V ... | --lcm-clicks N] [--settle S]
                          [--wait S]

Calibration by touching marks: with the arm's torque off, move the fingertip onto a mark on the table
and hold it there; click the same mark in the camera image. braced reports the joint angles
(BRACE_ARM_STATE), forward kinematics gives the fingertip in the arm frame and the cell's arm base the
table point. A reading is refused, with the reason on screen and on stderr, while the torque is on or
the arm moves. Keys: Enter writes the calibration (4 marks or more, not in a line), u undoes the
last mark, q / Esc quits without writing. The homography through every mark is written atomically
with the marks, and the leave-one-out error (each mark predicted from the others; 5 marks or more)
is printed.

  --scene DIR     the camera image of the table (image.png or image.jpg in DIR); or --image F
  -o, --output F  calibration to write (as brace calib fit writes it)
  --arm F         arm model (default data/arm/reactor.yaml; braced must run with the same file)
  --cell F        the work cell: the arm's base on the table (default data/calib/cell.yaml);
                  or --arm-base X,Y,TH (mm, mm, rad)
  --lcm-url URL   LCM provider (default: $LCM_DEFAULT_URL, else LCM's default)
  --torque-off    send BRACE_COMMAND TORQUE_OFF first (hold the arm: it goes limp), and TORQUE_ON
                  when the capture ends, written or not (the arm holds where it is)
  --click U,V     headless: the image point of the next mark; repeatable. Each is taken once the
                  fingertip has come to rest (--settle S, default 0.5) away from the last mark,
                  within --wait S (default 30); any refusal is an error and nothing is written
  --lcm-clicks N  take N marks from clicks on BRACE_CLICKS (brace viewer, here or on the camera's
                  computer): each reading is taken when its click arrives, as in the window; a
                  refused click is said on stderr and not counted; --wait S without a click fails
)";

struct CaptureArgs {
    bool help = false, torque_off = false;
    fs::path image;
    std::string out, arm, lcm_url;
    PlanOptions base;
    std::vector<std::pair<double, double>> clicks;
    int lcm_clicks = 0; // marks to take from BRACE_CLICKS
    double settle_s = 0.5, wait_s = 30.0;
};

CaptureArgs parse_args(const std::vector<std::string> &args) {
    Options o(args,
              {"--scene", "--image", "--output", "--arm", "--cell", "--arm-base", "--lcm-url", "--click", "--settle",
               "--wait", "--lcm-clicks"},
              {"--torque-off"}, {{"-o", "--output"}});
    CaptureArgs a;
    if ((a.help = o.help()))
        return a;
    if (!o.positional().empty())
        throw UsageError("unexpected argument '" + o.positional().front() + "'");
    if (o.get("--scene").has_value() == o.get("--image").has_value())
        throw UsageError("give exactly one of --scene DIR and --image F");
    a.image = o.get("--scene") ? fs::path(scene_image_path(*o.get("--scene"))) : fs::path(*o.get("--image"));
    a.out = o.required("--output");
    a.arm = o.get("--arm").value_or("");
    a.lcm_url = o.get("--lcm-url").value_or("");
    a.torque_off = o.flag("--torque-off");
    for (const auto &c : o.all("--click"))
        a.clicks.push_back(Options::parse_pair("--click", c));
    a.lcm_clicks = static_cast<int>(o.integer("--lcm-clicks").value_or(0));
    if (o.get("--lcm-clicks") && (a.lcm_clicks < calib::kMinMarks || a.lcm_clicks > 100 || !a.clicks.empty()))
        throw UsageError("--lcm-clicks N takes 4 to 100 marks from BRACE_CLICKS, without --click");
    a.settle_s = o.number("--settle").value_or(a.settle_s);
    a.wait_s = o.number("--wait").value_or(a.wait_s);
    if (a.settle_s < kStillWindowS || a.settle_s > 60)
        throw UsageError("--settle is seconds from 0.3 to 60");
    if (a.wait_s <= 0 || a.wait_s > 3600)
        throw UsageError("--wait is seconds from 0 to 3600");
    base_options(o, a.base);
    return a;
}

// "mark 2: pixel (u, v) = table (x, y) mm", and the fingertip's height when it is known.
std::string mark_text(std::size_t i, const PointPair &p, std::optional<double> z_mm) {
    char b[200];
    std::snprintf(b, sizeof b, "mark %zu: pixel (%.1f, %.1f) = table (%.1f, %.1f) mm", i + 1, p.image_px.x(),
                  p.image_px.y(), p.table_mm.x(), p.table_mm.y());
    std::string s = b;
    if (z_mm) {
        std::snprintf(b, sizeof b, ", fingertip %.0f mm above the table", *z_mm);
        s += b;
    }
    return s;
}

// The headless path: each --click once the fingertip rests at a new place; a refusal throws.
std::vector<PointPair> take_given_clicks(const CaptureArgs &a, ArmWatch &w) {
    std::vector<PointPair> marks;
    using Clock = std::chrono::steady_clock;
    for (std::size_t i = 0; i < a.clicks.size(); ++i) {
        const std::string which = "mark " + std::to_string(i + 1) + ": ";
        const auto deadline = Clock::now() + std::chrono::duration<double>(a.wait_s);
        std::optional<Fingertip> got;
        while (!got && Clock::now() < deadline) {
            w.poll(50);
            if (w.torque_on())
                throw std::runtime_error(which + w.reading().error + "; nothing written");
            const auto r = w.reading();
            const bool away = marks.empty() || (r && (r->table_mm - marks.back().table_mm).norm() >= 10.0);
            if (r && away && w.still_for(a.settle_s))
                got = *r;
        }
        if (!got) {
            const auto r = w.reading();
            const std::string why = !r ? r.error
                                       : "the fingertip did not come to rest away from mark " + std::to_string(i) +
                                             " within " + std::to_string(static_cast<int>(a.wait_s)) +
                                             " s; move it onto the next mark and hold it still";
            throw std::runtime_error(which + why + "; nothing written");
        }
        marks.push_back({Eigen::Vector2d(a.clicks[i].first, a.clicks[i].second), got->table_mm});
        std::printf("%s\n", mark_text(i, marks.back(), got->z_mm).c_str());
        std::fflush(stdout);
    }
    return marks;
}

// Clicks from BRACE_CLICKS (brace viewer, perhaps on another computer), in arrival order.
class ClickInbox {
public:
    explicit ClickInbox(const std::string &url) : lc_(url) {
        if (!lc_.good())
            throw std::runtime_error("cannot open LCM for BRACE_CLICKS; check --lcm-url");
        lc_.subscribe("BRACE_CLICKS", &ClickInbox::on, this);
    }
    std::optional<brace::click_t> next() {
        while (lc_.handleTimeout(0) > 0) {
        }
        if (clicks_.empty())
            return std::nullopt;
        brace::click_t c = clicks_.front();
        clicks_.pop_front();
        return c;
    }

private:
    void on(const lcm::ReceiveBuffer *, const std::string &, const brace::click_t *c) { clicks_.push_back(*c); }
    lcm::LCM lc_;
    std::deque<brace::click_t> clicks_;
};

// The BRACE_CLICKS path: each click takes the reading when it arrives, as the window does; a
// refused click says why on stderr and the next one is waited for.
std::vector<PointPair> take_lcm_clicks(const CaptureArgs &a, ArmWatch &w, cv::Size image) {
    ClickInbox inbox(a.lcm_url);
    std::vector<PointPair> marks;
    std::printf("waiting for %d clicks on BRACE_CLICKS (brace viewer): fingertip on a mark, held still, click it\n",
                a.lcm_clicks);
    std::fflush(stdout);
    auto last = std::chrono::steady_clock::now();
    while (static_cast<int>(marks.size()) < a.lcm_clicks) {
        w.poll(20);
        for (auto c = inbox.next(); c; c = inbox.next()) {
            last = std::chrono::steady_clock::now();
            std::string why = c->image_width == image.width && c->image_height == image.height
                                  ? take_mark(marks, Eigen::Vector2d(c->u, c->v), w)
                                  : "the click is on a " + std::to_string(c->image_width) + "x" +
                                        std::to_string(c->image_height) + " image, not this one; click --image";
            if (!why.empty()) {
                std::fprintf(stderr, "brace: refused: mark not taken: %s\n", why.c_str());
                continue;
            }
            std::printf("%s\n", mark_text(marks.size() - 1, marks.back(), std::nullopt).c_str());
            std::fflush(stdout);
        }
        if (std::chrono::steady_clock::now() - last > std::chrono::duration<double>(a.wait_s)) {
            throw std::runtime_error("no click on BRACE_CLICKS for " + std::to_string(static_cast<int>(a.wait_s)) +
                                     " s (" + std::to_string(marks.size()) + " of " + std::to_string(a.lcm_clicks) +
                                     " marks); is brace viewer running with the same --lcm-url? nothing written");
        }
    }
    return marks;
}

// With --torque-off the arm goes limp for the capture and holds where it is again when the capture
// ends, written or not, so that the user can let go of it.
struct TorqueHold {
    ArmWatch *w = nullptr;
    TorqueHold() = default;
    TorqueHold(const TorqueHold &) = delete;
    TorqueHold &operator=(const TorqueHold &) = delete;
    ~TorqueHold() {
        if (w != nullptr)
            (void)w->command(brace::command_t::TORQUE_ON);
    }
};

} // namespace

std::string take_mark(std::vector<PointPair> &marks, const Eigen::Vector2d &px, const ArmWatch &w) {
    const auto r = w.reading();
    if (!r)
        return r.error;
    for (std::size_t i = 0; i < marks.size(); ++i) {
        if ((marks[i].table_mm - r->table_mm).norm() < calib::kSameMarkMm)
            return "the fingertip is still on mark " + std::to_string(i + 1) + "; move it onto another mark";
    }
    marks.push_back({px, r->table_mm});
    return "";
}

int calib_capture(const std::vector<std::string> &args) {
    const CaptureArgs a = parse_args(args);
    if (a.help) {
        std::fputs(kHelp, stdout);
        return 0;
    }
    const cv::Mat image = must(vision::read_colour_image(a.image.string()));
    for (const auto &[u, v] : a.clicks) {
        if (u < 0 || v < 0 || u >= image.cols || v >= image.rows) {
            char b[128];
            std::snprintf(b, sizeof b, "--click %g,%g is outside the %dx%d image", u, v, image.cols, image.rows);
            throw UsageError(b);
        }
    }
    const std::string arm_path = a.arm.empty() ? repo_path("data/arm/reactor.yaml") : a.arm;
    const arm::ArmModel model = must(arm::load_arm_model(arm_path));
    ArmWatch w(a.lcm_url, model, a.base.base);
    TorqueHold hold;
    if (a.torque_off) {
        if (const std::string why = w.command(brace::command_t::TORQUE_OFF); !why.empty())
            throw std::runtime_error(why);
        hold.w = &w;
    }
    const std::vector<PointPair> marks = !a.clicks.empty()  ? take_given_clicks(a, w)
                                         : a.lcm_clicks > 0 ? take_lcm_clicks(a, w, image.size())
                                                            : capture_window(image, w);
    const auto fitted = calib::fit_marks(marks);
    if (!fitted)
        throw std::runtime_error(fitted.error + "; nothing written");
    const calib::MarksFit &fit = *fitted;
    const calib::Reprojection &r = fit.held_out;
    if (r.count == 0) {
        std::printf("leave-one-out: not measured with %zu marks (a fifth mark measures it)\n", marks.size());
    } else {
        std::printf("leave-one-out over %d marks: image->table rms %.2f mm, max %.2f mm; table->image rms %.2f px, "
                    "max %.2f px\n",
                    r.count, r.rms_mm, r.max_mm, r.rms_px, r.max_px);
    }
    calib::save_calibration(a.out, fit.cal, fit.held_out, marks);
    std::printf("wrote %s (homography through %zu marks, arm base %s)\n", a.out.c_str(), marks.size(),
                a.base.base_source.c_str());
    return 0;
}

} // namespace brace::cli
