// pairs.json in, calib.yml out and back (see brace/calib.hpp).
#include <yaml-cpp/yaml.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "brace/atomic_file.hpp"
#include "brace/calib.hpp"

namespace brace::calib {

namespace {

bool read_xy(const nlohmann::json &j, Eigen::Vector2d &out) {
    if (!j.is_array() || j.size() != 2 || !j[0].is_number() || !j[1].is_number())
        return false;
    out = {j[0].get<double>(), j[1].get<double>()};
    return out.allFinite();
}

// The fields the checksum covers, as exact text, in a fixed order.
std::string canonical(Method m, const std::array<PointPair, 4> &corners) {
    std::string s = std::string("brace-calibration/") + std::to_string(kCalibVersion) + "/" + method_name(m);
    for (const auto &p : corners) {
        for (double v : {p.image_px.x(), p.image_px.y(), p.table_mm.x(), p.table_mm.y()})
            s += "/" + exact_number(v);
    }
    return s;
}

void emit_xy(YAML::Emitter &out, const Eigen::Vector2d &p) {
    out << YAML::Flow << YAML::BeginSeq << exact_number(p.x()) << exact_number(p.y()) << YAML::EndSeq;
}

} // namespace

Expected<std::vector<PointPair>> parse_pairs_json(const std::string &text) {
    using R = Expected<std::vector<PointPair>>;
    nlohmann::json doc;
    try {
        doc = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception &e) { // parse_error, and out_of_range for 1e99999
        return R::fail(std::string("pairs file is not JSON (") + e.what() + ")");
    }
    if (!doc.is_object() || !doc.contains("version") || !doc["version"].is_number_integer()) {
        return R::fail("pairs file has no integer 'version' field (expected {\"version\": 1, \"pairs\": [...]})");
    }
    if (doc["version"].get<int>() != 1) {
        return R::fail("pairs file version " + doc["version"].dump() + " (this brace reads version 1)");
    }
    if (!doc.contains("pairs") || !doc["pairs"].is_array())
        return R::fail("pairs file has no 'pairs' list");
    std::vector<PointPair> pairs;
    for (const auto &p : doc["pairs"]) {
        PointPair pp;
        if (!p.is_object() || !p.contains("image_px") || !p.contains("table_mm") ||
            !read_xy(p["image_px"], pp.image_px) || !read_xy(p["table_mm"], pp.table_mm)) {
            return R::fail("pair " + std::to_string(pairs.size() + 1) +
                           " is not {\"image_px\": [u, v], \"table_mm\": [x, y]} with finite numbers");
        }
        pairs.push_back(pp);
    }
    if (pairs.size() < 4) {
        return R::fail("pairs file has " + std::to_string(pairs.size()) + " pairs (a calibration needs 4)");
    }
    return R::ok(pairs);
}

std::string calibration_to_yaml(const Calibration &c, const Reprojection &held, const std::vector<PointPair> &marks) {
    YAML::Emitter out;
    out << YAML::Comment("brace camera <-> table calibration (brace calib fit or capture); image in px, table in mm");
    out << YAML::BeginMap;
    out << YAML::Key << "version" << YAML::Value << kCalibVersion;
    out << YAML::Key << "kind" << YAML::Value << "brace-calibration";
    out << YAML::Key << "method" << YAML::Value << method_name(c.method());
    out << YAML::Key << "corners" << YAML::Value << YAML::BeginSeq;
    for (const auto &p : c.corners()) {
        out << YAML::BeginMap << YAML::Key << "image_px" << YAML::Value;
        emit_xy(out, p.image_px);
        out << YAML::Key << "table_mm" << YAML::Value;
        emit_xy(out, p.table_mm);
        out << YAML::EndMap;
    }
    out << YAML::EndSeq;
    out << YAML::Key << "homography_image_to_table" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < 3; ++k)
            out << exact_number(c.image_to_table()(r, k));
    }
    out << YAML::EndSeq;
    out << YAML::Key << "held_out" << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "count" << YAML::Value << held.count;
    out << YAML::Key << "rms_mm" << YAML::Value << exact_number(held.rms_mm);
    out << YAML::Key << "max_mm" << YAML::Value << exact_number(held.max_mm);
    out << YAML::Key << "rms_px" << YAML::Value << exact_number(held.rms_px);
    out << YAML::Key << "max_px" << YAML::Value << exact_number(held.max_px);
    out << YAML::EndMap;
    if (!marks.empty()) {
        out << YAML::Key << "marks" << YAML::Value << YAML::BeginSeq;
        for (const auto &p : marks) {
            out << YAML::Flow << YAML::BeginMap << YAML::Key << "image_px" << YAML::Value;
            emit_xy(out, p.image_px);
            out << YAML::Key << "table_mm" << YAML::Value;
            emit_xy(out, p.table_mm);
            out << YAML::EndMap;
        }
        out << YAML::EndSeq;
    }
    out << YAML::Key << "checksum" << YAML::Value << "fnv1a64:" + fnv1a64_hex(canonical(c.method(), c.corners()));
    out << YAML::EndMap;
    return std::string(out.c_str()) + "\n";
}

