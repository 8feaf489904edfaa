// brace segment: foreground mask of an image through the background model, and its components.
#include <cstdio>
#include <limits>

#include "brace/atomic_file.hpp"
#include "brace/bg_method.hpp"
#include "brace/vision.hpp"
#include "command.hpp"
#include "options.hpp"

namespace brace::cli {
namespace {

using namespace brace::vision;

const char *kHelp = R"(usage: brace segment --model model.yml IMAGE -o mask.png [options]

Writes the foreground mask of IMAGE (255 foreground, 0 background; before any component filtering;
outside the field of view 0), and optionally its connected components with contours and normals.
The mask is the background model's per-pixel test, then a boundary refinement: the pixels within
2 px of the mask's edge are foreground when their colour is at least half way from the local
background colour to the local object colour (their object fraction >= 0.5).

  --model F              background model (brace bg train)
  -o, --output F         mask PNG to write
  --fov F                field-of-view mask (255 = look here), the image's size; default: everywhere
  --method M             shading (default when the model file holds it: colour apart from
                         illumination, the frame's light estimated from the frame) or original (the
                         original work's colour Gaussian; a version-1 model file holds only this)
  --threshold T          override the original model's threshold, 0 < T < 1 (--method original)
  --no-refine            the per-pixel test alone, no boundary refinement
  --components F         write components JSON: id, area, bbox, centroid, contour, normals,
                         smoothed normals (+ table mm with --calib); "version": 1
  --overlay F            write a PNG of the image with mask, contours, normals and ids
  --min-area PX          keep components of at least PX pixels (default 50)
  --max-area PX          ... and at most PX pixels (default: no limit)
  --calib F              calibration (brace calib fit): adds table mm to the components JSON
  --min-area-mm2 A       keep components of at least A mm^2 (needs --calib)
  --max-area-mm2 A       ... and at most A mm^2 (needs --calib)
  --obstacle-id N        the support obstacle is component N, or
  --obstacle-table X,Y   the component at table point X,Y mm (needs --calib)
  --gradient-sigma PX    Gaussian sigma of the mask before its gradient (default 2)
  --smoothing-scale PX   arc-length sigma of the smoothed normals (default 8)
Every output is computed before any is written; each is written atomically.
)";

// The component filters and the obstacle from the command line (usage errors for contradictions).
ComponentOptions component_options(const Options &o) {
    ComponentOptions copt;
    copt.min_area_px = o.number("--min-area").value_or(copt.min_area_px);
    copt.max_area_px = o.number("--max-area").value_or(std::numeric_limits<double>::infinity());
    copt.min_area_mm2 = o.number("--min-area-mm2");
    copt.max_area_mm2 = o.number("--max-area-mm2");
    copt.gradient_sigma_px = o.number("--gradient-sigma").value_or(copt.gradient_sigma_px);
    copt.smoothing_scale_px = o.number("--smoothing-scale").value_or(copt.smoothing_scale_px);
    if (auto id = o.integer("--obstacle-id"))
        copt.obstacle_id = static_cast<int>(*id);
    if (auto t = o.get("--obstacle-table")) {
        const auto [x, y] = Options::parse_pair("--obstacle-table", *t);
        copt.obstacle_table_mm = Eigen::Vector2d(x, y);
    }
    if (copt.obstacle_id && copt.obstacle_table_mm)
        throw UsageError("give --obstacle-id or --obstacle-table, not both");
    const bool needs_calib = copt.min_area_mm2 || copt.max_area_mm2 || copt.obstacle_table_mm;
    if (needs_calib && !o.get("--calib"))
        throw UsageError("mm^2 limits and --obstacle-table need --calib");
    return copt;
}

// The mask (to out), and the components JSON and overlay when asked for.
void write_outputs(const Options &o, const std::string &out, const std::string &image_path, const cv::Mat &image,
                   const cv::Mat &mask, const std::vector<Component> &comps, const ComponentOptions &copt) {
    // Encode everything first, then write: a failure leaves no partial set of outputs behind.
    std::vector<std::pair<std::string, std::string>> files;
    files.emplace_back(out, encode_png(mask));
    if (auto c = o.get("--components"))
        files.emplace_back(*c, components_to_json(comps, copt, image_path, image.size()));
    if (auto ov = o.get("--overlay"))
        files.emplace_back(*ov, encode_png(draw_overlay(image, mask, comps)));
    for (const auto &[path, bytes] : files)
        calib::write_file_atomic(path, bytes);
}

// The mask of the image by the model file's chosen method; notes and warnings go to stderr.
cv::Mat segment_image(const Options &o, const std::string &image_path, const cv::Mat &image, const cv::Mat &fov) {
    const std::string model_path = o.required("--model");
    std::optional<BgMethod> requested;
    if (auto m = o.get("--method"); m && !(requested = parse_bg_method(*m)))
        throw UsageError("--method is shading or original");
    const auto threshold = o.number("--threshold");
    const BgModelFile model = must(load_bg_model_file(model_path));
    std::string note;
    const BgMethod method = must(choose_bg_method(model, requested, model_path, &note));
    if (!note.empty())
        std::fprintf(stderr, "brace: note: %s\n", note.c_str());
    if (threshold && method != BgMethod::Original)
        throw UsageError("--threshold sets the original model's threshold; add --method original");
    RefineOptions refine;
    refine.enabled = !o.flag("--no-refine");
    auto seg = must(segment_frame(model, method, image, fov, refine, threshold, image_path));
    for (const auto &w : seg.warnings)
        std::fprintf(stderr, "brace: warning: %s\n", w.c_str());
    return seg.mask;
}

int segment(const std::vector<std::string> &args) {
    Options o(std::vector<std::string>(args.begin() + 1, args.end()),
              {"--model", "--output", "--fov", "--method", "--threshold", "--components", "--overlay", "--min-area",
               "--max-area", "--calib", "--min-area-mm2", "--max-area-mm2", "--obstacle-id", "--obstacle-table",
               "--gradient-sigma", "--smoothing-scale"},
              {"--no-refine"}, {{"-o", "--output"}});
    if (o.help()) {
        std::fputs(kHelp, stdout);
        return 0;
    }
    if (o.positional().size() != 1)
        throw UsageError("expected one IMAGE");
    const std::string image_path = o.positional()[0];
    const std::string out = o.required("--output");
    o.required("--model");
    const auto threshold = o.number("--threshold");
    if (threshold && !(*threshold > 0 && *threshold < 1))
        throw UsageError("--threshold must be in (0, 1)");
    ComponentOptions copt = component_options(o);
    const bool want_components = o.get("--components") || o.get("--overlay");

    const cv::Mat image = must(read_colour_image(image_path));
    cv::Mat fov;
    if (auto f = o.get("--fov"))
        fov = must(read_mask(*f, image.size()));
    std::optional<calib::Calibration> cal;
    if (auto c = o.get("--calib"))
        cal = must(calib::load_calibration(*c));
    if (cal)
        copt.calibration = &*cal;

    const cv::Mat mask = segment_image(o, image_path, image, fov);
    std::vector<Component> comps;
    if (want_components)
        comps = must(find_components(mask, copt));
    write_outputs(o, out, image_path, image, mask, comps, copt);

    std::printf("%s: %d foreground pixels of %d", out.c_str(), cv::countNonZero(mask), image.cols * image.rows);
    if (want_components)
        std::printf(", %zu components", comps.size());
    std::printf("\n");
    return 0;
}

BRACE_COMMAND("segment", "foreground mask of an image (background model), components, contours, normals", segment);

} // namespace
} // namespace brace::cli
