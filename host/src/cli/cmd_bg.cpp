// brace bg train | show: the background model's configuration utility (see brace/bg_method.hpp).
#include <cstdio>
#include <cstdlib>
#include <opencv2/highgui.hpp>
#include <stdexcept>

#include "brace/bg_method.hpp"
#include "brace/vision.hpp"
#include "command.hpp"
#include "options.hpp"

namespace brace::cli {
namespace {

using namespace brace::vision;

const char *kTrainHelp =
    R"(usage: brace bg train --images GLOB [--masks GLOB] -o model.yml [--method M] [--bins N] [--threshold T]
                      [--no-window]

Trains the background model from background images (nothing but the empty table in view).

  --images GLOB    background images (8-bit colour), e.g. 'data/scenes/background/[0-9]*.png'
  --masks GLOB     field-of-view masks (255 = use the pixel): one mask for every image, or one per
                   image (matched in sorted order); default: every pixel
  -o, --output F   model file to write (YAML, versioned, checksummed; written atomically)
  --method M       shading (default): the sheet's expected colour per 16 x 16 px cell and a test that
                   separates colour from illumination (black, white and grey objects, shadows, uneven
                   light); the file (version 2) also holds the original model, for brace segment
                   --method original. original: the original work's colour Gaussian alone (version 1)
  --bins N         the original model's histogram bins per colour channel, 1..256 (default 32)
  --threshold T    the original model's threshold: foreground when exp(-d^2/2) is below T, 0 < T < 1
                   (d: Mahalanobis distance of the colour). Default: automatic (2 x the Mahalanobis
                   radius that holds all but 1e-4 of the training pixels). With --method original, a
                   display and no --threshold, a window shows the mask of the first image live with a
                   slider; Enter accepts, Esc cancels.
  --preview IMAGE  the image the live window segments (default: the first training image)
  --no-window      never open a window
Frames that disagree with each other (the camera moved, something lay on the sheet) or differ in
size are refused, naming the frame; a frame lit much brighter or darker than the others, or by
light of another colour, is a warning.
)";

const char *kShowHelp = R"(usage: brace bg show model.yml [-o picture.png]

Prints the model: for the shading model its cells, tolerances and the training frames' brightness;
for the original model bins, pixels, mean, covariance, threshold, and a picture of it: per channel
the histogram marginal (bars), the Gaussian's marginal (curve) and the threshold's Mahalanobis radius
around the mean (lines). -o writes the picture as PNG; without -o it is shown when a display exists.
)";

// The live threshold picker: a slider over the Mahalanobis distance; returns the chosen threshold,
// or nothing when the user cancels.
std::optional<double> pick_threshold(const BgModel &model, const cv::Mat &preview) {
    const std::string win = "brace bg train: threshold (Enter accepts, Esc cancels)";
    cv::namedWindow(win, cv::WINDOW_NORMAL);
    int d10 = static_cast<int>(std::lround(BgModel::distance_of(model.threshold) * 10));
    cv::createTrackbar("distance x10", win, &d10, 300);
    for (;;) {
        const double t = std::exp(-0.5 * std::pow(std::max(d10, 1) / 10.0, 2));
        const cv::Mat mask = must(Segmenter(model, t).segment(preview, cv::Mat()));
        cv::imshow(win, draw_overlay(preview, mask, {}));
        const int key = cv::waitKey(50);
        if (key == 13 || key == 10) {
            cv::destroyWindow(win);
            return t;
        }
        if (key == 27) {
            cv::destroyWindow(win);
            return std::nullopt;
        }
    }
}

// The background images with their field-of-view masks, read and checked.
std::vector<TrainingFrame> read_frames(const Options &o) {
    const auto images = must(expand_glob(o.required("--images")));
    std::vector<std::string> masks;
    if (auto mg = o.get("--masks")) {
        masks = must(expand_glob(*mg));
        if (masks.size() != 1 && masks.size() != images.size()) {
            throw std::runtime_error("--masks matches " + std::to_string(masks.size()) + " files for " +
                                     std::to_string(images.size()) + " images (give one mask, or one per image)");
        }
    }
    std::vector<TrainingFrame> frames;
    for (std::size_t i = 0; i < images.size(); ++i) {
        const cv::Mat img = must(read_colour_image(images[i]));
        cv::Mat mask;
        if (!masks.empty())
            mask = must(read_mask(masks.size() == 1 ? masks[0] : masks[i], img.size()));
        frames.push_back({images[i], img, mask});
    }
    return frames;
}

// The original colour Gaussian of the frames; with a display and no threshold given, the threshold
// chosen in the live window (only when the file holds this model alone: `pick`).
BgModel train_original(const Options &o, const std::vector<TrainingFrame> &frames, bool pick) {
    const int bins = static_cast<int>(o.integer("--bins").value_or(kDefaultBins));
    const auto threshold = o.number("--threshold");
    BgHistogram hist(bins);
    for (const auto &f : frames) {
        auto added = hist.add(f.bgr, f.fov);
        if (!added)
            throw std::runtime_error(f.name + ": " + added.error);
    }
    BgModel model = must(fit_bg_model(hist, threshold.value_or(0)));
    if (pick && !threshold && display_available() && !o.flag("--no-window")) {
        const cv::Mat preview = o.get("--preview") ? must(read_colour_image(*o.get("--preview"))) : frames[0].bgr;
        auto t = pick_threshold(model, preview);
        if (!t)
            throw std::runtime_error("threshold not chosen (cancelled in the window); nothing written");
        model.threshold = *t;
        model.threshold_auto = false;
    }
    return model;
}

