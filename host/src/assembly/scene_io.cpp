// Inputs of the planner: scene folders (scene.json with true outlines), vision components JSON,
// and the assembly spec file (JSON or YAML).
#include <yaml-cpp/yaml.h>

#include <climits>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "brace/scene_files.hpp"
#include "brace/assembly.hpp"

namespace brace::assembly {

namespace fs = std::filesystem;

const Object *Scene::object(int id) const {
    for (const auto &o : objects) {
        if (o.id == id)
            return &o;
    }
    return nullptr;
}

namespace {

std::string read_all(const std::string &path, bool *ok) {
    std::ifstream f(path);
    *ok = static_cast<bool>(f);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

// A bad field that nlohmann does not refuse itself (reported like its type errors).
struct BadField : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// An id from JSON: an integer that fits an int. nlohmann's get<int>() casts a float such as 1e300 to
// int, which is undefined behaviour.
int json_int(const nlohmann::json &v, const char *what) {
    if (!v.is_number_integer() || (v.is_number_unsigned() && v.get<std::uint64_t>() > INT_MAX) ||
        (!v.is_number_unsigned() && (v.get<std::int64_t>() < INT_MIN || v.get<std::int64_t>() > INT_MAX))) {
        throw BadField(std::string(what) + " is not an integer id (" + v.dump().substr(0, 40) + ")");
    }
    return static_cast<int>(v.get<std::int64_t>());
}

// An outline in table mm, as metres. Points must lie within +-kMaxTableMm and the closed outline be at
// most kMaxPerimeterMm long: contour_from_polygon places a point every spacing along it, so a 43 km
// coordinate would take 43 million points at 1 mm (minutes) and 1e300 would overflow its int count.
constexpr double kMaxTableMm = 10000.0, kMaxPerimeterMm = 20000.0;
std::vector<Eigen::Vector2d> outline_m(const std::vector<Eigen::Vector2d> &pts_mm, const std::string &what) {
    std::vector<Eigen::Vector2d> out;
    out.reserve(pts_mm.size());
    double perimeter = 0;
    for (const Eigen::Vector2d &mm : pts_mm) {
        if (!mm.allFinite() || mm.cwiseAbs().maxCoeff() > kMaxTableMm) {
            throw BadField(what + " has a point off the table (|x|, |y| <= " +
                           std::to_string(static_cast<int>(kMaxTableMm)) + " mm)");
        }
        if (!out.empty())
            perimeter += (mm / 1000.0 - out.back()).norm() * 1000.0;
        out.push_back(mm / 1000.0);
    }
    if (out.size() > 1)
        perimeter += (out.front() - out.back()).norm() * 1000.0;
    if (perimeter > kMaxPerimeterMm) {
        throw BadField(what + " is " + std::to_string(static_cast<long>(perimeter)) + " mm around (at most " +
                       std::to_string(static_cast<int>(kMaxPerimeterMm)) + " mm: table mm expected)");
    }
    return out;
}

std::vector<Eigen::Vector2d> outline_m(const nlohmann::json &pts, const std::string &what) {
    std::vector<Eigen::Vector2d> mm;
    mm.reserve(pts.size());
    for (const auto &p : pts)
        mm.emplace_back(p.at(0).get<double>(), p.at(1).get<double>());
    return outline_m(mm, what);
}

bool version_is_1(const nlohmann::json &d) {
    return d.is_object() && d.contains("version") && d["version"] == 1;
}

Eigen::Vector2d mm_to_m(const nlohmann::json &xy) {
    return Eigen::Vector2d(xy.at(0).get<double>(), xy.at(1).get<double>()) / 1000.0;
}

// Contour from dense boundary samples (e.g. pixel centres mapped to the table): resampled at `spacing`,
// outward normals from the tangent over +-2 mm of arc.
grasp::Contour contour_from_samples(const std::vector<Eigen::Vector2d> &pts, double spacing, double finger_width) {
    grasp::Contour raw = grasp::contour_from_polygon(pts, 1e9, finger_width); // centroid, orientation
    double len = 0;
    for (std::size_t i = 0; i < pts.size(); ++i)
        len += (pts[(i + 1) % pts.size()] - pts[i]).norm();
    grasp::Contour c =
        grasp::resample_count(raw, std::max(8, static_cast<int>(std::lround(len / spacing))), finger_width);
    const long n = static_cast<long>(c.size());
    const long h = std::max(1L, std::lround(0.002 / spacing));
    double area = 0;
    for (long i = 0; i < n; ++i) {
        const auto &u = c.points[static_cast<std::size_t>(i)], &v = c.points[static_cast<std::size_t>((i + 1) % n)];
        area += u.x() * v.y() - v.x() * u.y();
    }
    const double sign = area >= 0 ? 1.0 : -1.0;
    for (long i = 0; i < n; ++i) {
        const Eigen::Vector2d t =
            c.points[static_cast<std::size_t>((i + h) % n)] - c.points[static_cast<std::size_t>((i - h + n) % n)];
        c.normals[static_cast<std::size_t>(i)] = sign * Eigen::Vector2d(t.y(), -t.x()).normalized();
    }
    grasp::add_smoothed(c, finger_width);
    return c;
}

// An outline of fewer points than this is a polygon's corners (a box given by its 4), not boundary
// samples: its edges are densified with their own normals instead of tangents over +-2 mm.
constexpr std::size_t kSampledOutline = 8;
bool short_outline(const std::vector<Eigen::Vector2d> &pts) {
    return pts.size() < kSampledOutline;
}

// "" when the outline encloses an area, else why not (named by `what`) and what to give instead.
std::string too_few_points(const std::vector<Eigen::Vector2d> &pts, const std::string &what) {
    double area2 = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
        const auto &u = pts[i], &v = pts[(i + 1) % pts.size()];
        area2 += u.x() * v.y() - v.x() * u.y();
    }
    if (pts.size() >= 3 && std::abs(area2) / 2 >= 1e-6) // 1 mm^2
        return "";
    return what + " has " + std::to_string(pts.size()) +
           " points enclosing no area (an outline needs at least 3 corners around 1 mm^2 or more); give its "
           "boundary points or corners in order, or drop the component";
}

} // namespace

Expected<Scene> load_scene_folder(const std::string &folder, double spacing, double finger_width, int index) {
    using E = Expected<Scene>;
    const std::string path = (fs::path(folder) / "scene.json").string();
    bool ok = false;
    const std::string text = read_all(path, &ok);
    if (!ok)
        return E::fail("cannot read " + path + " (not a scene folder)");
    try {
        const auto d = nlohmann::json::parse(text);
        if (!version_is_1(d))
            return E::fail(path + ": version is not 1 (unknown scene format)");
        Scene s;
        s.id = d.value("id", fs::path(folder).filename().string());
        for (const auto &o : d.at("objects")) {
            Object ob;
            ob.id = json_int(o.at("id"), "object id");
            ob.name = o.value("name", "object");
            if (!o.contains("outline_mm"))
                return E::fail(path + ": object " + std::to_string(ob.id) + " has no outline_mm (use --components)");
            const std::string what = "object " + std::to_string(ob.id) + " outline_mm";
            ob.polygon = outline_m(o.at("outline_mm"), what);
            if (auto bad = too_few_points(ob.polygon, what); !bad.empty())
                return E::fail(path + ": " + bad);
            ob.contour = grasp::contour_from_polygon(ob.polygon, spacing, finger_width);
            s.objects.push_back(std::move(ob));
        }
        if (!d.contains("obstacle"))
            return E::fail(path + ": no obstacle (the planner needs the support obstacle)");
        s.obstacle = json_int(d.at("obstacle").at("id"), "obstacle id");
        s.spec.obstacle = s.obstacle;
        if (d.contains("assemblies") && index < static_cast<int>(d["assemblies"].size())) {
            const auto &a = d["assemblies"][static_cast<std::size_t>(index)];
            s.spec.inserted = json_int(a.at("inserted").at("id"), "inserted id");
            s.spec.receiving = json_int(a.at("receiving").at("id"), "receiving id");
            for (const auto &pp : a.value("point_pairs", nlohmann::json::array())) {
                s.spec.pairs.push_back({mm_to_m(pp.at("inserted_table_mm")), mm_to_m(pp.at("receiving_table_mm"))});
            }
        }
        if (d.contains("camera") && d["camera"].contains("homography_table_to_image")) {
            Eigen::Matrix3d h;
            for (int r = 0; r < 3; ++r) {
                for (int c = 0; c < 3; ++c)
                    h(r, c) = d["camera"]["homography_table_to_image"][static_cast<std::size_t>(r)]
                               [static_cast<std::size_t>(c)]
                                   .get<double>();
            }
            s.table_mm_to_image = h;
        }
        const fs::path img = scene_image_path(folder);
        if (fs::exists(img))
            s.image = img.string();
        return E::ok(std::move(s));
    } catch (const nlohmann::json::exception &e) {
        return E::fail(path + ": does not follow the scene.json schema (" + std::string(e.what()) + ")");
    } catch (const BadField &e) {
        return E::fail(path + ": does not follow the scene.json schema (" + std::string(e.what()) + ")");
    }
}

Expected<std::vector<Object>> load_components(const std::string &path, double spacing, double finger_width) {
    bool ok = false;
    const std::string text = read_all(path, &ok);
    if (!ok)
        return Expected<std::vector<Object>>::fail("cannot read components " + path + " (missing or unreadable)");
    return components_from_json(text, path, spacing, finger_width);
}

namespace {

// An outline that encloses no area (too_few_points says why and what to give).
struct NoArea : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// The planner's object of one component; throws BadField or NoArea for an outline it cannot take.
Object object_of(const ComponentOutline &c, double spacing, double finger_width) {
    Object ob;
    ob.id = c.id;
    ob.name = c.obstacle ? "obstacle" : "component " + std::to_string(ob.id);
    const std::string what = "component " + std::to_string(ob.id) + " contour_table_mm";
    ob.polygon = outline_m(c.table_mm, what);
    if (auto bad = too_few_points(ob.polygon, what); !bad.empty())
        throw NoArea(bad);
    ob.contour = short_outline(ob.polygon) ? grasp::contour_from_polygon(ob.polygon, spacing, finger_width)
                                           : contour_from_samples(ob.polygon, spacing, finger_width);
    return ob;
}

} // namespace

Expected<std::vector<Object>> objects_from_components(const std::vector<ComponentOutline> &comps,
                                                      const std::string &what, double spacing, double finger_width) {
    std::vector<Object> out;
    out.reserve(comps.size());
    try {
        for (const auto &c : comps)
            out.push_back(object_of(c, spacing, finger_width));
    } catch (const BadField &e) {
        return Expected<std::vector<Object>>::fail(what + ": does not follow the components schema (" +
                                                   std::string(e.what()) + ")");
    } catch (const NoArea &e) {
        return Expected<std::vector<Object>>::fail(what + ": " + e.what());
    }
    return Expected<std::vector<Object>>::ok(std::move(out));
}

Expected<std::vector<Object>> components_from_json(const std::string &text, const std::string &path, double spacing,
                                                   double finger_width) {
    using E = Expected<std::vector<Object>>;
    std::vector<ComponentOutline> comps;
    try {
        const auto d = nlohmann::json::parse(text);
        if (!version_is_1(d))
            return E::fail(path + ": version is not 1 (unknown components format)");
        for (const auto &c : d.at("components")) {
            ComponentOutline co;
            co.id = json_int(c.at("id"), "component id");
            co.obstacle = c.value("obstacle", false);
            if (!c.contains("contour_table_mm"))
                return E::fail(path + ": component " + std::to_string(co.id) +
                               " has no contour_table_mm (run brace segment with a calibration)");
            for (const auto &p : c.at("contour_table_mm"))
                co.table_mm.emplace_back(p.at(0).get<double>(), p.at(1).get<double>());
            comps.push_back(std::move(co));
        }
    } catch (const nlohmann::json::exception &e) {
        return E::fail(path + ": does not follow the components schema (" + std::string(e.what()) + ")");
    } catch (const BadField &e) {
        return E::fail(path + ": does not follow the components schema (" + std::string(e.what()) + ")");
    }
    return objects_from_components(comps, path, spacing, finger_width);
}

Expected<SpecFile> load_spec_file(const std::string &path) {
    using E = Expected<SpecFile>;
    bool ok = false;
    const std::string text = read_all(path, &ok);
    if (!ok)
        return E::fail("cannot read spec " + path + " (missing or unreadable)");
    try {
        const YAML::Node y = YAML::Load(text); // YAML is a superset of the JSON we accept
        if (!y.IsMap())
            return E::fail(path + ": not a mapping (expected the assembly spec)");
        if (!y["version"] || y["version"].as<int>() != kSpecVersion)
            return E::fail(path + ": version is not 1 (unknown spec format)");
        SpecFile s;
        const fs::path base = fs::path(path).parent_path();
        auto rel = [&](const std::string &p) {
            return fs::path(p).is_absolute() ? p : (base / p).lexically_normal().string();
        };
        if (y["scene"])
            s.scene = rel(y["scene"].as<std::string>());
        if (y["components"])
            s.components = rel(y["components"].as<std::string>());
        if (s.scene.empty() && s.components.empty())
            return E::fail(path + ": needs scene or components (where the objects come from)");
        if (y["inserted"])
            s.inserted = y["inserted"].as<int>();
        if (y["receiving"])
            s.receiving = y["receiving"].as<int>();
        if (y["obstacle"])
            s.obstacle = y["obstacle"].as<int>();
        if (y["assembly"])
            s.assembly_index = y["assembly"].as<int>();
        for (const auto &pp : y["point_pairs"]) {
            const auto a = pp["inserted"], b = pp["receiving"];
            s.pairs.push_back({Eigen::Vector2d(a[0].as<double>(), a[1].as<double>()) / 1000.0,
                               Eigen::Vector2d(b[0].as<double>(), b[1].as<double>()) / 1000.0});
        }
        if (!s.pairs.empty() && s.pairs.size() < 2)
            return E::fail(path + ": point_pairs needs at least two pairs");
        if (const auto ab = y["arm_base"]) {
            s.arm_base = Eigen::Vector3d(ab["x"].as<double>(), ab["y"].as<double>(),
                                         ab["theta"] ? ab["theta"].as<double>() : 0.0);
        }
        return E::ok(std::move(s));
    } catch (const YAML::Exception &e) {
        return E::fail(path + ": not a valid spec (" + std::string(e.what()) + ")");
    }
}

Expected<Pose2> assembly_transform(const Spec &s) {
    std::vector<Eigen::Vector2d> src, dst;
    for (const auto &p : s.pairs) {
        src.push_back(p.receiving);
        dst.push_back(p.inserted);
    }
    return rigid_from_pairs(src, dst);
}

} // namespace brace::assembly
