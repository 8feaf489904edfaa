// libFuzzer target: a scene folder's scene.json through load_scene_folder, as `brace plan` reads the
// scene a spec names (outlines become grasp contours at the CLI's default spacing and finger width).
#include "brace/assembly.hpp"
#include "fuzz_common.hpp"

using namespace brace;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    fuzz::write_temp("scene.json", data, size);
    const auto s = assembly::load_scene_folder(fuzz::temp_dir(), 0.001, 0.01, 0);
    if (!s) {
        fuzz::rejected(s.error);
        return 0;
    }
    for (const auto &o : s->objects)
        FUZZ_CHECK(o.contour.points.size() == o.contour.normals.size());
    fuzz::accepted("scene");
    return 0;
}
