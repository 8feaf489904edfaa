// Temporary files for the host fuzz targets (see fuzz_common.hpp).
#include "fuzz_common.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>

namespace brace::fuzz {

namespace fs = std::filesystem;

namespace {

void remove_dir() {
    std::error_code ec;
    fs::remove_all(temp_dir(), ec);
}

} // namespace

const std::string &temp_dir() {
    static const std::string dir = [] {
        // tmpfs when there is one: rewriting a file on ext4 (auto_da_alloc) flushes it to disk at
        // every close, which made the file-reading targets wait on I/O ~30x longer than they ran.
        std::error_code ec;
        const fs::path base = std::getenv("TMPDIR") == nullptr && fs::is_directory("/dev/shm", ec)
                                  ? fs::path("/dev/shm")
                                  : fs::temp_directory_path();
        std::string tmpl = (base / "brace-fuzz-XXXXXX").string();
        if (::mkdtemp(tmpl.data()) == nullptr) {
            std::perror("brace fuzz: mkdtemp");
            std::abort();
        }
        return tmpl;
    }();
    static const bool registered = (std::atexit(remove_dir) == 0);
    (void)registered;
    return dir;
}

std::string write_temp(const std::string &name, const uint8_t *data, size_t size) {
    const std::string path = temp_dir() + "/" + name;
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char *>(data), static_cast<std::streamsize>(size));
    out.close();
    if (!out) {
        std::fprintf(stderr, "brace fuzz: cannot write %s\n", path.c_str());
        std::abort();
    }
    return path;
}

std::string write_temp(const std::string &name, const std::string &text) {
    return write_temp(name, reinterpret_cast<const uint8_t *>(text.data()), text.size());
}

void remove_temp(const std::string &name) {
    std::error_code ec;
    fs::remove(temp_dir() + "/" + name, ec);
}

namespace {

bool verbose() {
    static const bool v = std::getenv("BRACE_FUZZ_VERBOSE") != nullptr;
    return v;
}

} // namespace

void rejected(const std::string &why) {
    if (why.empty())
        fail(__FILE__, __LINE__, "an input was refused with no reason");
    if (verbose())
        std::fprintf(stderr, "refused: %s\n", why.c_str());
}

void accepted(const char *what) {
    if (verbose())
        std::fprintf(stderr, "accepted: %s\n", what);
}

} // namespace brace::fuzz
