// Shared pieces of the host libFuzzer targets (host/fuzz/fuzz_<target>.cpp): each target hands the
// input to the loading function the CLI or braced uses, through a file in a per-process temporary
// folder when that function takes a path. A parse error is fine; a crash, a hang, a leak or an
// accepted file that breaks the loader's documented guarantees is a finding (FUZZ_CHECK aborts).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

namespace brace::fuzz {

// The folder the target's files are written to: made on first use, removed at exit.
const std::string &temp_dir();
// Writes bytes to temp_dir()/name (replacing it) and returns the path; aborts if it cannot.
std::string write_temp(const std::string &name, const uint8_t *data, size_t size);
std::string write_temp(const std::string &name, const std::string &text);
// Removes temp_dir()/name if it exists.
void remove_temp(const std::string &name);
// A refused input: its reason must say something; printed when BRACE_FUZZ_VERBOSE is set (to see why
// a seed or a regression input is refused: BRACE_FUZZ_VERBOSE=1 fuzz_<target> FILE).
void rejected(const std::string &why);
// An accepted input, printed when BRACE_FUZZ_VERBOSE is set.
void accepted(const char *what);

[[noreturn]] inline void fail(const char *file, int line, const char *what) {
    std::fprintf(stderr, "%s:%d: fuzz check failed: %s\n", file, line, what);
    std::abort();
}

} // namespace brace::fuzz

#define FUZZ_CHECK(cond)                                                                                               \
    do {                                                                                                               \
        if (!(cond))                                                                                                   \
            ::brace::fuzz::fail(__FILE__, __LINE__, #cond);                                                            \
    } while (0)
