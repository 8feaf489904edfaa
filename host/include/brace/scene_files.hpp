// The file names of a scene folder (data/scenes/<id>/, data/README.md): the camera frame is
// image.png (lossless) or image.jpg (a JPEG camera's frame as it was sent, never re-encoded).
#pragma once

#include <filesystem>
#include <string>

namespace brace {

// folder/image.png if it exists, else folder/image.jpg if that exists, else folder/image.png (so that
// the reader's error names the usual file). The same rule as brace_tools.scenes.scene_io.image_path.
inline std::string scene_image_path(const std::filesystem::path &folder) {
    const auto png = folder / "image.png", jpg = folder / "image.jpg";
    if (!std::filesystem::exists(png) && std::filesystem::exists(jpg))
        return jpg.string();
    return png.string();
}

} // namespace brace
