// The work cell file (data/calib/cell.yaml): the sheet and where the arm stands on the table.
#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "brace/arm.hpp"

namespace brace::arm {
namespace {

struct CellError {
    std::string what;
};

double field(const YAML::Node &parent, const char *key, const std::string &at) {
    const YAML::Node n = parent[key];
    const std::string where = at + "." + key;
    if (!n || !n.IsScalar())
        throw CellError{where + " is missing or not a number"};
    double v = 0;
    try {
        v = n.as<double>();
    } catch (const YAML::Exception &) {
        throw CellError{where + " is not a number"};
    }
    if (!std::isfinite(v))
        throw CellError{where + " must be finite"};
    return v;
}

Cell cell_from_yaml(const YAML::Node &y) {
    if (!y.IsMap())
        throw CellError{"the file is not a YAML mapping"};
    if (!y["version"] || !y["version"].IsScalar() || y["version"].as<std::string>() != "1")
        throw CellError{"version is not 1 (unknown cell format)"};
    Cell c;
    c.name = y["name"] ? y["name"].as<std::string>() : "cell";
    if (const YAML::Node s = y["sheet"]) {
        c.width_mm = field(s, "width_mm", "sheet");
        c.height_mm = field(s, "height_mm", "sheet");
        if (c.width_mm <= 0 || c.height_mm <= 0)
            throw CellError{"sheet width_mm and height_mm must be positive"};
    }
    const YAML::Node b = y["arm_base"];
    if (!b || !b.IsMap())
        throw CellError{"arm_base is missing (the arm's base on the table: {x_mm, y_mm, theta})"};
    c.base.x_mm = field(b, "x_mm", "arm_base");
    c.base.y_mm = field(b, "y_mm", "arm_base");
    c.base.theta = b["theta"] ? field(b, "theta", "arm_base") : 0.0;
    if (std::abs(c.base.theta) > 2 * M_PI)
        throw CellError{"arm_base.theta must be within -6.2832..6.2832 rad"};
    return c;
}

} // namespace

Expected<Cell> parse_cell(const std::string &text, const std::string &what) {
    try {
        return Expected<Cell>::ok(cell_from_yaml(YAML::Load(text)));
    } catch (const CellError &e) {
        return Expected<Cell>::fail(what + ": " + e.what);
    } catch (const YAML::Exception &e) {
        return Expected<Cell>::fail(what + ": not valid YAML (" + std::string(e.what()) + ")");
    }
}

Expected<Cell> load_cell(const std::string &path) {
    std::ifstream in(path);
    if (!in)
        return Expected<Cell>::fail("cannot read cell file " + path + " (" + std::strerror(errno) + ")");
    std::stringstream text;
    text << in.rdbuf();
    return parse_cell(text.str(), path);
}

} // namespace brace::arm