void print_original(const BgModel &m) {
    std::printf("original: mean BGR %.2f %.2f %.2f; sd %.2f %.2f %.2f\n", m.mean(0), m.mean(1), m.mean(2),
                std::sqrt(m.cov(0, 0)), std::sqrt(m.cov(1, 1)), std::sqrt(m.cov(2, 2)));
    std::printf("threshold %.6g (%s): foreground beyond Mahalanobis distance %.3f\n", m.threshold,
                m.threshold_auto ? "auto" : "user", BgModel::distance_of(m.threshold));
}

void print_shading(const ShadingModel &m) {
    std::printf("shading: %dx%d frames, %dx%d cells of %d px, from %d frames (brightness %.2f..%.2f of the cells' "
                "colours)\n",
                m.image_size.width, m.image_size.height, m.cols, m.rows, m.cell_px, m.frames, m.gain_min, m.gain_max);
    std::printf("background: brightness %.3f..%.3f of the local sheet, colour distortion <= sqrt(%.2f^2 + (%.3f "
                "brightness)^2)\n",
                m.tol.alpha_lo, m.tol.alpha_hi, m.tol.chroma_floor, m.tol.chroma_slope);
}

int train(const std::vector<std::string> &args) {
    Options o(args, {"--images", "--masks", "--output", "--method", "--bins", "--threshold", "--preview"},
              {"--no-window"}, {{"-o", "--output"}});
    if (o.help()) {
        std::fputs(kTrainHelp, stdout);
        return 0;
    }
    if (!o.positional().empty())
        throw UsageError("unexpected argument '" + o.positional().front() + "'");
    const std::string out = o.required("--output");
    const auto method = parse_bg_method(o.get("--method").value_or("shading"));
    if (!method)
        throw UsageError("--method is shading or original");
    const int bins = static_cast<int>(o.integer("--bins").value_or(kDefaultBins));
    if (const auto why = bg_params_problem(bins, o.number("--threshold")); !why.empty())
        throw UsageError(why);
    const auto frames = read_frames(o);
    BgModelFile file;
    file.original = train_original(o, frames, *method == BgMethod::Original);
    if (*method == BgMethod::Shading) {
        auto trained = must(train_shading_model(frames));
        for (const auto &w : trained.warnings)
            std::fprintf(stderr, "brace: warning: %s\n", w.c_str());
        file.shading = std::move(trained.model);
    }
    save_bg_model_file(out, file);
    std::printf("trained %s (%s, version %d) from %zu images, %llu pixels, %d bins/channel\n", out.c_str(),
                bg_method_name(*method), file.version(), frames.size(),
                static_cast<unsigned long long>(file.original.pixels), file.original.bins);
    if (file.shading)
        print_shading(*file.shading);
    print_original(file.original);
    return 0;
}

int show(const std::vector<std::string> &args) {
    Options o(args, {"--output"}, {}, {{"-o", "--output"}});
    if (o.help()) {
        std::fputs(kShowHelp, stdout);
        return 0;
    }
    if (o.positional().size() != 1)
        throw UsageError("expected one model file");
    const BgModelFile f = must(load_bg_model_file(o.positional()[0]));
    const BgModel &m = f.original;
    const cv::Mat pic = plot_bg_model(m);
    if (auto out = o.get("--output"))
        write_png_atomic(*out, pic);
    std::printf("model %s: version %d (%s), %d bins/channel, %llu training pixels\n", o.positional()[0].c_str(),
                f.version(), f.shading ? "shading and original" : "original", m.bins,
                static_cast<unsigned long long>(m.pixels));
    if (f.shading)
        print_shading(*f.shading);
    std::printf("mean BGR: %.3f %.3f %.3f\ncovariance:\n", m.mean(0), m.mean(1), m.mean(2));
    for (int r = 0; r < 3; ++r)
        std::printf("  %10.3f %10.3f %10.3f\n", m.cov(r, 0), m.cov(r, 1), m.cov(r, 2));
    std::printf("threshold %.6g (%s) = Mahalanobis distance %.3f\n", m.threshold, m.threshold_auto ? "auto" : "user",
                BgModel::distance_of(m.threshold));
    if (auto out = o.get("--output")) {
        std::printf("picture: %s\n", out->c_str());
    } else if (display_available()) {
        cv::imshow("brace bg show", pic);
        cv::waitKey(0);
    }
    return 0;
}

int bg(const std::vector<std::string> &args) {
    const std::string usage = "usage: brace bg train|show [options]; brace bg train --help, brace bg show --help\n";
    if (args.size() < 2 || args[1] == "--help" || args[1] == "-h") {
        if (args.size() < 2)
            throw UsageError("expected a subcommand, train or show");
        std::fputs(usage.c_str(), stdout);
        return 0;
    }
    const std::vector<std::string> rest(args.begin() + 2, args.end());
    if (args[1] == "train")
        return train(rest);
    if (args[1] == "show")
        return show(rest);
    throw UsageError("unknown subcommand '" + args[1] + "' (expected train or show)");
}

BRACE_COMMAND("bg", "background model: train from background images, show", bg);

} // namespace
} // namespace brace::cli