Expected<Calibration> calibration_from_yaml(const std::string &text) {
    using R = Expected<Calibration>;
    YAML::Node doc;
    try {
        doc = YAML::Load(text);
    } catch (const YAML::Exception &e) {
        return R::fail(std::string("calibration file is not YAML (") + e.what() + ")");
    }
    try {
        if (!doc.IsMap() || !doc["version"] || !doc["kind"] || doc["kind"].as<std::string>() != "brace-calibration") {
            return R::fail("not a brace calibration file (no version/kind: brace-calibration)");
        }
        const int version = doc["version"].as<int>();
        if (version != kCalibVersion) {
            return R::fail("calibration file version " + std::to_string(version) + " (this brace reads version " +
                           std::to_string(kCalibVersion) + ")");
        }
        auto method = parse_method(doc["method"].as<std::string>(""));
        if (!method)
            return R::fail(method.error);
        const YAML::Node cs = doc["corners"];
        if (!cs.IsSequence() || cs.size() != 4)
            return R::fail("calibration file does not hold 4 corners (truncated?)");
        std::array<PointPair, 4> corners;
        for (std::size_t i = 0; i < 4; ++i) {
            const YAML::Node ip = cs[i]["image_px"], tp = cs[i]["table_mm"];
            if (!ip.IsSequence() || ip.size() != 2 || !tp.IsSequence() || tp.size() != 2) {
                return R::fail("calibration corner " + std::to_string(i + 1) + " is incomplete (truncated?)");
            }
            corners[i].image_px = {ip[0].as<double>(), ip[1].as<double>()};
            corners[i].table_mm = {tp[0].as<double>(), tp[1].as<double>()};
        }
        if (!doc["checksum"])
            return R::fail("calibration file has no checksum (truncated?)");
        const std::string want = "fnv1a64:" + fnv1a64_hex(canonical(*method, corners));
        if (doc["checksum"].as<std::string>() != want) {
            return R::fail("calibration file checksum does not match its contents (corrupt or edited)");
        }
        auto c = Calibration::fit(corners, *method);
        if (!c)
            return R::fail(c.error);
        return c;
    } catch (const YAML::Exception &e) {
        return R::fail(std::string("calibration file has a malformed field (") + e.what() + ")");
    }
}

Expected<Calibration> load_calibration(const std::string &path) {
    std::ifstream in(path, std::ios::binary);
    if (!in)
        return Expected<Calibration>::fail("cannot read calibration " + path + " (missing or unreadable)");
    std::stringstream ss;
    ss << in.rdbuf();
    auto c = calibration_from_yaml(ss.str());
    if (!c)
        return Expected<Calibration>::fail(path + ": " + c.error);
    return c;
}

void save_calibration(const std::string &path, const Calibration &c, const Reprojection &held,
                      const std::vector<PointPair> &marks) {
    write_file_atomic(path, calibration_to_yaml(c, held, marks));
}

} // namespace brace::calib
