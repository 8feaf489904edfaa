// brace calib fit | map: camera <-> table calibration (see brace/calib.hpp).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "brace/calib.hpp"
#include "calib_capture.hpp"
#include "command.hpp"
#include "options.hpp"

namespace brace::cli {
namespace {

using namespace brace::calib;

const char *kFitHelp = R"(usage: brace calib fit --pairs pairs.json [--method bilinear|homography] -o calib.yml

Fits the camera <-> table map to 4 image <-> table point pairs.

pairs.json: {"version": 1, "pairs": [{"image_px": [u, v], "table_mm": [x, y]}, ...]}
  The first 4 pairs are the calibration quad, in order around it (either direction); any further
  pairs are held out and only measure the reprojection error (image -> table in mm, table -> image
  in px), printed for both methods.
  --method   homography (default; exact for a pinhole camera over a plane) or bilinear (the
             original work's interpolation; exact only when the camera looks straight down)
  -o F       calibration file to write (YAML, versioned, checksummed, atomic)
Degenerate pairs (repeated or collinear points, a quad out of order) are refused.
)";

const char *kMapHelp = R"(usage: brace calib map calib.yml U V          image pixel -> table mm
       brace calib map calib.yml --inverse X Y  table mm -> image pixel

Prints the mapped point as two numbers. A point outside the calibration quad is extrapolated, with a
warning on stderr.
)";

std::string read_text(const std::string &path) {
    std::ifstream in(path, std::ios::binary);
    if (!in)
        throw std::runtime_error("cannot read " + path + " (missing or unreadable)");
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

int fit(const std::vector<std::string> &args) {
    Options o(args, {"--pairs", "--method", "--output"}, {}, {{"-o", "--output"}});
    if (o.help()) {
        std::fputs(kFitHelp, stdout);
        return 0;
    }
    if (!o.positional().empty())
        throw UsageError("unexpected argument '" + o.positional().front() + "'");
    const std::string out = o.required("--output");
    const auto method = parse_method(o.get("--method").value_or("homography"));
    if (!method)
        throw UsageError(method.error);
    const std::string pairs_path = o.required("--pairs");
    auto pairs = parse_pairs_json(read_text(pairs_path));
    if (!pairs)
        throw std::runtime_error(pairs_path + ": " + pairs.error);
    const std::array<PointPair, 4> quad{(*pairs)[0], (*pairs)[1], (*pairs)[2], (*pairs)[3]};
    const std::vector<PointPair> held(pairs->begin() + 4, pairs->end());
    const Calibration chosen = must(Calibration::fit(quad, *method));
    const Reprojection chosen_err = must(reprojection(chosen, held));
    for (Method m : {Method::Bilinear, Method::Homography}) {
        const Calibration c = m == *method ? chosen : must(Calibration::fit(quad, m));
        const Reprojection r = must(reprojection(c, held));
        if (r.count == 0) {
            std::printf("%-10s held-out pairs: none (add pairs after the first 4 to measure the error)\n",
                        method_name(m));
        } else {
            std::printf("%-10s held-out %d pairs: image->table rms %.4f mm, max %.4f mm; table->image rms %.4f px, max "
                        "%.4f px%s\n",
                        method_name(m), r.count, r.rms_mm, r.max_mm, r.rms_px, r.max_px,
                        m == *method ? "  (saved)" : "");
        }
    }
    save_calibration(out, chosen, chosen_err);
    std::printf("wrote %s (%s)\n", out.c_str(), method_name(*method));
    return 0;
}

int map(const std::vector<std::string> &args) {
    Options o(args, {}, {"--inverse"});
    if (o.help()) {
        std::fputs(kMapHelp, stdout);
        return 0;
    }
    if (o.positional().size() != 3)
        throw UsageError("expected calib.yml and two numbers");
    const Calibration c = must(load_calibration(o.positional()[0]));
    const Eigen::Vector2d p(Options::parse_number("coordinate", o.positional()[1]),
                            Options::parse_number("coordinate", o.positional()[2]));
    const bool inverse = o.flag("--inverse");
    const Mapped m = must(inverse ? c.to_image(p) : c.to_table(p));
    if (!m.inside) {
        std::fprintf(stderr, "brace: warning: (%g, %g) is outside the calibration quad (extrapolated)\n", p.x(), p.y());
    }
    auto tidy = [](double v) { return std::abs(v) < 5e-5 ? 0.0 : v; }; // no "-0.0000"
    std::printf("%.4f %.4f\n", tidy(m.point.x()), tidy(m.point.y()));
    return 0;
}

int calib(const std::vector<std::string> &args) {
    if (args.size() < 2)
        throw UsageError("expected a subcommand, fit, map or capture");
    if (args[1] == "--help" || args[1] == "-h") {
        std::fputs("usage: brace calib fit|map|capture [options]; brace calib SUBCOMMAND --help for each\n", stdout);
        return 0;
    }
    const std::vector<std::string> rest(args.begin() + 2, args.end());
    if (args[1] == "fit")
        return fit(rest);
    if (args[1] == "map")
        return map(rest);
    if (args[1] == "capture")
        return calib_capture(rest);
    throw UsageError("unknown subcommand '" + args[1] + "' (expected fit, map or capture)");
}

BRACE_COMMAND("calib", "camera <-> table calibration: fit from point pairs, capture by touching marks, map points",
              calib);

} // namespace
} // namespace brace::cli
