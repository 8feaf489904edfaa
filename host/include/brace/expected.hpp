// A value or the reason there is none: how host modules report expected failures (bad input files,
// degenerate calibration points) without exceptions; the CLI turns `error` into its one error line.
#pragma once

#include <optional>
#include <string>
#include <utility>

namespace brace {

template <class T>
struct Expected {
    std::optional<T> value;
    std::string error; // "<what> (<why>)" when value is empty

    static Expected ok(T v) { return Expected{std::optional<T>(std::move(v)), {}}; }
    static Expected fail(std::string why) { return Expected{std::nullopt, std::move(why)}; }
    explicit operator bool() const { return value.has_value(); }
    const T &operator*() const { return *value; }
    T &operator*() { return *value; }
    const T *operator->() const { return &*value; }
};

} // namespace brace
