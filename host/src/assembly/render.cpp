// Pictures of a plan: the scene image (if any), then one top view per state (start, after every
// move), objects at their poses, the arm's base, the fingers (red), the hand's path with its finger
// line along it (the roll), and the third contact (blue) of each move.
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "brace/atomic_file.hpp"
#include "brace/planner.hpp"

namespace brace::planner {

namespace {

constexpr int kW = 640, kH = 420;

// Table metres -> panel pixels (y up), fitted to every outline and the arm's base.
struct View {
    Eigen::Vector2d lo = Eigen::Vector2d::Zero();
    double px_per_m = 1200;
    cv::Point operator()(const Eigen::Vector2d &m) const {
        return {static_cast<int>(std::lround(12 + (m.x() - lo.x()) * px_per_m)),
                static_cast<int>(std::lround(kH - 12 - (m.y() - lo.y()) * px_per_m))};
    }
};

View fit_view(const Problem &pb) {
    Eigen::AlignedBox2d box;
    for (const auto &o : pb.scene->objects) {
        for (const auto &p : o.polygon)
            box.extend(p);
    }
    box.extend(pb.placement.waist_table_m());
    const Eigen::Vector2d size = box.sizes().cwiseMax(1e-3);
    View v;
    v.px_per_m = std::min((kW - 24) / size.x(), (kH - 40) / size.y());
    v.lo = box.min();
    return v;
}

cv::Scalar colour_of(int id, int obstacle) {
    if (id == obstacle)
        return {110, 110, 110};
    static const cv::Scalar palette[] = {{200, 120, 40}, {40, 160, 220}, {80, 180, 80}, {180, 80, 180}, {60, 60, 200}};
    return palette[static_cast<std::size_t>(id) % 5];
}

// The finger line every 15 mm of the hand's travel (the roll turning it with the held object, or the
// waist without wrist rotate) and, with wrist rotate, the roll's angle at the grasp and the release.
void draw_finger_lines(cv::Mat &img, const View &to_px, const Problem &pb, const Move &m) {
    const double half = 0.5 * (m.finger2 - m.finger1).norm();
    double travelled = 0;
    Eigen::Vector2d last = 0.5 * (m.finger1 + m.finger2);
    for (const auto &h : hand_poses(pb.placement.waist_table_m(), m, 0.001, pb.arm->has_roll())) {
        travelled += (h.p - last).norm();
        last = h.p;
        if (travelled < 0.015)
            continue;
        travelled = 0;
        const Eigen::Vector2d d = half * Eigen::Vector2d(std::cos(h.yaw), std::sin(h.yaw));
        cv::line(img, to_px(h.p - d), to_px(h.p + d), {40, 40, 200}, 1, cv::LINE_AA);
    }
    if (!pb.arm->has_roll())
        return;
    const double grip = pb.arm->gripper.closed_at;
    const auto way = move_waypoints(pb, m, grip, grip);
    const auto q = move_joints(pb, way);
    if (!q)
        return;
    // The roll where the fingers close and where they open.
    std::size_t at_grasp = 0, at_release = 0;
    for (std::size_t k = 0; k < way.size(); ++k) {
        if (way[k].step.rfind("grasp", 0) == 0 && at_grasp == 0)
            at_grasp = k;
        if (way[k].step.rfind("release", 0) == 0)
            at_release = k;
    }
    const auto roll = static_cast<std::size_t>(pb.arm->roll);
    char b[96];
    std::snprintf(b, sizeof b, "wrist roll %+.0f -> %+.0f deg", (*q)[at_grasp][roll] * 180 / M_PI,
                  (*q)[at_release][roll] * 180 / M_PI);
    cv::putText(img, b, {8, 38}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {40, 40, 200}, 1, cv::LINE_AA);
}

// The slide's waypoints as the arm plan sends them (rings), and whether the hand stops at them: a
// flowing plan passes them moving (one waypoint motion per up to max_waypoints of them).
void draw_sent_waypoints(cv::Mat &img, const View &to_px, const Problem &pb, const Move &m) {
    const double grip = pb.arm->gripper.closed_at;
    const auto way = move_waypoints(pb, m, grip, grip);
    const auto q = move_joints(pb, way);
    if (!q)
        return;
    std::size_t n = 0;
    for (const std::size_t k : kept_waypoints(pb, way, *q)) {
        if (way[k].step.rfind("slide", 0) != 0)
            continue;
        cv::circle(img, to_px(way[k].hand.p), 3, {0, 120, 0}, 1, cv::LINE_AA);
        ++n;
    }
    const auto &mp = pb.options.motion;
    const std::size_t stops = mp.flow ? (n + mp.max_waypoints - 1) / static_cast<std::size_t>(mp.max_waypoints) : n;
    char b[96];
    std::snprintf(b, sizeof b, "slide: %zu waypoints, stops at %zu", n, stops);
    cv::putText(img, mp.flow && stops == 1 ? "slide: " + std::to_string(n) + " waypoints, no stop until the end" : b,
                {8, 56}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 120, 0}, 1, cv::LINE_AA);
}

cv::Mat panel(const Problem &pb, const View &to_px, const std::map<int, Pose2> &pose, const Move *m,
              const std::string &title) {
    cv::Mat img(kH, kW, CV_8UC3, cv::Scalar(235, 240, 235));
    for (const auto &o : pb.scene->objects) {
        std::vector<cv::Point> pts;
        for (const auto &p : o.polygon)
            pts.push_back(to_px(pose.at(o.id).apply(p)));
        const bool involved =
            o.id == pb.scene->spec.inserted || o.id == pb.scene->spec.receiving || o.id == pb.scene->obstacle;
        const cv::Scalar c = involved ? colour_of(o.id, pb.scene->obstacle) : cv::Scalar(190, 195, 190);
        cv::fillPoly(img, std::vector<std::vector<cv::Point>>{pts}, c * 0.5 + cv::Scalar(120, 120, 120), cv::LINE_AA);
        cv::polylines(img, pts, true, c, 1, cv::LINE_AA);
    }
    // The arm's base (the waist axis): without wrist rotate every held object turns about it.
    const Eigen::Vector2d base = pb.placement.waist_table_m();
    cv::circle(img, to_px(base), 7, {60, 60, 60}, 2, cv::LINE_AA);
    cv::drawMarker(img, to_px(base), {60, 60, 60}, cv::MARKER_CROSS, 10, 1, cv::LINE_AA);
    cv::putText(img, "arm", to_px(base) + cv::Point(10, 4), cv::FONT_HERSHEY_SIMPLEX, 0.4, {60, 60, 60}, 1,
                cv::LINE_AA);
    if (m) {
        const Pose2 f = m->to * m->from.inverse();
        // The fingertip centre's path: the planner's slides (waist slides about the base without wrist
        // rotate, straight lines with it).
        std::vector<cv::Point> hand;
        for (const auto &h : hand_poses(base, *m, 0.002, pb.arm->has_roll()))
            hand.push_back(to_px(h.p));
        cv::polylines(img, hand, false, {0, 0, 160}, 1, cv::LINE_AA);
        // The finger line at the grasp (thin) and at the release (thick): with wrist rotate the roll
        // turns it with the object.
        cv::line(img, to_px(m->finger1), to_px(m->finger2), {0, 0, 160}, 1, cv::LINE_AA);
        draw_finger_lines(img, to_px, pb, *m);
        draw_sent_waypoints(img, to_px, pb, *m);
        cv::line(img, to_px(f.apply(m->finger1)), to_px(f.apply(m->finger2)), {0, 0, 220}, 2, cv::LINE_AA);
        cv::circle(img, to_px(f.apply(m->finger1)), 4, {0, 0, 220}, -1, cv::LINE_AA);
        cv::circle(img, to_px(f.apply(m->finger2)), 4, {0, 0, 220}, -1, cv::LINE_AA);
        if (m->third_object)
            cv::circle(img, to_px(m->third), 4, {220, 60, 0}, -1, cv::LINE_AA);
    }
    cv::putText(img, title, {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {20, 20, 20}, 1, cv::LINE_AA);
    return img;
}

} // namespace

void write_sequence_png(const Problem &pb, const Result &r, const Simulation &sim, const std::string &path) {
    std::vector<cv::Mat> panels;
    if (!pb.scene->image.empty()) {
        cv::Mat im = cv::imread(pb.scene->image, cv::IMREAD_COLOR);
        if (!im.empty()) {
            cv::Mat small;
            cv::resize(im, small, cv::Size(kW, kH), 0, 0, cv::INTER_AREA);
            cv::putText(small, "camera image", {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {255, 255, 255}, 1, cv::LINE_AA);
            panels.push_back(small);
        }
    }
    std::map<int, Pose2> pose;
    for (const auto &o : pb.scene->objects)
        pose[o.id] = Pose2{};
    const View view = fit_view(pb);
    panels.push_back(panel(pb, view, pose, nullptr, "start"));
    for (std::size_t k = 0; k < r.moves.size(); ++k) {
        const auto &m = r.moves[k];
        pose[m.object] = m.to;
        const std::string t =
            "step " + std::to_string(k + 1) + ": " + m.purpose + " " + pb.scene->object(m.object)->name;
        panels.push_back(panel(pb, view, pose, &m, t));
    }
    char fin[128];
    std::snprintf(fin, sizeof fin, "final: %s, pair error %.2f mm",
                  sim.within_tolerance ? "assembled" : (r.ok ? "out of tolerance" : "no plan"),
                  sim.pair_error_m * 1000);
    panels.push_back(panel(pb, view, pose, nullptr, fin));
    const int cols = 3, rows = static_cast<int>((panels.size() + cols - 1) / cols);
    cv::Mat sheet(rows * kH, cols * kW, CV_8UC3, cv::Scalar(255, 255, 255));
    for (std::size_t i = 0; i < panels.size(); ++i) {
        panels[i].copyTo(sheet(cv::Rect(static_cast<int>(i % cols) * kW, static_cast<int>(i / cols) * kH, kW, kH)));
    }
    std::vector<unsigned char> buf;
    if (!cv::imencode(".png", sheet, buf))
        throw std::runtime_error("cannot encode " + path + " as PNG (OpenCV)");
    calib::write_file_atomic(path, std::string(buf.begin(), buf.end()));
}

} // namespace brace::planner
