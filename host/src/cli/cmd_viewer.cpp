// brace viewer: shows a camera stream or image files and publishes clicked points to BRACE_CLICKS.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <opencv2/highgui.hpp>
#include <opencv2/videoio.hpp>

#include "brace/clicks.hpp"
#include "brace/vision.hpp"
#include "command.hpp"
#include "options.hpp"

namespace brace::cli {
namespace {

using namespace brace::vision;

const char *kHelp = R"(usage: brace viewer (--camera N | --images GLOB) [--click U,V ...] [options]

Shows the camera stream or the images (when a display exists) and publishes every point the user
clicks to LCM as brace.click_t (left 1, middle 2, right 3; the key held last, e.g. "g"). Keys: n / space
next image, p previous, s saves the frame shown (with --save), q / Esc quit; any other key is
remembered for the next click.

  --camera N        OpenCV camera index
  --images GLOB     image files (sorted), or a video file
  --click U,V       publish this point for every image (or one camera frame) without a window;
                    repeatable (the headless path, used by scripts and tests)
  --key K           key field of --click points (default "")
  --button B        button field of --click points, 1..3 (default 1)
  --channel NAME    LCM channel (default BRACE_CLICKS)
  --save DIR        key s writes the frame shown to DIR/frame-NNN.png (the next free number): the
                    background frames for brace bg train, the image for brace calib capture
  --lcm-url URL     LCM provider (default: LCM's default or $LCM_DEFAULT_URL)
)";

std::int64_t now_us() {
    return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
        .count();
}

brace::click_t make_click(const std::string &source, cv::Size size, double u, double v, int button,
                          const std::string &key) {
    brace::click_t c;
    c.utime = now_us();
    c.source = source;
    c.image_width = size.width;
    c.image_height = size.height;
    c.u = u;
    c.v = v;
    c.button = static_cast<std::int8_t>(button);
    c.key = key;
    return c;
}

struct Frame {
    std::string source;
    cv::Mat image;
};

struct Window {
    ClickPublisher *pub = nullptr;
    const Frame *frame = nullptr;
    std::string key;
    std::string error;
};

void on_mouse(int event, int x, int y, int, void *user) {
    auto *w = static_cast<Window *>(user);
    int button = 0;
    if (event == cv::EVENT_LBUTTONDOWN)
        button = 1;
    if (event == cv::EVENT_MBUTTONDOWN)
        button = 2;
    if (event == cv::EVENT_RBUTTONDOWN)
        button = 3;
    if (button == 0 || w->frame == nullptr)
        return;
    const auto c = make_click(w->frame->source, w->frame->image.size(), x, y, button, w->key);
    w->error = w->pub->publish(c);
    std::printf("click %s %d %d button %d key '%s'\n", c.source.c_str(), x, y, button, w->key.c_str());
    std::fflush(stdout);
}

// Where the frames come from: every image file, or a camera read as it goes.
struct Source {
    std::vector<std::string> files;
    cv::VideoCapture cap;
    std::string cam_source;
};

void open_source(const Options &o, Source &src) {
    if (auto cam = o.integer("--camera")) {
        src.cam_source = "camera:" + std::to_string(*cam);
        if (!src.cap.open(static_cast<int>(*cam)))
            throw std::runtime_error("cannot open camera " + std::to_string(*cam) + " (not present or busy)");
    } else {
        src.files = must(expand_glob(*o.get("--images")));
    }
}

// An image file, or a video file's first frame.
Frame read_file(const std::string &path) {
    auto img = read_colour_image(path);
    if (img)
        return {path, *img};
    cv::VideoCapture video(path); // a video file: its first frame here; the window plays it
    cv::Mat f;
    if (!video.isOpened() || !video.read(f) || f.empty())
        throw std::runtime_error(img.error);
    return {path, f};
}

// The --click points and the fields they are published with.
struct ClickRequest {
    std::vector<std::pair<double, double>> points;
    int button = 1;
    std::string key;
};

// The headless path: one camera frame or every file, each of the points published on it.
void publish_clicks(Source &src, ClickPublisher &pub, const ClickRequest &req) {
    std::vector<Frame> frames;
    if (src.cap.isOpened()) {
        cv::Mat f;
        if (!src.cap.read(f) || f.empty())
            throw std::runtime_error("cannot read a frame from " + src.cam_source);
        frames.push_back({src.cam_source, f});
    }
    for (const auto &file : src.files)
        frames.push_back(read_file(file));
    for (const auto &fr : frames) {
        for (const auto &[u, v] : req.points) {
            if (u < 0 || v < 0 || u > fr.image.cols - 1 || v > fr.image.rows - 1) {
                throw std::runtime_error("click (" + std::to_string(u) + ", " + std::to_string(v) + ") is outside " +
                                         fr.source + " (" + std::to_string(fr.image.cols) + "x" +
                                         std::to_string(fr.image.rows) + ")");
            }
            const std::string err = pub.publish(make_click(fr.source, fr.image.size(), u, v, req.button, req.key));
            if (!err.empty())
                throw std::runtime_error(err);
            std::printf("published %s %g %g\n", fr.source.c_str(), u, v);
        }
    }
}

// The frame shown, as dir/frame-NNN.png with the next free number; its path.
std::string save_frame(const std::string &dir, const cv::Mat &image) {
    namespace fs = std::filesystem;
    std::error_code ec;
    fs::create_directories(dir, ec);
    for (int i = 1; i < 100000; ++i) {
        char name[32];
        std::snprintf(name, sizeof name, "frame-%03d.png", i);
        const fs::path path = fs::path(dir) / name;
        if (!fs::exists(path)) {
            write_png_atomic(path.string(), image);
            return path.string();
        }
    }
    throw std::runtime_error(dir + " holds 99999 frames already; give another --save folder");
}

// The window until q or Esc: clicks are published by on_mouse, keys page through the files, s saves.
int show_window(Source &src, ClickPublisher &pub, const std::string &save_dir) {
    const std::string win = "brace viewer";
    cv::namedWindow(win, cv::WINDOW_AUTOSIZE);
    Window w;
    w.pub = &pub;
    cv::setMouseCallback(win, on_mouse, &w);
    std::size_t index = 0;
    Frame frame;
    if (!src.files.empty())
        frame = read_file(src.files[0]);
    for (;;) {
        if (src.cap.isOpened()) {
            cv::Mat f;
            if (!src.cap.read(f) || f.empty())
                throw std::runtime_error("camera stream ended (" + src.cam_source + ")");
            frame = {src.cam_source, f};
        }
        w.frame = &frame;
        cv::imshow(win, frame.image);
        const int key = cv::waitKey(src.cap.isOpened() ? 15 : 50);
        if (!w.error.empty())
            throw std::runtime_error(w.error);
        if (key < 0)
            continue;
        if (key == 'q' || key == 27)
            return 0;
        const std::size_t n = src.files.size();
        if (key == 's' && !save_dir.empty()) {
            std::printf("saved %s\n", save_frame(save_dir, frame.image).c_str());
            std::fflush(stdout);
        } else if ((key == 'n' || key == ' ') && n != 0) {
            index = (index + 1) % n;
            frame = read_file(src.files[index]);
        } else if (key == 'p' && n != 0) {
            index = (index + n - 1) % n;
            frame = read_file(src.files[index]);
        } else {
            w.key = std::string(1, static_cast<char>(key & 0xFF));
        }
    }
}

int viewer(const std::vector<std::string> &args) {
    Options o(std::vector<std::string>(args.begin() + 1, args.end()),
              {"--camera", "--images", "--click", "--key", "--button", "--channel", "--lcm-url", "--save"}, {});
    if (o.help()) {
        std::fputs(kHelp, stdout);
        return 0;
    }
    if (!o.positional().empty())
        throw UsageError("unexpected argument '" + o.positional().front() + "'");
    if (o.get("--camera").has_value() == o.get("--images").has_value())
        throw UsageError("give --camera N or --images GLOB");
    ClickRequest req;
    req.button = static_cast<int>(o.integer("--button").value_or(1));
    if (req.button < 1 || req.button > 3)
        throw UsageError("--button must be 1, 2 or 3");
    for (const auto &c : o.all("--click"))
        req.points.push_back(Options::parse_pair("--click", c));
    req.key = o.get("--key").value_or("");
    if (req.points.empty() && !display_available()) {
        throw std::runtime_error(
            "no display to show the viewer (DISPLAY is not set); use --click U,V to publish points without a window");
    }
    Source src;
    open_source(o, src);
    auto pub = must(ClickPublisher::open(o.get("--lcm-url").value_or(""), o.get("--channel").value_or(kClickChannel)));
    if (req.points.empty())
        return show_window(src, *pub, o.get("--save").value_or(""));
    publish_clicks(src, *pub, req);
    return 0;
}

BRACE_COMMAND("viewer", "show a camera or images and publish clicked points to LCM BRACE_CLICKS", viewer);

} // namespace
} // namespace brace::cli
