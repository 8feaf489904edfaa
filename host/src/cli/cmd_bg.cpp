// brace bg train | show: the background model's configuration utility (see brace/bg_model.hpp).
#include <cstdio>
#include <cstdlib>
#include <opencv2/highgui.hpp>
#include <stdexcept>

#include "brace/vision.hpp"
#include "command.hpp"
#include "options.hpp"

namespace brace::cli {
namespace {

using namespace brace::vision;

const char *kTrainHelp =
    R"(usage: brace bg train --images GLOB [--masks GLOB] -o model.yml [--bins N] [--threshold T] [--no-window]

Trains the background colour model from background images (nothing but the empty table in view).

  --images GLOB    background images (8-bit colour), e.g. 'data/scenes/background/[0-9]*.png'
  --masks GLOB     field-of-view masks (255 = use the pixel): one mask for every image, or one per
                   image (matched in sorted order); default: every pixel
  -o, --output F   model file to write (YAML, versioned, checksummed; written atomically)
  --bins N         histogram bins per colour channel, 1..256 (default 32)
  --threshold T    foreground when the model's value exp(-d^2/2) is below T, 0 < T < 1 (d: Mahalanobis
                   distance of the colour). Default: automatic (2.5 x the Mahalanobis radius that
                   holds all but 1e-4 of the training pixels). With a display and no --threshold, a window
                   shows the mask of the first image live with a slider; Enter accepts, Esc cancels.
  --preview IMAGE  the image the live window segments (default: the first training image)
  --no-window      never open a window
)";

const char *kShowHelp = R"(usage: brace bg show model.yml [-o picture.png]

Prints the model (bins, pixels, mean, covariance, threshold) and draws a picture of it: per channel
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

int train(const std::vector<std::string> &args) {
    Options o(args, {"--images", "--masks", "--output", "--bins", "--threshold", "--preview"}, {"--no-window"},
              {{"-o", "--output"}});
    if (o.help()) {
        std::fputs(kTrainHelp, stdout);
        return 0;
    }
    if (!o.positional().empty())
        throw UsageError("unexpected argument '" + o.positional().front() + "'");
    const std::string out = o.required("--output");
    const int bins = static_cast<int>(o.integer("--bins").value_or(kDefaultBins));
    const auto threshold = o.number("--threshold");
    if (const auto why = bg_params_problem(bins, threshold); !why.empty())
        throw UsageError(why);
    const auto images = must(expand_glob(o.required("--images")));
    std::vector<std::string> masks;
    if (auto mg = o.get("--masks")) {
        masks = must(expand_glob(*mg));
        if (masks.size() != 1 && masks.size() != images.size()) {
            throw std::runtime_error("--masks matches " + std::to_string(masks.size()) + " files for " +
                                     std::to_string(images.size()) + " images (give one mask, or one per image)");
        }
    }
    BgHistogram hist(bins);
    cv::Mat first;
    for (std::size_t i = 0; i < images.size(); ++i) {
        const cv::Mat img = must(read_colour_image(images[i]));
        cv::Mat mask;
        if (!masks.empty())
            mask = must(read_mask(masks.size() == 1 ? masks[0] : masks[i], img.size()));
        auto added = hist.add(img, mask);
        if (!added)
            throw std::runtime_error(images[i] + ": " + added.error);
        if (first.empty())
            first = img;
    }
    BgModel model = must(fit_bg_model(hist, threshold.value_or(0)));
    if (!threshold && display_available() && !o.flag("--no-window")) {
        const cv::Mat preview = o.get("--preview") ? must(read_colour_image(*o.get("--preview"))) : first;
        auto t = pick_threshold(model, preview);
        if (!t)
            throw std::runtime_error("threshold not chosen (cancelled in the window); nothing written");
        model.threshold = *t;
        model.threshold_auto = false;
    }
    save_bg_model(out, model);
    std::printf("trained %s from %zu images, %llu pixels, %d bins/channel\n", out.c_str(), images.size(),
                static_cast<unsigned long long>(model.pixels), model.bins);
    std::printf("mean BGR %.2f %.2f %.2f; sd %.2f %.2f %.2f\n", model.mean(0), model.mean(1), model.mean(2),
                std::sqrt(model.cov(0, 0)), std::sqrt(model.cov(1, 1)), std::sqrt(model.cov(2, 2)));
    std::printf("threshold %.6g (%s): foreground beyond Mahalanobis distance %.3f\n", model.threshold,
                model.threshold_auto ? "auto" : "user", BgModel::distance_of(model.threshold));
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
    const BgModel m = must(load_bg_model(o.positional()[0]));
    const cv::Mat pic = plot_bg_model(m);
    if (auto out = o.get("--output"))
        write_png_atomic(*out, pic);
    std::printf("model %s: version %d, %d bins/channel, %llu training pixels\n", o.positional()[0].c_str(),
                kBgModelVersion, m.bins, static_cast<unsigned long long>(m.pixels));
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

BRACE_COMMAND("bg", "background colour model: train from background images, show", bg);

} // namespace
} // namespace brace::cli
